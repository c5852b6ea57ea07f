"""PushT in MuJoCo: the environment, its scripted expert and the demo generator.

    from curriculum.common.envs.pusht import (
        PushTBatch, PushTEnv, ScriptedExpert, gen_demos)

Importing this package also registers the gymnasium id ``zero2robot/PushT-v0``.
"""

from . import gen_demos
from .batch import PushTBatch
from .gym_env import register
from .pusht_env import PushTEnv
from .scripted_expert import ScriptedExpert

register()

__all__ = ["PushTBatch", "PushTEnv", "ScriptedExpert", "gen_demos"]
