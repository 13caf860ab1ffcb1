"""Stable-Baselines3's TD3 on a Gymnasium env with lnt's forward-agent settings, for
`deploy/lnt bench learn`: the deterministic policy's episodic return every EVAL_EVERY env steps,
and the training env steps per second (evaluations excluded), as JSON lines on stdout. An
evaluation's line also has its episodes' lengths and, when the env's info has it, the mean
x_velocity over their steps.

    python sb3_td3.py ENV STEPS SEED EVAL_EVERY EVAL_EPISODES THREADS [ACTIVATION [LOW HIGH]]

ACTIVATION is SB3's hidden nonlinearity, relu (its default) or tanh (lnt's and the paper's).
LOW HIGH rescale the training reward to [0, 1] as lnt's REWARD_RANGE does (clipped); the
evaluation's returns stay the env's own.
"""

import json
import sys
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise


def episode(model, env, seed):
    """The deterministic policy's episode: (return, steps, the sum of info's x_velocity or None)."""
    obs, _ = env.reset(seed=seed)
    total, steps, speed, done = 0.0, 0, 0.0, False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        steps += 1
        speed = speed + info["x_velocity"] if speed is not None and "x_velocity" in info else None
        done = terminated or truncated
    return total, steps, speed


class Evaluations(BaseCallback):
    """Evaluates at every EVAL_EVERY env steps and keeps the time it took out of the training time."""

    def __init__(self, env_id, every, episodes, seed):
        super().__init__()
        self.env = gym.make(env_id)
        self.every, self.episodes, self.seed = every, episodes, seed
        self.eval_seconds = 0.0

    def _on_step(self):
        if self.num_timesteps % self.every == 0:
            t = time.perf_counter()
            runs = [episode(self.model, self.env, 10_000 + self.seed * 100 + i) for i in range(self.episodes)]
            self.eval_seconds += time.perf_counter() - t
            returns = [r for r, _, _ in runs]
            line = {"env_steps": self.num_timesteps, "return": float(np.mean(returns)), "returns": returns,
                    "episode_steps": [n for _, n, _ in runs]}
            if all(v is not None for _, _, v in runs):
                line["x_velocity"] = sum(v for _, _, v in runs) / sum(n for _, n, _ in runs)
            print(json.dumps(line), flush=True)
        return True


def main():
    env_id, steps, seed, every, episodes, threads = sys.argv[1], *map(int, sys.argv[2:7])
    activation = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh}[sys.argv[7] if len(sys.argv) > 7 else "relu"]
    torch.set_num_threads(threads)
    env = gym.make(env_id)
    if len(sys.argv) > 9:
        low, high = float(sys.argv[8]), float(sys.argv[9])
        env = gym.wrappers.TransformReward(env, lambda r: min(1.0, max(0.0, (r - low) / (high - low))))
    act = env.action_space.shape[0]
    model = TD3(
        "MlpPolicy",
        env,
        learning_rate=1e-3,
        buffer_size=500_000,
        learning_starts=1000,
        batch_size=64,
        tau=0.005,
        gamma=0.99,
        train_freq=1,
        gradient_steps=1,
        action_noise=NormalActionNoise(np.zeros(act), 0.1 * np.ones(act)),
        policy_delay=2,
        target_policy_noise=0.2,
        target_noise_clip=0.5,
        policy_kwargs=dict(net_arch=[400, 300], activation_fn=activation),
        device="cpu",
        seed=seed,
        verbose=0,
    )
    callback = Evaluations(env_id, every, episodes, seed)
    t = time.perf_counter()
    model.learn(steps, callback=callback)
    wall = time.perf_counter() - t
    train = wall - callback.eval_seconds
    print(json.dumps({
        "done": True, "env_steps": steps, "train_s": train, "steps_per_s": steps / train,
        "torch": torch.__version__, "threads": torch.get_num_threads(),
    }), flush=True)


if __name__ == "__main__":
    main()
