"""Leave No Trace hooks for two Gymnasium MuJoCo tasks (pass with --gym-hooks).

Pusher-v5: the reset reward is high when the puck (observation 17:20) is back at its start.
HalfCheetah-v5 has no x in its observation (it is excluded by default); make the env with
`exclude_current_positions_from_observation=False` to use its reset reward.
"""

import numpy as np

# Pusher-v5's per-step reward lies in about [-4, 0]; lnt wants the forward reward in [0, 1].
REWARD_RANGE = (-4.0, 0.0)

PUCK_START = np.array([0.0, 0.0])


def reset_reward(obs):
    """1 with the puck at its start, falling off with its distance (m)."""
    return float(np.exp(-5.0 * np.linalg.norm(obs[17:19] - PUCK_START)))


def irreversible(obs):
    """Pusher's puck cannot leave its table, so no state is irreversible."""
    return False
