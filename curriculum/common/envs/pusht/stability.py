"""When MuJoCo gives up on a step: its warnings, read from the data, and its log kept
out of the working tree.

A step that drives the simulation unstable (a NaN or huge value in qpos, qvel or qacc)
makes MuJoCo warn and reset the state to the model's qpos0, which for PushT puts the
block on the target: ``PushTEnv`` would grade that as a success. Written for the next
regeneration of the book's results, which makes such a step end the episode as a failure
named "unstable"; until then no run imports this module, and its tests hold what it
does.

MuJoCo also appends every warning to MUJOCO_LOG.TXT in the current directory, which for
a learner is the repo root. `keep_log_out_of_cwd` routes warnings to Python's `warnings`
instead, which the program can count, show or silence.
"""

import warnings

import mujoco
import numpy as np

# the warnings that mean the state is no longer the simulation's: MuJoCo reset it
UNSTABLE = {
    mujoco.mjtWarning.mjWARN_BADQPOS: "unstable (bad qpos)",
    mujoco.mjtWarning.mjWARN_BADQVEL: "unstable (bad qvel)",
    mujoco.mjtWarning.mjWARN_BADQACC: "unstable (bad qacc)",
}


class MujocoWarning(RuntimeWarning):
    """A warning MuJoCo raised (its text as the message)."""


def warning_counts(data: mujoco.MjData) -> np.ndarray:
    """int64[mjNWARNING]: how many times each MuJoCo warning has fired on DATA."""
    return np.array([w.number for w in data.warning], dtype=np.int64)


def unstable_since(before: np.ndarray, data: mujoco.MjData) -> str | None:
    """The name of the first instability warning that fired on DATA since BEFORE (from
    `warning_counts`), or None if the step stayed a simulation."""
    now = warning_counts(data)
    for warning, name in UNSTABLE.items():
        if now[int(warning)] > before[int(warning)]:
            return name
    return None


def _as_python_warning(text: str) -> None:
    warnings.warn(text.strip(), MujocoWarning, stacklevel=2)


def keep_log_out_of_cwd() -> None:
    """Send MuJoCo's warnings to Python's `warnings` instead of MUJOCO_LOG.TXT (and
    stderr). Process-wide; calling it twice is harmless."""
    mujoco.set_mju_user_warning(_as_python_warning)
