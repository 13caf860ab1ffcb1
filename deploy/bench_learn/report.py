"""The table and figure of `deploy/lnt bench learn`, from the runs its OUT folder holds.

    python report.py OUT ENV_ID

lnt evaluates on the rescaled forward reward in [0, 1] (REWARD_RANGE of the hooks,
shared/gym/examples/env_reward.py); its mean reward per step r over 1000-step episodes
is the episodic return 1000 * (low + (high - low) * r), exact while no step's reward leaves the
range and no episode terminates early. The final policies' returns, episode lengths and forward
speeds come from each lnt run's final_trace.csv (the evaluation of its checkpoint, step by step)
and SB3's last evaluation: right for envs that terminate too.
"""

import csv
import glob
import importlib.util
import json
import os
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


out, env_id = sys.argv[1], sys.argv[2]
root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
spec = importlib.util.spec_from_file_location("hooks", os.path.join(root, "shared/gym/examples/env_reward.py"))
hooks = importlib.util.module_from_spec(spec)
spec.loader.exec_module(hooks)
low, high = hooks.REWARD_RANGE
EPISODE = 1000


def seed_of(path):
    return int(path.rsplit("seed", 1)[1].split(".")[0])


def lnt_curves():
    curves = {}
    for d in sorted(glob.glob(os.path.join(out, "lnt-seed*"))):
        f = os.path.join(d, "summary.json")
        if os.path.isdir(d) and os.path.exists(f):
            s = json.load(open(f))
            curves[seed_of(d)] = [(at, EPISODE * (low + (high - low) * r)) for at, r in s["eval_history"]]
    return curves


def sb3_curves():
    curves = {}
    for f in sorted(glob.glob(os.path.join(out, "sb3-seed*.jsonl"))):
        lines = [json.loads(l) for l in open(f) if l.strip()]
        if any(l.get("done") for l in lines):
            curves[seed_of(f)] = [(l["env_steps"], l["return"]) for l in lines if "return" in l]
    return curves


def at_grid(curve, grid):
    """The evaluation nearest each grid point (lnt evaluates at the first poll past it)."""
    return [min(curve, key=lambda p: abs(p[0] - g))[1] for g in grid]


def mean_sd(xs):
    return statistics.mean(xs), (statistics.stdev(xs) if len(xs) > 1 else 0.0)


lnt, sb3 = lnt_curves(), sb3_curves()
lines = [f"# lnt TD3 against Stable-Baselines3 TD3 on {env_id}", ""]
if lnt and sb3:
    # The SB3 grid, as far as every lnt run got (an interrupted run stops early).
    reach = min(c[-1][0] for c in lnt.values())
    grid = [at for at, _ in next(iter(sb3.values())) if at <= reach + 2000]
    lines += [
        f"Deterministic policy's episodic return (mean ± sd over seeds; lnt seeds {sorted(lnt)}, SB3 seeds {sorted(sb3)}).",
        "",
        "| env steps | lnt TD3 | SB3 TD3 | lnt / SB3 |",
        "|---:|---:|---:|---:|",
    ]
    for i, g in enumerate(grid):
        a = mean_sd([at_grid(c, [g])[0] for c in lnt.values()])
        b = mean_sd([c[i][1] for c in sb3.values() if len(c) > i])
        ratio = a[0] / b[0] if b[0] > 0 else float("nan")
        lines.append(f"| {g} | {a[0]:.0f} ± {a[1]:.0f} | {b[0]:.0f} ± {b[1]:.0f} | {ratio:.2f} |")
    lines.append("")
    lines.append("Final return per seed: lnt " + ", ".join(f"{s}: {c[-1][1]:.0f}" for s, c in sorted(lnt.items()))
                 + "; SB3 " + ", ".join(f"{s}: {c[-1][1]:.0f}" for s, c in sorted(sb3.items())) + ".")
    lines.append("")
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for name, curves, colour in (("lnt TD3", lnt, "tab:blue"), ("SB3 TD3", sb3, "tab:orange")):
        for s, c in curves.items():
            ax.plot([p[0] for p in c], [p[1] for p in c], color=colour, alpha=0.3, lw=1)
        means = [statistics.mean(at_grid(c, [g])[0] for c in curves.values()) for g in grid]
        ax.plot(grid, means, color=colour, lw=2.2, label=f"{name} (mean of {len(curves)} seeds)")
    ax.set_xlabel("env steps")
    ax.set_ylabel("episodic return (deterministic policy)")
    ax.set_title(f"TD3 on {env_id}: lnt against Stable-Baselines3")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "returns.png"), dpi=110)

speed_lnt = [json.load(open(f))["env_steps_per_s"] for f in sorted(glob.glob(os.path.join(out, "speed-lnt-*/summary.json")))]
speed_sb3 = []
for f in sorted(glob.glob(os.path.join(out, "speed-sb3-*.jsonl"))):
    done = [json.loads(l) for l in open(f) if '"done"' in l]
    speed_sb3 += [d["steps_per_s"] for d in done]
if speed_lnt and speed_sb3:
    a, b = statistics.median(speed_lnt), statistics.median(speed_sb3)
    lines += [
        "Training env steps per second (runs without evaluations, lnt and SB3 alternated; medians):",
        "",
        "| lnt TD3 | SB3 TD3 | lnt / SB3 |",
        "|---:|---:|---:|",
        f"| {a:.0f} ({', '.join(f'{x:.0f}' for x in speed_lnt)}) | {b:.0f} ({', '.join(f'{x:.0f}' for x in speed_sb3)}) | {a / b:.2f} |",
        "",
    ]


def speed_column(env_id):
    """The observation index of qvel[0] (forward speed), checked against the simulator; or None."""
    try:
        import gymnasium as gym
        import numpy as np

        env = gym.make(env_id)
        env.reset(seed=0)
        env.step(env.action_space.sample())
        u = env.unwrapped
        col = env.observation_space.shape[0] - u.model.nv
        ok = col >= 0 and np.isclose(u._get_obs()[col], u.data.qvel[0])
        return col if ok else None
    except Exception:
        return None


def lnt_final():
    """Per seed: (return per episode, mean episode steps, mean forward speed or None)."""
    col, finals = speed_column(env_id), {}
    for f in sorted(glob.glob(os.path.join(out, "lnt-seed*/final_trace.csv"))):
        rows = list(csv.DictReader(open(f, newline="")))
        episodes = {}
        for r in rows:
            episodes.setdefault(r["episode"], []).append(low + (high - low) * float(r["reward_forward"]))
        speed = statistics.mean(float(r[f"obs{col}"]) for r in rows) if col is not None else None
        finals[seed_of(os.path.dirname(f))] = (
            statistics.mean(sum(e) for e in episodes.values()),
            statistics.mean(len(e) for e in episodes.values()),
            speed,
        )
    return finals


def sb3_final():
    finals = {}
    for f in sorted(glob.glob(os.path.join(out, "sb3-seed*.jsonl"))):
        lines = [json.loads(l) for l in open(f) if l.strip()]
        evals = [l for l in lines if "return" in l]
        if any(l.get("done") for l in lines) and evals and "episode_steps" in evals[-1]:
            e = evals[-1]
            finals[seed_of(f)] = (e["return"], statistics.mean(e["episode_steps"]), e.get("x_velocity"))
    return finals


final = (lnt_final(), sb3_final())
if any(final):
    lines += [
        "The final policies (lnt: its checkpoint's evaluation, traced; SB3: its last evaluation), mean over seeds:",
        "",
        "| learner | seeds | return per episode | episode steps | forward speed (m/s) |",
        "|---|---|---:|---:|---:|",
    ]
    for name, f in zip(("lnt TD3", "SB3 TD3"), final):
        if not f:
            continue
        ret, length, speed = (statistics.mean(v[i] for v in f.values()) if all(v[i] is not None for v in f.values()) else None for i in range(3))
        lines.append(f"| {name} | {sorted(f)} | {ret:.0f} | {length:.0f} | {'–' if speed is None else f'{speed:.2f}'} |")
    lines.append("")
open(os.path.join(out, "table.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
