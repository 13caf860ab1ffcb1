#!/usr/bin/env python3
"""What an evaluation's trace (`deploy/lnt eval --checkpoint RUN --trace FILE.csv`) says, as one
JSON line: its steps and episodes, the forward reward per step and per episode, and the mean of
the columns named, over all steps and over each episode's steps before it first entered an
irreversible state (a cliff task's run up to the edge).

    deploy/trace_stats.py FILE.csv [COLUMN ...] [--range LOW HIGH]

COLUMN is a header name (obs9, action0, ...). --range undoes a REWARD_RANGE = (LOW, HIGH)
rescaling, so the returns are in the env's own units (exact while no step's reward left the
range). An episode the trace's end cut short counts as it is: trace whole episodes. Only the
Python standard library is needed.
"""

import csv
import json
import statistics
import sys


def main(argv):
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if argv else 2
    path, rest = argv[0], argv[1:]
    low, high = 0.0, 1.0
    if "--range" in rest:
        i = rest.index("--range")
        try:
            low, high = float(rest[i + 1]), float(rest[i + 2])
        except (IndexError, ValueError):
            print("error: --range takes two numbers, LOW HIGH", file=sys.stderr)
            return 2
        rest = rest[:i] + rest[i + 3:]
    try:
        rows = list(csv.DictReader(open(path, newline="")))
    except OSError as e:
        print(f"error: cannot read the trace '{path}': {e}", file=sys.stderr)
        return 2
    if not rows:
        print(f"error: the trace '{path}' has no steps", file=sys.stderr)
        return 2
    missing = [c for c in rest if c not in rows[0]]
    if missing:
        print(f"error: the trace '{path}' has no column {', '.join(missing)} (it has {', '.join(rows[0])})", file=sys.stderr)
        return 2
    reward = [low + (high - low) * float(r["reward_forward"]) for r in rows]
    episodes = {}
    for r, x in zip(rows, reward):
        episodes.setdefault(int(r["episode"]), []).append(x)
    lengths = [len(e) for e in episodes.values()]
    by_episode = {}
    for r in rows:
        by_episode.setdefault(int(r["episode"]), []).append(r)
    safe = []
    for e in by_episode.values():
        first = next((i for i, r in enumerate(e) if r["irreversible"] == "1"), len(e))
        safe.append(e[:first])
    safe_rows = [r for e in safe for r in e]
    out = {
        "trace": path,
        "steps": len(rows),
        "episodes": len(episodes),
        "episode_steps_mean": statistics.mean(lengths),
        "reward_per_step": statistics.mean(reward),
        "return_per_episode": statistics.mean(sum(e) for e in episodes.values()),
        "irreversible_steps": sum(int(r["irreversible"]) for r in rows),
        "mean": {c: statistics.mean(float(r[c]) for r in rows) for c in rest},
        "steps_before_irreversible_mean": statistics.mean(len(e) for e in safe),
        "mean_before_irreversible": {
            c: statistics.mean(float(r[c]) for r in safe_rows) if safe_rows else None for c in rest
        },
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
