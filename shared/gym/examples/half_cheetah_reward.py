"""HalfCheetah-v5 for plain episodic TD3 (deploy/lnt bench learn): the forward reward only, the
observation Gymnasium's default, as Stable-Baselines3 sees it.

The reward per step (forward speed less 0.1 * |a|^2) is rescaled linearly from this range to
[0, 1]; no gait reaches its ends, so the episodic return is 1000 * (-5 + 20 * r) for a mean
rescaled reward r over a 1000-step episode.
"""

REWARD_RANGE = (-5.0, 15.0)
