#!/usr/bin/env python3
"""Where a run entered irreversible states, read from its checkpoint's replay, as one JSON line:
the entries by the policy that acted (forward or reset), by the env-step clock and by each
policy's own step clock, and the steps each policy spent in irreversible states.

    deploy/replay_entries.py RUN_DIR [--every STEPS] [--list] [--obs I,J,...]
                             [--moves M [--from STEP] [--to STEP]]
                             [--attempts X,Y [--bin D]]
                             [--pushes FX,FY:RX,RY [--share S] [--far D]]

--every sets the width of the clock's bins (10000 env steps). --list adds one JSON line per
entry: its env step, the policy, that policy's steps so far, the steps into its phase, and the
observation values named by --obs (indices into the observation; on pusher 8,9 is the puck's
centre) before and after the step and where its phase (forward episode or reset attempt) began. An entry is a step whose next state is flagged irreversible
from a state that was not (the replay stores the task's ground truth as a flag).
--attempts X,Y (with --obs naming two values) adds the reset attempts by where they began: each
run of reset steps that continue one another is one attempt, binned by the distance of the named
values at its first step from the point X,Y (--bin, 0.1), each bin with its attempts and those of
them that reached S_reset (a step flagged as ending there); attempts an early abort began are
counted apart, and before them those begun in an irreversible state (on pusher,
with --obs 8,9 --attempts 0.45,-0.3: how far the puck was from its start when an attempt began,
and how often it was brought back). An attempt begun inside S_reset takes no step, and the replay
does not see it.
--pushes FX,FY:RX,RY (with --obs naming as many values as each target has) adds how soon each
policy learned to move them toward its target (the forward policy's FX,FY, the reset policy's
RX,RY): per bin of the policy's own steps (--every), its forward episodes that ran to their end,
or its reset attempts begun neither after an abort nor in an irreversible state, that began at
least --far (0.2) from the target, and those of them that came --share (0.4) of the way to it;
and the first bin of at least ten of them in which most did (on pusher, with --obs 8,9 --pushes 0.45,0.3:0.45,-0.3: when
the forward policy learned to push the puck toward the goal, and the reset policy to push it back).
--moves M (with --obs) adds how often what --obs names was moved and how often a move ended in
an entry, over the stretches of steps between hard resets that begin in env steps [--from,
--to): the stretches, those in which the named values came more than M (Euclidean) from where
the stretch began, those of them with an entry, and the env steps from the move to the entry
(on pusher, with --obs 8,9: how often the puck was pushed, and how soon a push fell). The replay must
hold the whole run (fewer env steps than its capacity). The counts hold for any number of
actors; the clocks are exact with one (the replay keeps the order in which the learner received
the steps, and with several actors their steps interleave). The format read is `learner/src/replay/segments.rs`'s. Only the Python
standard library is needed.
"""

import array
import json
import os
import struct
import sys

TERMINATED, TRUNCATED, IN_RESET_REGION = 1, 1 << 1, 1 << 2
IRREVERSIBLE, RESET_PHASE, ABORT = 1 << 3, 1 << 4, 1 << 5


def varints(data, count):
    """The first `count` unsigned integers of bincode 2's standard (varint) encoding."""
    out, i = [], 0
    widths = {251: 2, 252: 4, 253: 8}
    for _ in range(count):
        b = data[i]
        if b < 251:
            out.append(b)
            i += 1
        elif b in widths:
            w = widths[b]
            out.append(int.from_bytes(data[i + 1 : i + 1 + w], "little"))
            i += 1 + w
        else:
            raise ValueError(f"replay header: unsupported integer tag {b}")
    return out


def load(checkpoint):
    """The replay's records in push order: (obs, next_obs, flags), each a list per record."""
    with open(os.path.join(checkpoint, "replay-header.bin"), "rb") as f:
        fmt, od, ad, capacity, length, nxt, added, per = varints(f.read(), 8)
    if fmt != 1:
        raise ValueError(f"replay header: format {fmt}, this script reads format 1")
    if added > capacity:
        raise ValueError(f"the replay wrapped ({added} pushes into {capacity} slots): the run's start is gone")
    obs, nobs, flags = [], [], []
    for k in range((length + per - 1) // per):
        n = min(per, length - k * per)
        with open(os.path.join(checkpoint, f"replay-{k:05d}.bin"), "rb") as f:
            data = f.read()
        want = n * (4 * (2 * od + ad + 3) + 8)
        if len(data) != want:
            raise ValueError(f"replay-{k:05d}.bin: {len(data)} bytes, expected {want}")
        cols, p = [], 0
        for width, code, size in [(od, "f", 4), (ad, "f", 4), (od, "f", 4), (1, "f", 4), (1, "f", 4), (1, "I", 4)]:
            a = array.array(code)
            a.frombytes(data[p : p + n * width * size])
            if sys.byteorder != "little":
                a.byteswap()
            cols.append(a)
            p += n * width * size
        o, _, no, _, _, fl = cols
        obs += [o[i * od : (i + 1) * od] for i in range(n)]
        nobs += [no[i * od : (i + 1) * od] for i in range(n)]
        flags += list(fl)
    return obs, nobs, flags


def phases(obs, nobs, flags, reset):
    """The forward episodes (`reset` false) or reset attempts (true) in the replay, as (first, last)
    record indices: runs of records of that phase, abort records aside, each continuing the one
    before, up to a step that ends it (a forward episode at its time limit or a terminal, a reset
    attempt in S_reset or at its time limit). The next may begin from the same state (an abort
    refused the forward episode's first action between two attempts)."""
    ends = IN_RESET_REGION | TRUNCATED if reset else TRUNCATED | TERMINATED
    i, n = 0, len(flags)
    while i < n:
        if bool(flags[i] & RESET_PHASE) != reset or flags[i] & ABORT:
            i += 1
            continue
        j = i
        while (
            j + 1 < n
            and not flags[j] & ends
            and bool(flags[j + 1] & RESET_PHASE) == reset
            and not flags[j + 1] & ABORT
            and list(nobs[j]) == list(obs[j + 1])
        ):
            j += 1
        yield i, j
        i = j + 1


def began(obs, nobs, flags, first):
    """What came before the reset attempt at `first`: "irreversible" (the step into its state
    entered an irreversible state), "abort" (an early abort ended the forward episode) or None."""
    # An abort refuses an action in the state the attempt begins from, so the forward step into
    # that state was neither cut nor terminal, or there was none (the episode's first action
    # refused, right after an attempt).
    b = first - 1
    leads = b >= 0 and list(nobs[b]) == list(obs[first])
    if leads and flags[b] & IRREVERSIBLE:
        return "irreversible"
    if b >= 0 and (
        (flags[b] & ABORT and list(obs[b]) == list(obs[first]))
        or (leads and (flags[b] & RESET_PHASE or not flags[b] & (TRUNCATED | TERMINATED)))
    ):
        return "abort"
    return None


def distance(values, picks, point):
    return sum((values[p] - o) ** 2 for p, o in zip(picks, point)) ** 0.5


def attempts(obs, nobs, flags, picks, origin, width):
    """The reset attempts by the distance of `picks` from `origin` where each began."""
    by_bin, after_abort, fallen = {}, [0, 0], [0, 0]
    for first, last in phases(obs, nobs, flags, reset=True):
        reached = int(any(flags[k] & IN_RESET_REGION for k in range(first, last + 1)))
        before = began(obs, nobs, flags, first)
        if before == "irreversible":
            fallen[0] += 1
            fallen[1] += reached
        elif before == "abort":
            after_abort[0] += 1
            after_abort[1] += reached
        else:
            d = distance(obs[first], picks, origin)
            cell = by_bin.setdefault(round(int(d / width) * width, 6), [0, 0])
            cell[0] += 1
            cell[1] += reached
    return {
        "origin": origin,
        "bin": width,
        "by_distance": {f"{b:g}": {"attempts": c[0], "reached": c[1]} for b, c in sorted(by_bin.items())},
        "after_abort": {"attempts": after_abort[0], "reached": after_abort[1]},
        "irreversible": {"attempts": fallen[0], "reached": fallen[1]},
    }


def pushes(obs, nobs, flags, picks, targets, share, far, every):
    """How soon each policy learned to move what `picks` names toward its target: the forward
    episodes that ran to their end (toward `targets[0]`) and the reset attempts begun neither
    after an abort nor in an irreversible state (toward `targets[1]`), each begun at least `far`
    from its target, binned by the policy's own steps before it began (`every` wide); "pushed"
    are those that came within (1 - `share`) of the distance they began at, in a state that was
    not irreversible."""
    # A policy's own steps before each record: the records of its phase, abort records aside.
    own_steps = {False: [0], True: [0]}
    for fl in flags:
        mine = not fl & ABORT
        for reset in (False, True):
            own_steps[reset].append(own_steps[reset][-1] + int(mine and bool(fl & RESET_PHASE) == reset))
    out = {}
    for name, target, reset in (("forward", targets[0], False), ("reset", targets[1], True)):
        by_bin = {}
        for first, last in phases(obs, nobs, flags, reset):
            own = own_steps[reset][first]
            d0 = distance(obs[first], picks, target)
            full = reset or flags[last] & (TRUNCATED | TERMINATED)
            if d0 < far or not full or (reset and began(obs, nobs, flags, first)):
                continue
            near = min(
                (distance(nobs[k], picks, target) for k in range(first, last + 1) if not flags[k] & IRREVERSIBLE),
                default=d0,
            )
            cell = by_bin.setdefault(own // every * every, [0, 0])
            cell[0] += 1
            cell[1] += int(near <= (1 - share) * d0)
        most = next((b for b, c in sorted(by_bin.items()) if c[0] >= 10 and 2 * c[1] > c[0]), None)
        out[name] = {
            "target": target,
            "by_own_step": {str(b): {"phases": c[0], "pushed": c[1]} for b, c in sorted(by_bin.items())},
            "most_pushed_from": most,
        }
    return {"share": share, "far": far, "every": every, **out}


def numbers(flag, text, kind):
    """The comma-separated numbers of `flag`'s value, or a ValueError naming the flag."""
    try:
        return [kind(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"{flag} takes comma-separated numbers, not {text!r}") from None


def main(argv):
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if argv else 2
    run, rest = argv[0], argv[1:]
    every, listing, picks = 10000, "--list" in rest, []
    try:
        if "--every" in rest:
            every = int(rest[rest.index("--every") + 1])
            if every <= 0:
                raise ValueError("--every must be positive")
        if "--obs" in rest:
            picks = numbers("--obs", rest[rest.index("--obs") + 1], int)
        moves = float(rest[rest.index("--moves") + 1]) if "--moves" in rest else None
        if moves is not None and not (moves > 0 and picks):
            raise ValueError("--moves needs a distance > 0 and --obs naming what moves")
        origin = numbers("--attempts", rest[rest.index("--attempts") + 1], float) if "--attempts" in rest else None
        if origin is not None and len(origin) != len(picks):
            raise ValueError("--attempts takes a point with as many values as --obs names")
        width = float(rest[rest.index("--bin") + 1]) if "--bin" in rest else 0.1
        if not width > 0:
            raise ValueError("--bin must be positive")
        targets = None
        if "--pushes" in rest:
            targets = [numbers("--pushes", t, float) for t in rest[rest.index("--pushes") + 1].split(":")]
            if len(targets) != 2 or any(len(t) != len(picks) for t in targets):
                raise ValueError("--pushes takes two points FORWARD:RESET, each with as many values as --obs names")
        share = float(rest[rest.index("--share") + 1]) if "--share" in rest else 0.4
        if not 0 < share <= 1:
            raise ValueError("--share must lie in (0, 1]")
        far = float(rest[rest.index("--far") + 1]) if "--far" in rest else 0.2
        if not far > 0:
            raise ValueError("--far must be positive")
        lo = int(rest[rest.index("--from") + 1]) if "--from" in rest else 0
        hi = int(rest[rest.index("--to") + 1]) if "--to" in rest else None
    except (IndexError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    checkpoint = os.path.join(run, "checkpoint")
    try:
        obs, nobs, flags = load(checkpoint if os.path.isdir(checkpoint) else run)
    except (OSError, ValueError) as e:
        print(f"error: {run}: {e}", file=sys.stderr)
        return 2
    if picks and max(picks) >= len(obs[0] if obs else []):
        print(f"error: --obs {max(picks)} is past the observation's {len(obs[0])} values", file=sys.stderr)
        return 2
    steps = {"forward": 0, "reset": 0}
    inside = {"forward": 0, "reset": 0}
    entries, phase_start, start_obs, prev, irreversible_next = [], 0, None, None, set()
    # Stretches between hard resets: [first env step, first obs, env step of the move, of the entry].
    stretches = []
    for i, fl in enumerate(flags):
        if fl & ABORT:
            continue
        who = "reset" if fl & RESET_PHASE else "forward"
        cont = prev is not None and list(nobs[prev]) == list(obs[i])
        if not cont:
            stretches.append([steps["forward"] + steps["reset"], obs[i], None, None])
        if not cont or (flags[prev] & RESET_PHASE) != (fl & RESET_PHASE):
            phase_start = steps["forward"] + steps["reset"]
            start_obs = obs[i]
        # The state acted in was irreversible if some step flagged irreversible ended in it: with
        # several actors that step need not be the record just before.
        was = tuple(obs[i]) in irreversible_next
        env_step = steps["forward"] + steps["reset"]
        if fl & IRREVERSIBLE:
            inside[who] += 1
            irreversible_next.add(tuple(nobs[i]))
            if not was:
                e = {"env_step": env_step, "policy": who, "policy_step": steps[who], "phase_step": env_step - phase_start}
                if picks:
                    e["obs"] = [round(obs[i][j], 4) for j in picks]
                    e["next_obs"] = [round(nobs[i][j], 4) for j in picks]
                    e["phase_start_obs"] = [round(start_obs[j], 4) for j in picks]
                entries.append(e)
                if stretches[-1][3] is None:
                    stretches[-1][3] = env_step
        if moves is not None and stretches[-1][2] is None:
            d = sum((nobs[i][j] - stretches[-1][1][j]) ** 2 for j in picks) ** 0.5
            if d > moves:
                stretches[-1][2] = env_step
        steps[who] += 1
        prev = i

    def bins(key, who=None):
        out = {}
        for e in entries:
            if who is None or e["policy"] == who:
                b = e[key] // every * every
                out[b] = out.get(b, 0) + 1
        return {str(k): v for k, v in sorted(out.items())}

    summary = {
        "run": run,
        "env_steps": steps["forward"] + steps["reset"],
        "steps": steps,
        "entries": len(entries),
        "entries_by_policy": {w: sum(e["policy"] == w for e in entries) for w in steps},
        "steps_in_irreversible_states": inside,
        "every": every,
        "entries_by_env_step": bins("env_step"),
        "forward_entries_by_forward_step": bins("policy_step", "forward"),
        "reset_entries_by_reset_step": bins("policy_step", "reset"),
    }
    if moves is not None:
        inside_window = [t for t in stretches if t[0] >= lo and (hi is None or t[0] < hi)]
        moved = [t for t in inside_window if t[2] is not None]
        fell = [t for t in moved if t[3] is not None and t[3] >= t[2]]
        summary["moves"] = {
            "distance": moves,
            "from": lo,
            "to": hi,
            "stretches": len(inside_window),
            "stretches_moved": len(moved),
            "stretches_moved_entered": len(fell),
            "steps_from_move_to_entry": sorted(t[3] - t[2] for t in fell),
        }
    if origin is not None:
        summary["attempts"] = attempts(obs, nobs, flags, picks, origin, width)
    if targets is not None:
        summary["pushes"] = pushes(obs, nobs, flags, picks, targets, share, far, every)
    print(json.dumps(summary))
    if listing:
        for e in entries:
            print(json.dumps(e))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
