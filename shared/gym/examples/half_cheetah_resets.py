"""Leave No Trace hooks for Gymnasium's HalfCheetah-v5 (pass with --gym-hooks).

    deploy/lnt train --env gym:HalfCheetah-v5 --gym-hooks shared/gym/examples/half_cheetah_resets.py

HalfCheetah-v5 leaves the torso's x out of its observation by default; the reset task needs it,
so ENV_KWARGS puts it back: obs[0] is x, obs[1] the torso's height, obs[2] its pitch. The reset
reward is lnt's own cliff cheetah's (shared/envs/src/spec.rs): back near x = 0 and not on its back.
"""

import math

ENV_KWARGS = {"exclude_current_positions_from_observation": False}

# HalfCheetah-v5's reward per step is the forward speed (m/s) less 0.1 * |a|^2: about [-5, 15]
# for any gait; lnt rescales it linearly to [0, 1] (and clips outside).
REWARD_RANGE = (-5.0, 15.0)


def closeness(d, length):
    """1 at distance 0, falling linearly to 0 at `length`."""
    return min(max(1.0 - d / length, 0.0), 1.0)


def reset_reward(obs):
    """1 standing within 0.5 m of x = 0, dense out to 14 m; 0 on its back."""
    x, pitch = float(obs[0]), float(obs[2])
    if math.cos(pitch) <= 0.0:
        return 0.0
    return 0.75 * closeness(max(abs(x) - 0.5, 0.0), 1.0) + 0.25 * closeness(abs(x), 14.0)


def irreversible(obs):
    """HalfCheetah has no cliff: no state is irreversible."""
    return False
