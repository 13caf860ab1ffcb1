#!/usr/bin/env python3
"""How saturated the reset critics' first layer is on the states of a trace, as one JSON line per
critic: the fraction of its first-layer tanh units with |pre-activation| > 2 (slope under 0.07)
on the trace's states whose obs0 (a cliff task's x) is above FAR, and on those below NEAR.

    deploy/critic_saturation.py RUN_DIR TRACE.csv [--far 8] [--near 2] [--every 5]

RUN_DIR holds config.toml and checkpoint/snapshot.bin (lnt's flat little-endian f32 snapshot:
the forward actor, then the reset agent's actor and its K critics, each layer's W column-major
then b, every block padded to 16 floats; shared/nn/src/layout.rs). TRACE.csv is a trace of
`deploy/lnt eval --checkpoint RUN_DIR --trace-resets TRACE.csv` (or --trace): its obs columns
are the states. --every N keeps every Nth row. Only the Python standard library is needed.
"""

import array
import csv
import json
import math
import sys
import tomllib
from pathlib import Path

ALIGN = 16


def align(n):
    return (n + ALIGN - 1) // ALIGN * ALIGN


def member(sizes):
    """(inputs, outputs, weight offset, bias offset) of each layer, and the member's length."""
    at, layers = 0, []
    for inputs, outputs in sizes:
        weight = at
        bias = align(weight + inputs * outputs)
        at = align(bias + outputs)
        layers.append((inputs, outputs, weight, bias))
    return layers, at


def main(argv):
    if len(argv) < 2 or argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    run, trace = Path(argv[0]), argv[1]
    opts = {"--far": 8.0, "--near": 2.0, "--every": 5}
    rest = argv[2:]
    for i in range(0, len(rest), 2):
        if rest[i] not in opts or i + 1 >= len(rest):
            print(f"unknown or incomplete option {rest[i]!r}", file=sys.stderr)
            return 2
        opts[rest[i]] = type(opts[rest[i]])(rest[i + 1])
    config = tomllib.loads((run / "config.toml").read_text())
    with open(trace) as f:
        rows = list(csv.DictReader(f))[:: max(1, opts["--every"])]
    if not rows:
        print(f"{trace}: no rows", file=sys.stderr)
        return 2
    obs = sum(1 for c in rows[0] if c.startswith("obs"))
    act = sum(1 for c in rows[0] if c.startswith("action"))
    fwd, rst = config["forward"], config["reset"]
    actor_f, len_f = member([(obs, fwd["hidden1"]), (fwd["hidden1"], fwd["hidden2"]), (fwd["hidden2"], act)])
    h1, h2, k = rst["hidden1"], rst["hidden2"], rst["critics"]
    _, len_a = member([(obs, h1), (h1, h2), (h2, act)])
    critic, len_c = member([(obs, h1), (h1 + act, h2), (h2, 1)])
    snap = array.array("f")
    snap.frombytes((run / "checkpoint" / "snapshot.bin").read_bytes())
    if sys.byteorder != "little":
        snap.byteswap()
    if len(snap) != len_f + len_a + k * len_c:
        print(f"snapshot has {len(snap)} floats, the layout needs {len_f + len_a + k * len_c}", file=sys.stderr)
        return 2
    states = [[float(r[f"obs{i}"]) for i in range(obs)] for r in rows]
    groups = {
        "far": [s for s in states if s[0] > opts["--far"]],
        "near": [s for s in states if s[0] < opts["--near"]],
    }
    inputs, outputs, w, b = critic[0]
    for c in range(k):
        base = len_f + len_a + c * len_c
        weights = snap[base + w : base + w + inputs * outputs]
        bias = snap[base + b : base + b + outputs]
        line = {"critic": c}
        for name, group in groups.items():
            saturated = total = 0
            for s in group:
                for j in range(outputs):
                    z = bias[j] + sum(weights[i * outputs + j] * s[i] for i in range(inputs))
                    saturated += abs(z) > 2.0
                    total += 1
            line[f"saturated_{name}"] = round(saturated / total, 3) if total else None
            line[f"states_{name}"] = len(group)
        line["weight_rms_obs0"] = round(math.sqrt(sum(weights[j] ** 2 for j in range(outputs)) / outputs), 3)
        line["weight_rms_rest"] = round(
            math.sqrt(sum(weights[i * outputs + j] ** 2 for i in range(1, inputs) for j in range(outputs)) / ((inputs - 1) * outputs)),
            3,
        )
        print(json.dumps(line))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
