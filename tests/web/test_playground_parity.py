"""The playground's JavaScript (web/src) against Python, on the same PushT states.

Python hands MuJoCo integration states from scripted-expert rollouts (mj_getState with
mjSTATE_INTEGRATION: qpos, qvel, warm-start, ctrl...) to Node, which runs the page's own
modules on @mujoco/mujoco 3.14 (wasm). The two engines are one MuJoCo version built
twice, so a contact-free control step (50 substeps) is bit-identical in the whole state,
and a step with a pusher-block contact may differ, because contact amplifies last-bit
differences of the two builds' math. The tests therefore assert the distribution of the
positions (qpos, what the policy observes and the reader sees) after one control step;
velocities and the solver's warm-start are reported too. Observations and policy outputs
are plain functions of the state and must agree to 1e-5 everywhere. The measured figures
go to _build/test-artifacts/playground-parity.json.
"""

import json
import os
import shutil
import subprocess

import numpy as np
import pytest
from helpers import REPO_ROOT

pytestmark = pytest.mark.slow  # Node and wasm MuJoCo against Python

ARTIFACTS = REPO_ROOT / "_build" / "test-artifacts"
N_STATES = 2400
EXACT_SHARE, LOOSE_SHARE, LOOSE = 0.90, 0.05, 1e-6
FREE_RUNS = 10


def _env_config():
    import sys

    sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))
    # the very config the book build writes for the page
    from playground import env_config

    return env_config()


def _get_state(env):
    import mujoco

    state = np.empty(
        mujoco.mj_stateSize(env.model, mujoco.mjtState.mjSTATE_INTEGRATION)
    )
    mujoco.mj_getState(env.model, env.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    return state


def _expert_cases():
    """States along expert rollouts (seeds 0, 1, ...), each with the expert's action
    there."""
    from curriculum.common.envs.pusht.pusht_env import PushTEnv
    from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert

    env, expert, cases = PushTEnv(), ScriptedExpert(), []
    seed = 0
    while len(cases) < N_STATES:
        obs, done = env.reset(seed), False
        expert.reset()
        while not done and len(cases) < N_STATES:
            action = expert.act(obs)
            # Every 10th case sends the action tripled: beyond [-1, 1], so both sides
            # must clip it.
            sent = action * 3 if len(cases) % 10 == 0 else action
            cases.append(
                {"state": _get_state(env).tolist(), "action": [float(a) for a in sent]}
            )
            obs, _, done, _ = env.step(action)
        seed += 1
    return cases


def _python_step(env, state, action):
    """setState, then one control step substep by substep: the state after, and whether
    any substep had a pusher-block contact."""
    import mujoco

    mujoco.mj_setState(
        env.model, env.data, np.asarray(state), mujoco.mjtState.mjSTATE_INTEGRATION
    )
    env.data.ctrl[:] = (
        np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0) * env.MAX_SPEED
    )
    contact = False
    for _ in range(env.substeps):
        mujoco.mj_step(env.model, env.data)
        contact |= env.data.ncon > 0
    return _get_state(env), contact


@pytest.fixture(scope="module")
def parity(playground_policy, tmp_path_factory):
    import mujoco
    import onnxruntime

    from curriculum.common.envs.pusht.pusht_env import XML_PATH, PushTEnv

    node = shutil.which("node")
    if node is None:
        pytest.fail(
            "node is not installed; the playground's parity test needs Node 20 (apt-get"
            " install -y nodejs)"
        )
    if not (REPO_ROOT / "web" / "node_modules" / "@mujoco" / "mujoco").is_dir():
        pytest.fail(
            "web/node_modules is missing; run `cd web && npm ci` (make test does)"
        )
    env = PushTEnv()
    cases = _expert_cases()
    expected, contacts, obs_py, info_py = [], [], [], []
    for case in cases:
        mujoco.mj_setState(
            env.model,
            env.data,
            np.asarray(case["state"]),
            mujoco.mjtState.mjSTATE_INTEGRATION,
        )
        obs_py.append(env.observation())
        info_py.append(env.info())
        after, contact = _python_step(env, case["state"], case["action"])
        expected.append(after)
        contacts.append(contact)
    rng = np.random.default_rng(0)
    # well outside the demos
    far = rng.uniform(-1.0, 1.0, size=(100, PushTEnv.OBS_DIM)).astype(np.float32)
    obs_inputs = np.concatenate([np.array(obs_py[:900]), far])
    session = onnxruntime.InferenceSession(
        str(playground_policy), providers=["CPUExecutionProvider"]
    )
    actions_py = session.run(["action"], {"obs": obs_inputs})[0]

    # Free running: each of FREE_RUNS expert episodes replayed open loop from its start,
    # in both engines.
    free_runs, free_py = [], []
    for seed in range(FREE_RUNS):
        actions = [c["action"] for c in _expert_cases_for_seed(seed)]
        env.reset(seed)
        free_runs.append(
            {"start": [*env.block_pose(), *env.pusher_xy()], "actions": actions}
        )
        states = []
        for action in actions:
            env.step(np.asarray(action))
            states.append(_get_state(env))
        free_py.append(states)

    # Resets: Python draws the start from the seed; JS resets to that start.
    resets, reset_py = [], []
    for seed in range(100):
        env.reset(seed)
        resets.append([*env.block_pose(), *env.pusher_xy()])
        reset_py.append(_get_state(env))

    work = tmp_path_factory.mktemp("parity")
    payload = {
        "xml": str(XML_PATH),
        "env": _env_config(),
        "policy": str(playground_policy),
        "cases": cases,
        "obs_inputs": obs_inputs.tolist(),
        "free_runs": free_runs,
        "resets": resets,
    }
    (work / "in.json").write_text(json.dumps(payload))
    done = subprocess.run(
        [
            node,
            str(REPO_ROOT / "web" / "test" / "parity.mjs"),
            str(work / "in.json"),
            str(work / "out.json"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    js = json.loads((work / "out.json").read_text())

    # The state vector: time, qpos, qvel, (act: none), warm-start accelerations, ctrl,
    # applied forces.
    nq, nv = env.model.nq, env.model.nv
    diff = np.abs(np.array(js["after"]) - np.array(expected))
    # step_err: positions (qpos)
    full_err, step_err = (
        diff.max(axis=1),
        diff[:, 1 : 1 + nq].max(axis=1),
    )
    vel_err = diff[:, 1 + nq : 1 + nq + nv].max(axis=1)
    # per episode: control steps before the positions first differ by more than 1e-6
    free_within = []
    for js_run, py_run in zip(js["free_runs"], free_py, strict=True):
        err = np.abs(np.array(js_run) - np.array(py_run))[:, 1 : 1 + nq].max(axis=1)
        beyond = np.flatnonzero(err > LOOSE)
        free_within.append(int(beyond[0]) if len(beyond) else len(err))
    figures = {
        "states": len(cases),
        "states_with_contact": int(sum(contacts)),
        "control_step_bit_identical": int((step_err == 0).sum()),
        "control_step_beyond_1e-6": int((step_err > LOOSE).sum()),
        "control_step_worst": float(step_err.max()),
        "contact_states_bit_identical": int(
            ((step_err == 0) & np.array(contacts)).sum()
        ),
        "qvel_bit_identical": int((vel_err == 0).sum()),
        "qvel_beyond_1e-6": int((vel_err > LOOSE).sum()),
        "qvel_worst": float(vel_err.max()),
        "full_state_bit_identical": int((full_err == 0).sum()),
        "full_state_beyond_1e-6": int((full_err > LOOSE).sum()),
        "obs_worst": float(
            np.abs(np.array(js["obs"]) - np.array(obs_py, dtype=np.float64)).max()
        ),
        "policy_inputs": len(obs_inputs),
        "policy_worst": float(np.abs(np.array(js["actions"]) - actions_py).max()),
        "free_run_episode_steps": [len(run["actions"]) for run in free_runs],
        "free_run_steps_within_1e-6": free_within,
        "free_run_steps_within_1e-6_median": float(np.median(free_within)),
    }
    figures["reset_worst"] = float(
        np.abs(np.array(js["resets"]) - np.array(reset_py)).max()
    )
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "playground-parity.json").write_text(
        json.dumps(figures, indent=2) + "\n"
    )
    return {
        "figures": figures,
        "step_err": step_err,
        "full_err": full_err,
        "contacts": np.array(contacts),
        "js": js,
        "obs_py": obs_py,
        "info_py": info_py,
    }


def _expert_cases_for_seed(seed):
    from curriculum.common.envs.pusht.pusht_env import PushTEnv
    from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert

    env, expert = PushTEnv(), ScriptedExpert()
    obs, done, out = env.reset(seed), False, []
    expert.reset()
    while not done:
        action = expert.act(obs)
        out.append({"action": [float(a) for a in action]})
        obs, _, done, _ = env.step(action)
    return out


def test_at_least_500_states_are_handed_over_and_many_involve_contact(parity):
    figures = parity["figures"]
    assert figures["states"] >= 500
    assert figures["states_with_contact"] >= 100, figures


def test_most_control_steps_end_at_bit_identical_positions(parity):
    figures = parity["figures"]
    assert figures["control_step_bit_identical"] >= EXACT_SHARE * figures["states"], (
        figures
    )


def test_few_control_steps_end_more_than_1e_6_from_python_positions(parity):
    figures = parity["figures"]
    assert figures["control_step_beyond_1e-6"] <= LOOSE_SHARE * figures["states"], (
        figures
    )


def test_every_contact_free_control_step_is_bit_identical_in_the_whole_state(parity):
    differing = parity["full_err"] > 0
    assert not (differing & ~parity["contacts"]).any(), (
        "a contact-free control step differs from Python"
    )


def test_a_reset_to_the_start_python_drew_gives_python_s_state_bit_for_bit(parity):
    assert parity["figures"]["reset_worst"] == 0.0


def test_the_observation_matches_python_on_every_state(parity):
    assert parity["figures"]["obs_worst"] <= 1e-5, parity["figures"]


def test_pos_err_yaw_err_and_coverage_match_python_on_every_state(parity):
    for js, py in zip(parity["js"]["info"], parity["info_py"], strict=True):
        for key in ("pos_err", "yaw_err", "coverage"):
            assert abs(js[key] - py[key]) <= 1e-9, (key, js, py)


def test_success_matches_python_on_every_state(parity):
    assert [js["success"] for js in parity["js"]["info"]] == [
        py["success"] for py in parity["info_py"]
    ]


def test_the_policy_in_onnxruntime_web_matches_python_onnxruntime(parity):
    assert parity["figures"]["policy_worst"] <= 1e-5, parity["figures"]


def test_an_observation_layout_the_javascript_does_not_know_is_refused():
    script = (
        "import('./web/src/obs.js').then(m => { try { m.compileLayout(['pusher_x',"
        " 'pusher_z']); process.exit(3) } catch (e) { console.log(e.message) } })"
    )
    done = subprocess.run(
        ["node", "-e", script],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ},
    )
    assert done.returncode == 0 and 'unknown slot "pusher_z"' in done.stdout, (
        done.stdout,
        done.stderr,
    )
