#!/usr/bin/env python3
"""Where a run entered irreversible states, read from its checkpoint's replay, as one JSON line:
the entries by the policy that acted (forward or reset), by the env-step clock and by each
policy's own step clock, and the steps each policy spent in irreversible states.

    deploy/replay_entries.py RUN_DIR [--every STEPS] [--list] [--obs I,J,...]
                             [--moves M [--from STEP] [--to STEP]]
                             [--attempts X,Y [--bin D]]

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


def attempts(obs, nobs, flags, picks, origin, width):
    """The reset attempts by the distance of `picks` from `origin` where each began."""
    by_bin, after_abort, fallen = {}, [0, 0], [0, 0]
    i, n = 0, len(flags)
    while i < n:
        if not flags[i] & RESET_PHASE or flags[i] & ABORT:
            i += 1
            continue
        first, j = i, i
        # An attempt ends in S_reset or at its time limit; the next may begin from the same state
        # (an abort refused the forward episode's first action between them).
        while (
            j + 1 < n
            and not flags[j] & (IN_RESET_REGION | TRUNCATED)
            and flags[j + 1] & RESET_PHASE
            and not flags[j + 1] & ABORT
            and list(nobs[j]) == list(obs[j + 1])
        ):
            j += 1
        reached = int(any(flags[k] & IN_RESET_REGION for k in range(first, j + 1)))
        # What ended the forward episode before it: an abort refuses an action in the state the
        # attempt begins from, so the forward step into that state was neither cut nor terminal,
        # or there was none (the episode's first action refused, right after an attempt).
        b = first - 1
        leads = b >= 0 and list(nobs[b]) == list(obs[first])
        aborted = b >= 0 and (
            (flags[b] & ABORT and list(obs[b]) == list(obs[first]))
            or (leads and (flags[b] & RESET_PHASE or not flags[b] & (TRUNCATED | TERMINATED)))
        )
        if leads and flags[b] & IRREVERSIBLE:
            fallen[0] += 1
            fallen[1] += reached
        elif aborted:
            after_abort[0] += 1
            after_abort[1] += reached
        else:
            d = sum((obs[first][p] - o) ** 2 for p, o in zip(picks, origin)) ** 0.5
            cell = by_bin.setdefault(round(int(d / width) * width, 6), [0, 0])
            cell[0] += 1
            cell[1] += reached
        i = j + 1
    return {
        "origin": origin,
        "bin": width,
        "by_distance": {f"{b:g}": {"attempts": c[0], "reached": c[1]} for b, c in sorted(by_bin.items())},
        "after_abort": {"attempts": after_abort[0], "reached": after_abort[1]},
        "irreversible": {"attempts": fallen[0], "reached": fallen[1]},
    }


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
            picks = [int(x) for x in rest[rest.index("--obs") + 1].split(",")]
        moves = float(rest[rest.index("--moves") + 1]) if "--moves" in rest else None
        if moves is not None and not (moves > 0 and picks):
            raise ValueError("--moves needs a distance > 0 and --obs naming what moves")
        origin = [float(x) for x in rest[rest.index("--attempts") + 1].split(",")] if "--attempts" in rest else None
        if origin is not None and len(origin) != len(picks):
            raise ValueError("--attempts takes a point with as many values as --obs names")
        width = float(rest[rest.index("--bin") + 1]) if "--bin" in rest else 0.1
        if not width > 0:
            raise ValueError("--bin must be positive")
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
    print(json.dumps(summary))
    if listing:
        for e in entries:
            print(json.dumps(e))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
