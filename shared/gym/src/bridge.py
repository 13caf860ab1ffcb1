"""The Python side of lnt's Gymnasium bridge.

One Gymnasium env with Box observation and action spaces, the user's Leave No Trace hooks, and the
conversions between them and lnt's tasks, so that lnt crosses into Python once per step. lnt maps
its actions in [-1, 1]^d onto the env's action box itself and hands them over as float64 bytes;
observations leave as float32 bytes.

The hooks module (a file path or an importable module) may define:
- reset_reward(obs) -> float in [0, 1]: r_r, required for Leave No Trace;
- irreversible(obs) -> bool: ground truth, counted like lnt's own tasks' (default: never);
- forward_reward(obs, action, reward) -> float in [0, 1], or REWARD_RANGE = (low, high), which
  rescales the env's reward linearly and clips it to [0, 1] (one of the two is required);
- ENV_KWARGS = {...}: keyword arguments of gym.make (an env id only);
- hard_reset(env, seed) -> obs: what a hard reset does (default: env.reset(seed=seed), seed None
  after the first), for an env whose reset needs more (a robot driver's homing, say).

The env's TimeLimit wrapper is taken off (its limit becomes lnt's episode length T): under Leave
No Trace a forward episode begins where a reset ended, not at env.reset, and the controller
enforces T for both kinds of episode.
"""

import importlib
import importlib.util
import math

import numpy as np


class HookError(Exception):
    """A hook is missing, raised, or returned a value out of its range."""


def load_module(where):
    """A module from a file path (ending in .py) or an importable name."""
    if where.endswith(".py"):
        spec = importlib.util.spec_from_file_location("lnt_user_module", where)
        if spec is None:
            raise HookError(f"cannot load the Python file '{where}'")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    return importlib.import_module(where)


def unit(name, value):
    """A hook's value, checked to be a finite number in [0, 1]."""
    v = float(value)
    if not (math.isfinite(v) and 0.0 <= v <= 1.0):
        raise HookError(f"{name} returned {v}, outside [0, 1]")
    return v


class Bridge:
    def __init__(self, target, hooks, need_reset_reward):
        import gymnasium as gym

        self.hooks = load_module(hooks) if hooks else None
        get = lambda name: getattr(self.hooks, name, None) if self.hooks else None
        kwargs = get("ENV_KWARGS") or {}
        if not isinstance(kwargs, dict):
            raise HookError(f"ENV_KWARGS must be a dict of gym.make's keyword arguments, got {kwargs!r}")
        if ":" in target:
            if kwargs:
                raise HookError("ENV_KWARGS applies to an env id; a constructor (module:callable) takes none")
            module, callable_name = target.rsplit(":", 1)
            make = getattr(load_module(module), callable_name, None)
            if make is None:
                raise HookError(f"the module '{module}' has no '{callable_name}'")
            self.env = make()
            if not isinstance(self.env, gym.Env):
                raise HookError(f"{target} returned {type(self.env).__name__}, not a gymnasium.Env")
        else:
            self.env = gym.make(target, **kwargs)
        self.max_steps = self._take_off_time_limit(gym)
        for what, space in (("observation", self.env.observation_space), ("action", self.env.action_space)):
            if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
                raise HookError(f"the env's {what} space is {space}; lnt needs a one-dimensional Box")
        low, high = self.env.action_space.low.astype(np.float64), self.env.action_space.high.astype(np.float64)
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise HookError(f"the env's action space {self.env.action_space} is unbounded")
        self.low, self.high = low, high
        self.reset_reward = get("reset_reward")
        self.irreversible = get("irreversible")
        self.forward_reward = get("forward_reward")
        self.hard_reset = get("hard_reset")
        self.reward_range = get("REWARD_RANGE")
        if need_reset_reward and self.reset_reward is None:
            raise HookError("Leave No Trace needs reset_reward(obs) in the hooks module (--gym-hooks)")
        if self.forward_reward is None and self.reward_range is None:
            raise HookError("the hooks module (--gym-hooks) must define forward_reward(obs, action, reward) or REWARD_RANGE = (low, high)")
        if self.reward_range is not None:
            lo, hi = (float(x) for x in self.reward_range)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise HookError(f"REWARD_RANGE must be two finite numbers, low < high; got {self.reward_range}")
            self.reward_range = (lo, hi)

    def _take_off_time_limit(self, gym):
        """Removes every TimeLimit wrapper from the env's chain; returns the smallest limit, or 0."""
        limits, parent, env = [], None, self.env
        while isinstance(env, gym.Wrapper):
            if isinstance(env, gym.wrappers.TimeLimit):
                limits.append(int(env._max_episode_steps))
                if parent is None:
                    self.env = env.env
                else:
                    parent.env = env.env
            else:
                parent = env
            env = env.env
        if not limits and self.env.spec is not None and self.env.spec.max_episode_steps:
            limits.append(int(self.env.spec.max_episode_steps))
        return min(limits) if limits else 0

    def bounds(self):
        """The action box: (low, high), lists of floats."""
        return self.low.tolist(), self.high.tolist()

    def shape(self):
        """(observation size, action size, episode steps or 0, seconds per step or 0)."""
        dt = float(getattr(self.env.unwrapped, "dt", 0.0) or 0.0)
        return self.env.observation_space.shape[0], self.env.action_space.shape[0], self.max_steps, dt

    def _state(self, obs):
        rr = unit("reset_reward", self.reset_reward(obs)) if self.reset_reward else 0.0
        irreversible = bool(self.irreversible(obs)) if self.irreversible else False
        return rr, irreversible

    def reset(self, seed):
        if self.hard_reset is not None:
            obs = self.hard_reset(self.env, seed)
        else:
            obs, _ = self.env.reset(seed=seed)
        obs = np.asarray(obs, dtype=np.float64)
        rr, irreversible = self._state(obs)
        return obs.astype(np.float32).tobytes(), rr, irreversible

    def step(self, action):
        a = np.frombuffer(action, dtype=np.float64)
        obs, reward, terminated, truncated, _ = self.env.step(a)
        obs = np.asarray(obs, dtype=np.float64)
        if self.forward_reward is not None:
            rf = unit("forward_reward", self.forward_reward(obs, a, float(reward)))
        else:
            lo, hi = self.reward_range
            rf = min(1.0, max(0.0, (float(reward) - lo) / (hi - lo)))
        rr, irreversible = self._state(obs)
        return obs.astype(np.float32).tobytes(), rf, rr, bool(terminated), bool(truncated), irreversible
