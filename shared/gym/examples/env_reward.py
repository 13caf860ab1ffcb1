"""The env's own reward, for plain episodic TD3 on Gymnasium's MuJoCo locomotion envs
(HalfCheetah-v5, Walker2d-v5, ...; deploy/lnt bench learn): the forward reward only, the
observation Gymnasium's default, as Stable-Baselines3 sees it.

The reward per step (HalfCheetah: forward speed less 0.1 * |a|^2; Walker2d: 1 while healthy,
plus forward speed, less 0.001 * |a|^2) is rescaled linearly from this range to [0, 1]; no gait
reaches its ends, so a rescaled reward r is the env's -5 + 20 * r, and the learner's
forward.reward_shift = 0.25, forward.reward_scale = 20 give it back.
"""

REWARD_RANGE = (-5.0, 15.0)
