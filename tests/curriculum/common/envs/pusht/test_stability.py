"""stability.py: an unstable step is named from MuJoCo's own warning counters, a stable
one is not, and MuJoCo's log goes to Python's warnings instead of the working tree."""

import os
import subprocess
import sys
import textwrap

import numpy as np
from helpers import REPO_ROOT


def test_a_stable_step_is_not_named_and_a_blown_up_one_is(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs the warning to ./MUJOCO_LOG.TXT
    from curriculum.common.envs.pusht import PushTEnv
    from curriculum.common.envs.pusht.stability import unstable_since, warning_counts

    env = PushTEnv()
    env.reset(seed=10_000)
    before = warning_counts(env.data)
    env.step(np.array([0.5, -0.5]))
    assert unstable_since(before, env.data) is None
    before = warning_counts(env.data)
    env.displace_block(1e11, 0.0)  # far past anything physical
    _, _, done, info = env.step(np.zeros(2))
    assert unstable_since(before, env.data) == "unstable (bad qpos)"
    # what the next regeneration fixes: today the reset state is graded a success
    assert done and info["success"]


def test_mujocos_log_goes_to_python_warnings_not_the_working_directory(tmp_path):
    program = textwrap.dedent(
        """
        import warnings
        import numpy as np
        from curriculum.common.envs.pusht import PushTEnv
        from curriculum.common.envs.pusht.stability import MujocoWarning, keep_log_out_of_cwd

        keep_log_out_of_cwd()
        env = PushTEnv()
        env.reset(seed=10_000)
        env.displace_block(1e11, 0.0)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            env.step(np.zeros(2))
        assert [w.category for w in caught] == [MujocoWarning], caught
        assert "unstable" in str(caught[0].message), caught[0].message
        """
    )
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", program],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert list(tmp_path.iterdir()) == []  # no MUJOCO_LOG.TXT
    assert "WARNING" not in done.stderr  # nor MuJoCo's own print
