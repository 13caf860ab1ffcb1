"""Leave No Trace hooks for Gymnasium's Pusher-v5 (pass with --gym-hooks).

    deploy/lnt train --env gym:Pusher-v5 --gym-hooks shared/gym/examples/pusher_resets.py

Pusher-v5's observation: 7 joint angles, 7 joint velocities, then the fingertip, the puck
(obs[17:20]) and the goal (obs[20:23]) as xyz. A hard reset (env.reset) puts the arm straight
(every joint angle 0) and the puck somewhere in the start region: x in [0.25, 0.65], y in
[-0.35, -0.05], at least 0.17 m from the goal (0.45, -0.05).

The reset reward is lnt's own pusher's (shared/envs/src/spec.rs) on Gymnasium's geometry: the
puck back in its start region, with the arm's reach towards the puck as shaping while the puck
is away and the arm's straight pose once it is back, so that a reset leaves the arm where a
hard reset would and the forward policy starts from what it learned on.
"""

import numpy as np

# Pusher-v5's reward per step (-distances - 0.1 * |a|^2) lies in about [-4, 0]; lnt wants the
# forward reward in [0, 1]: it is rescaled linearly from this range and clipped.
REWARD_RANGE = (-4.0, 0.0)

START_LOW = np.array([0.25, -0.35])
START_HIGH = np.array([0.65, -0.05])
GOAL = np.array([0.45, -0.05])
GOAL_CLEARANCE = 0.17


def closeness(d, length):
    """1 at distance 0, falling linearly to 0 at `length`."""
    return float(np.clip(1.0 - d / length, 0.0, 1.0))


def distance_to_start(puck):
    """How far (m) the puck is from the start region (0 inside it)."""
    outside_box = np.linalg.norm(np.maximum(START_LOW - puck, 0.0) + np.maximum(puck - START_HIGH, 0.0))
    too_near_goal = max(GOAL_CLEARANCE - float(np.linalg.norm(puck - GOAL)), 0.0)
    return max(float(outside_box), too_near_goal)


def reset_reward(obs):
    """1 with the puck in its start region and the arm straight; above 0.7 is a reset."""
    angles, tip, puck = obs[:7], obs[14:16], obs[17:19]
    back = closeness(distance_to_start(puck), 0.3)
    home = closeness(float(np.linalg.norm(angles)), 1.5)
    reach = closeness(float(np.linalg.norm(tip - puck)), 1.0)
    return 0.6 * back + 0.4 * (back * home + (1.0 - back) * reach)


def irreversible(obs):
    """The puck cannot leave Pusher's table: no state is irreversible."""
    return False
