"""The gymnasium face of PushTEnv: ``gymnasium.make("zero2robot/PushT-v0")``.

A thin adapter: same dynamics, same seeds; it only translates to gymnasium's (obs, info)
/ (obs, reward, terminated, truncated, info) conventions and declares the spaces.
"""

import gymnasium
import numpy as np

from .pusht_env import PushTEnv

ENV_ID = "zero2robot/PushT-v0"


class PushTGymEnv(gymnasium.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": PushTEnv.CONTROL_HZ}

    def __init__(self, render_mode=None, render_size=96):
        self.env = PushTEnv(render_size=render_size)
        self.render_mode = render_mode
        # Positions stay within the table (+-0.35 m, with room for a block pushed off
        # it); sin/cos in [-1, 1].
        self.observation_space = gymnasium.spaces.Box(
            -1.0, 1.0, shape=(PushTEnv.OBS_DIM,), dtype=np.float32
        )
        self.action_space = gymnasium.spaces.Box(
            -1.0, 1.0, shape=(PushTEnv.ACT_DIM,), dtype=np.float32
        )

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is None:  # gymnasium's own seeded generator picks the start seed
            seed = int(self.np_random.integers(2**31))
        return self.env.reset(seed=seed), {}

    def step(self, action):
        obs, reward, done, info = self.env.step(action)
        terminated = info["success"]
        return obs, reward, terminated, done and not terminated, info

    def render(self):
        return self.env.render()

    def close(self):
        self.env.close()


def register():
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID, entry_point=f"{__name__}:PushTGymEnv", max_episode_steps=None
        )
