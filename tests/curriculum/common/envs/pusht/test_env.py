"""PushTEnv: the observation and action contract (see the env README), on real
MuJoCo."""

import hashlib
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from helpers import REPO_ROOT


def put(env, block_pose, pusher_xy=(0.33, 0.33)):
    """Place block and pusher by hand (pusher far away by default), at rest."""
    return env.place(block_pose, pusher_xy)


def test_observation_layout_and_dtype():
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    obs = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs.shape == (PushTEnv.OBS_DIM,) == (10,)
    px, py = env.pusher_xy()
    bx, by, yaw = env.block_pose()
    expected = [px, py, bx, by, np.sin(yaw), np.cos(yaw), 0.0, 0.0, 0.0, 1.0]
    np.testing.assert_array_equal(obs, np.array(expected, dtype=np.float32))
    assert len(PushTEnv.OBS_LAYOUT) == PushTEnv.OBS_DIM
    assert (
        PushTEnv.ACT_DIM == 2 and PushTEnv.CONTROL_HZ == 10 and PushTEnv.MAX_STEPS > 0
    )


def test_step_returns_obs_reward_done_info():
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    env.reset(seed=3)
    obs, reward, done, info = env.step(np.zeros(2, dtype=np.float32))
    assert obs.dtype == np.float32 and obs.shape == (10,)
    assert isinstance(reward, float) and isinstance(done, bool)
    assert set(info) >= {"pos_err", "yaw_err", "success", "coverage"}
    assert env.data.time == pytest.approx(1.0 / PushTEnv.CONTROL_HZ)


ROLLOUT_SCRIPT = """
import hashlib, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from curriculum.common.envs.pusht import PushTEnv
env = PushTEnv()
actions = np.random.default_rng(0).uniform(-1, 1, size=(60, 2)).astype(np.float32)
digest = hashlib.sha256(env.reset(seed=11).tobytes())
for action in actions:
    obs, reward, done, info = env.step(action)
    digest.update(obs.tobytes() + np.float64(reward).tobytes())
print(digest.hexdigest())
"""


def test_same_seed_and_actions_give_bitwise_identical_trajectories_across_processes():
    digests = [
        subprocess.run(
            [sys.executable, "-c", ROLLOUT_SCRIPT, str(REPO_ROOT)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        for _ in range(2)
    ]
    assert len(digests[0]) == 64 and digests[0] == digests[1]


def test_different_seeds_give_different_starts():
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    starts = {env.reset(seed=seed).tobytes() for seed in range(20)}
    assert len(starts) == 20


def test_out_of_range_action_is_clipped():
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    env.reset(seed=5)
    clipped = env.step(np.array([7.0, -3.0], dtype=np.float32))[0]
    env.reset(seed=5)
    at_limit = env.step(np.array([1.0, -1.0], dtype=np.float32))[0]
    np.testing.assert_array_equal(clipped, at_limit)


@pytest.mark.parametrize(
    "action", [np.zeros(3), np.zeros((1, 2)), np.float32(0.5), np.zeros(0)]
)
def test_wrong_shaped_action_raises_value_error(action):
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(2,\)"):
        env.step(action)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises_value_error(bad):
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([0.1, bad], dtype=np.float32))


def test_start_poses_cover_the_table_never_overlap_and_are_never_solved():
    from curriculum.common.envs.pusht import PushTEnv
    from curriculum.common.envs.pusht.pusht_env import PUSHER_RADIUS, distance_to_t

    env = PushTEnv()
    blocks, pushers = [], []
    for seed in range(300):
        env.reset(seed=seed)
        block, pusher = env.block_pose(), env.pusher_xy()
        assert distance_to_t(pusher, block) > PUSHER_RADIUS, (
            f"seed {seed}: pusher starts inside the block"
        )
        _, _, done, info = env.step(np.zeros(2))
        assert not info["success"], f"seed {seed}: start already solved"
        blocks.append(block)
        pushers.append(pusher)
    blocks, pushers = np.array(blocks), np.array(pushers)
    # Spread: block centres reach into every quadrant's far corner, yaw spans the
    # circle, pusher the table.
    for sign_x in (-1, 1):
        for sign_y in (-1, 1):
            assert np.any(
                (sign_x * blocks[:, 0] > 0.12) & (sign_y * blocks[:, 1] > 0.12)
            )
    assert blocks[:, 2].min() < -2.8 and blocks[:, 2].max() > 2.8
    assert np.abs(pushers).max() > 0.3


def test_coverage_is_exact_for_a_shifted_t():
    from curriculum.common.envs.pusht.pusht_env import T_AREA, coverage

    assert coverage((0.0, 0.0, 0.0)) == pytest.approx(1.0)
    assert coverage((0.5, 0.0, 0.3)) == 0.0
    # sliding the T sideways by d uncovers a strip d wide of the bar (0.05 high) and of
    # the stem (0.15)
    shift = 0.01
    assert coverage((shift, 0.0, 0.0)) == pytest.approx(
        1.0 - shift * (0.05 + 0.15) / T_AREA, abs=1e-9
    )


def test_coverage_agrees_with_a_fine_raster():
    from matplotlib.path import Path as PolygonPath

    from curriculum.common.envs.pusht.pusht_env import coverage, t_corners

    xs = np.arange(-0.2, 0.2, 0.001) + 0.0005  # 1 mm cell centres
    grid = np.stack(np.meshgrid(xs, xs), axis=-1).reshape(-1, 2)

    def inside_t(pose):
        return np.any(
            [PolygonPath(rect).contains_points(grid) for rect in t_corners(*pose)],
            axis=0,
        )

    target_cells = inside_t((0.0, 0.0, 0.0))
    for pose in [(0.03, -0.02, 0.4), (-0.05, 0.01, 2.0), (0.0, 0.04, -1.0)]:
        raster = np.sum(inside_t(pose) & target_cells) / np.sum(target_cells)
        assert coverage(pose) == pytest.approx(raster, abs=0.01)


def test_success_needs_both_position_and_yaw_within_tolerance():
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    cases = {
        (0.015, 0.0, 0.15): True,
        (0.025, 0.0, 0.0): False,
        (0.0, 0.0, 0.25): False,
        (0.0, 0.015, -0.15): True,
    }
    for pose, should_succeed in cases.items():
        env.reset(seed=0)  # a solved case ends its episode
        put(env, pose)
        # pusher far away: the block stays put
        _, reward, done, info = env.step(np.zeros(2))
        assert info["success"] is should_succeed, pose
        assert done is should_succeed
        assert reward == pytest.approx(info["coverage"] - 1.0)


def test_episode_ends_after_max_steps():
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    env.reset(seed=1)
    steps, done = 0, False
    while not done:
        _, _, done, info = env.step(np.zeros(2))
        steps += 1
    assert steps == PushTEnv.MAX_STEPS and not info["success"]


def test_gymnasium_registration_declares_spaces():
    import gymnasium

    from curriculum.common.envs.pusht import PushTEnv

    env = gymnasium.make("zero2robot/PushT-v0")
    assert (
        env.observation_space.shape == (10,)
        and env.observation_space.dtype == np.float32
    )
    assert (
        env.action_space.shape == (2,)
        and env.action_space.low.min() == -1
        and env.action_space.high.max() == 1
    )
    obs, info = env.reset(seed=4)
    np.testing.assert_array_equal(obs, PushTEnv().reset(seed=4))
    obs, reward, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    assert env.observation_space.contains(obs) and not terminated and not truncated
    from gymnasium.utils.env_checker import check_env

    # gymnasium's own API conformance checks
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_render_draws_a_top_down_rgb_frame():
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv(render_size=64)
    env.reset(seed=2)
    try:
        frame = env.render()
    except Exception as error:  # no GL backend on this machine
        pytest.skip(f"no offscreen GL backend for mujoco.Renderer: {error}")
    assert frame.shape == (64, 64, 3) and frame.dtype == np.uint8
    before = hashlib.sha256(frame.tobytes()).hexdigest()
    put(env, (0.15, -0.15, 1.0), pusher_xy=(-0.2, 0.2))
    # the picture follows the state
    assert hashlib.sha256(env.render().tobytes()).hexdigest() != before
    env.close()


def test_model_is_plain_mjcf_for_the_wasm_build():
    from curriculum.common.envs.pusht.pusht_env import XML_PATH

    root = ET.parse(XML_PATH).getroot()
    tags = {element.tag for element in root.iter()}
    assert not tags & {"mesh", "hfield", "plugin", "include", "extension", "texture"}
    assert root.find("option").get("timestep") == "0.002"


def test_a_solved_first_draw_is_redrawn():
    # Find seeds whose first draw (same order as sample_start) lands inside the success
    # region.
    from curriculum.common.envs.pusht import PushTEnv

    solved_first = []
    for seed in range(20_000):
        rng = np.random.default_rng(seed)
        bx, by = rng.uniform(
            -PushTEnv.BLOCK_START_HALF_RANGE, PushTEnv.BLOCK_START_HALF_RANGE, size=2
        )
        yaw = rng.uniform(-np.pi, np.pi)
        if np.hypot(bx, by) < PushTEnv.POS_TOL and abs(yaw) < PushTEnv.YAW_TOL:
            solved_first.append((seed, bx, by))
        if len(solved_first) == 3:
            break
    assert solved_first, "no seed with a solved first draw found; widen the search"
    env = PushTEnv()
    for seed, bx, by in solved_first:
        env.reset(seed=seed)
        assert env.block_pose()[:2] != (
            bx,
            by,
        ), f"seed {seed}: the solved draw was kept"
        assert not env.step(np.zeros(2))[3]["success"]


def test_step_before_reset_raises():
    from curriculum.common.envs.pusht import PushTEnv

    with pytest.raises(RuntimeError, match=r"before reset\(\)"):
        PushTEnv().step(np.zeros(2))


def test_an_episode_that_is_done_stays_over_until_reset():
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    env.reset(seed=0)
    put(env, (0.0, 0.0, 0.0))
    assert env.step(np.zeros(2))[2] is True
    for _ in range(2):  # every further step refuses, and the state stays where it ended
        with pytest.raises(RuntimeError, match="after done=True"):
            env.step(np.zeros(2))
    assert env.data.time == pytest.approx(1.0 / PushTEnv.CONTROL_HZ)
    env.reset(seed=0)
    assert env.step(np.zeros(2))[2] is False  # a new episode steps again


def test_displace_block_moves_it_in_world_coordinates_and_leaves_it_at_rest():
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    env.reset(seed=4)
    for _ in range(3):
        env.step(np.array([0.3, -0.2], dtype=np.float32))
    env.data.qvel[:] = 0.5  # a block in motion
    (bx, by, yaw), time_before = env.block_pose(), env.data.time
    env.displace_block(0.05, -0.03)
    assert env.block_pose() == pytest.approx((bx + 0.05, by - 0.03, yaw), abs=1e-12)
    for name in ("block_x", "block_y", "block_yaw"):
        assert env.data.qvel[env.model.joint(name).dofadr[0]] == 0.0
    # forward kinematics already follow the new pose
    body = env.data.body("block").xpos[:2]
    np.testing.assert_allclose(body, (bx + 0.05, by - 0.03), atol=1e-9)
    assert env.data.time == time_before
    obs = env.step(np.zeros(2))[0]  # the episode goes on from the new place
    assert obs[2:4] == pytest.approx((bx + 0.05, by - 0.03), abs=2e-3)


def test_displace_block_before_reset_raises():
    from curriculum.common.envs.pusht import PushTEnv

    with pytest.raises(RuntimeError, match="reset"):
        PushTEnv().displace_block(0.01, 0.0)


def test_block_target_distance_reads_one_observation_or_an_array():
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    obs = np.stack([env.reset(seed=s) for s in range(5)])
    each = [env.block_target_distance(o) for o in obs]
    np.testing.assert_array_equal(env.block_target_distance(obs), each)
    bx, by, _ = env.block_pose()
    # the target is the origin
    assert each[-1] == pytest.approx(np.hypot(bx, by), abs=1e-6)
    assert env.block_target_distance(obs).dtype == np.float32


def test_obs_layout_is_the_state_then_the_environment_state():
    from curriculum.common.envs.pusht import PushTEnv

    assert PushTEnv.OBS_LAYOUT == PushTEnv.STATE_LAYOUT + PushTEnv.ENV_STATE_LAYOUT
    assert (len(PushTEnv.STATE_LAYOUT), len(PushTEnv.ENV_STATE_LAYOUT)) == (2, 8)


NO_GL_SCRIPT = """
import sys
from curriculum.common.envs.pusht import PushTEnv
env = PushTEnv()
env.reset(seed=0)
for _ in range(5):
    env.step([0.5, -0.5])
maps = open("/proc/self/maps").read()
loaded = [lib for lib in ("libGL", "libEGL", "libOSMesa") if lib in maps]
print("OpenGL" in sys.modules, loaded)
"""


def test_importing_and_stepping_the_env_loads_no_gl_library(repo_root):
    env = {**os.environ, "PYTHONPATH": str(repo_root)}
    env.pop("MUJOCO_GL", None)  # as a learner's shell has it
    out = subprocess.run(
        [sys.executable, "-c", NO_GL_SCRIPT],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.split("\n")[-2] == "False []"


HIDE_OSMESA = """
lib=$(python3 -c 'import ctypes.util, sys; sys.stdout.write(ctypes.util.find_library("OSMesa") or "")')
[ -n "$lib" ] && for dir in /usr/lib/x86_64-linux-gnu /lib/x86_64-linux-gnu /usr/lib64 /usr/lib; do
    [ -e "$dir/$lib" ] && mount --bind /dev/null "$(readlink -f "$dir/$lib")"
done
exec "$@"
"""


@pytest.mark.skipif(
    shutil.which("unshare") is None, reason="needs unshare(1) to hide libOSMesa"
)
def test_render_without_a_gl_library_fails_with_one_line_naming_the_package(repo_root):
    # A private mount namespace where libOSMesa cannot load: a real machine without it.
    probe = subprocess.run(
        ["unshare", "-m", "--propagation", "private", "true"], capture_output=True
    )
    if probe.returncode != 0:
        pytest.skip("unshare -m is not permitted here")
    script = (
        "from curriculum.common.envs.pusht import PushTEnv\n"
        "env = PushTEnv(); env.reset(seed=0); env.step([0, 0])\n"
        "try:\n    env.render()\nexcept Exception as error:\n"
        "    print(type(error).__name__, error)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(repo_root)}
    env.pop("MUJOCO_GL", None)
    out = subprocess.run(
        [
            "unshare",
            "-m",
            "--propagation",
            "private",
            "sh",
            "-c",
            HIDE_OSMESA,
            "sh",
            sys.executable,
            "-c",
            script,
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = out.stdout.strip().splitlines()
    assert out.returncode == 0 and len(lines) == 1, out.stdout + out.stderr
    assert lines[0].startswith("NoGLError cannot render") and "libosmesa6" in lines[0]


@pytest.mark.skipif(
    shutil.which("unshare") is None, reason="needs unshare(1) to hide libOSMesa"
)
@pytest.mark.parametrize("program", ["import and render", "gen_demos"])
def test_mujoco_gl_osmesa_set_by_the_user_without_libosmesa_is_one_line(
    repo_root, tmp_path, program
):
    # The user's own MUJOCO_GL=osmesa, in a mount namespace where libOSMesa cannot load:
    # `import mujoco` would die in PyOpenGL (glGetError on None); it must read as when
    # unset.
    probe = subprocess.run(
        ["unshare", "-m", "--propagation", "private", "true"], capture_output=True
    )
    if probe.returncode != 0:
        pytest.skip("unshare -m is not permitted here")
    script = (
        "from curriculum.common.envs.pusht import PushTEnv\n"
        "env = PushTEnv(); env.reset(seed=0); env.step([0, 0])\n"
        "try:\n    env.render()\nexcept Exception as error:\n"
        "    print(type(error).__name__, error)\n"
    )
    gen_demos = repo_root / "curriculum" / "common" / "envs" / "pusht" / "gen_demos.py"
    argv = (
        ["-c", script]
        if program == "import and render"
        else [str(gen_demos), "--episodes", "1", "--out", str(tmp_path / "d")]
    )
    env = {**os.environ, "PYTHONPATH": str(repo_root), "MUJOCO_GL": "osmesa"}
    command = [
        "unshare",
        "-m",
        "--propagation",
        "private",
        "sh",
        "-c",
        HIDE_OSMESA,
        "sh",
    ]
    out = subprocess.run(
        [*command, sys.executable, *argv],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    text = out.stdout if program == "import and render" else out.stderr
    lines = text.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stdout + out.stderr
    assert "libosmesa6" in lines[0] and "cannot render" in lines[0], lines[0]
    assert out.returncode == (0 if program == "import and render" else 1)
    assert not (tmp_path / "d").exists()


def test_place_sets_both_poses_at_rest_and_refuses_before_reset():
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    with pytest.raises(RuntimeError, match="call reset"):
        env.place((0.0, 0.0, 0.0), (0.2, 0.2))
    env.reset(seed=4)
    env.data.qvel[:] = 0.5
    obs = env.place((0.1, -0.05, 0.3), (-0.2, 0.25))
    np.testing.assert_array_equal(obs, env.observation())
    assert env.block_pose() == pytest.approx((0.1, -0.05, 0.3))
    assert env.pusher_xy() == pytest.approx((-0.2, 0.25))
    assert not env.data.qvel.any()
    assert env.info()["pos_err"] == pytest.approx(np.hypot(0.1, 0.05))
