"""Draws training runs side by side from their summary.json: the forward policy's evaluation and
the hard resets against env steps, one line per run (mean and spread when a label has several).

    python deploy/plot_runs.py OUT.png LABEL=RUN_DIR[,RUN_DIR...] [LABEL=...] [--title TEXT]

Needs matplotlib (deploy/gym-venv --sb3 installs it).
"""

import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    args = sys.argv[1:]
    title = None
    if "--title" in args:
        i = args.index("--title")
        title = args[i + 1]
        del args[i : i + 2]
    if len(args) < 2 or any("=" not in a for a in args[1:]):
        sys.exit(__doc__)
    out, groups = args[0], [a.split("=", 1) for a in args[1:]]
    fig, (ev, hr) = plt.subplots(1, 2, figsize=(11, 4))
    for (label, dirs), colour in zip(groups, plt.rcParams["axes.prop_cycle"].by_key()["color"]):
        for k, d in enumerate(dirs.split(",")):
            path = os.path.join(d, "summary.json")
            if not os.path.exists(path):
                sys.exit(f"error: {path} does not exist (is {d} a finished run?)")
            s = json.load(open(path))
            name = label if k == 0 else None
            ev.plot(*zip(*s["eval_history"]), color=colour, alpha=0.85, lw=1.6, label=name)
            history = s["hard_reset_history"]
            steps = [h["env_steps"] for h in history]
            hr.plot(steps, [h["hard_resets"] for h in history], color=colour, alpha=0.85, lw=1.6, label=name)
    ev.set_xlabel("env steps (forward and reset)")
    ev.set_ylabel("forward eval (mean reward per step)")
    hr.set_xlabel("env steps (forward and reset)")
    hr.set_ylabel("hard resets")
    for ax in (ev, hr):
        ax.grid(alpha=0.3)
        ax.legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
