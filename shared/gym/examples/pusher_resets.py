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

import math

# Pusher-v5's reward per step (-distances - 0.1 * |a|^2) lies in about [-4, 0]; lnt wants the
# forward reward in [0, 1]: it is rescaled linearly from this range and clipped.
REWARD_RANGE = (-4.0, 0.0)

START_LOW = (0.25, -0.35)
START_HIGH = (0.65, -0.05)
GOAL = (0.45, -0.05)
GOAL_CLEARANCE = 0.17

# The hooks run at every step: plain Python on a list of floats costs a few microseconds, where
# numpy's per-call overhead on 2- and 7-element arrays would cost tens.


def closeness(d, length):
    """1 at distance 0, falling linearly to 0 at `length`."""
    return min(max(1.0 - d / length, 0.0), 1.0)


def distance_to_start(x, y):
    """How far (m) the puck at (x, y) is from the start region (0 inside it)."""
    dx = max(START_LOW[0] - x, 0.0, x - START_HIGH[0])
    dy = max(START_LOW[1] - y, 0.0, y - START_HIGH[1])
    too_near_goal = max(GOAL_CLEARANCE - math.hypot(x - GOAL[0], y - GOAL[1]), 0.0)
    return max(math.hypot(dx, dy), too_near_goal)


def reset_reward(obs):
    """1 with the puck in its start region and the arm straight; above 0.7 is a reset."""
    o = obs.tolist()
    tip_x, tip_y, puck_x, puck_y = o[14], o[15], o[17], o[18]
    back = closeness(distance_to_start(puck_x, puck_y), 0.3)
    home = closeness(math.sqrt(sum(q * q for q in o[:7])), 1.5)
    reach = closeness(math.hypot(tip_x - puck_x, tip_y - puck_y), 1.0)
    return 0.6 * back + 0.4 * (back * home + (1.0 - back) * reach)


def irreversible(obs):
    """The puck cannot leave Pusher's table: no state is irreversible."""
    return False
