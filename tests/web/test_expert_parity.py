"""Chapter 1.4's page asks web/src/expert.js what the scripted expert would do: it must
be scripted_expert.py's answer, phase and all, on states a policy reaches.

Python plays real PushTEnv episodes the way dagger.py's `play` does, one ScriptedExpert
per episode shown every state in order, while the action run is mostly not the
expert's (its action with noise, or a random one held for a few steps, as a drifting
policy's would be), so the states leave the expert's own paths and the phase switches
both ways. Node runs expert.js over the same observations in the same order, and
every action must match to ACTION_TOL, the phase at every step exactly, and the plan
(contact, direction, depth). Two negative controls: the check fails when the JS expert
forgets its phase (reset before every step, a memoryless expert), and when one
constant is off by a millimetre. The figures go to
_build/test-artifacts/expert-parity.json.
"""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from helpers import REPO_ROOT

pytestmark = pytest.mark.slow  # Node against Python over thousands of states

ARTIFACTS = REPO_ROOT / "_build" / "test-artifacts"
EPISODES = 40
ACTION_TOL = 1e-6  # float32 actions of size ~1: a few ulp
PLAN_TOL = 1e-9


def _configs():
    sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))
    from playground import env_config
    from playground_expert import expert_config

    return expert_config(), env_config()


def play_episodes(count=EPISODES, first_seed=50_000):
    """Episodes with the expert riding along: per step the observation, the expert's
    action and phase after it, and its plan; the driver is mostly someone else."""
    from curriculum.common.envs.pusht.pusht_env import PushTEnv
    from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert

    env, rng, episodes = PushTEnv(), np.random.default_rng(0), []
    for seed in range(first_seed, first_seed + count):
        obs, done, expert = env.reset(seed), False, ScriptedExpert()
        steps, held, hold = [], None, 0
        while not done:
            # act() plans on the float64 observation: so does this
            contact, direction, depth = expert.plan(obs.astype(np.float64))
            action = expert.act(obs)
            steps.append(
                {
                    "obs": obs.tolist(),
                    "action": action.tolist(),
                    "pushing": expert.pushing,
                    "plan": [*contact.tolist(), *direction.tolist(), depth],
                }
            )
            if hold == 0 and rng.random() < 0.05:  # a random action, held a while
                held, hold = rng.uniform(-1, 1, 2), int(rng.integers(2, 8))
            if hold:
                sent, hold = held, hold - 1
            elif rng.random() < 0.5:
                sent = action
            else:
                sent = action + rng.normal(0, 0.4, 2)
            obs, _, done, _ = env.step(np.clip(sent, -1, 1).astype(np.float32))
        episodes.append(steps)
    return episodes


def run_js(episodes, work, perturb=None):
    node = shutil.which("node")
    if node is None:
        pytest.fail("node is not installed; this test needs Node 20")
    expert, env = _configs()
    payload = {
        "expert": expert,
        "env": env,
        "episodes": [[s["obs"] for s in e] for e in episodes],
        "perturb": perturb or {},
    }
    (work / "in.json").write_text(json.dumps(payload))
    done = subprocess.run(
        [
            node,
            str(REPO_ROOT / "web" / "test" / "expert.mjs"),
            str(work / "in.json"),
            str(work / "out.json"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads((work / "out.json").read_text())


def compare(episodes, js):
    """Worst action and plan differences, and the steps whose phase differs."""
    py_actions = np.array([s["action"] for e in episodes for s in e])
    js_actions = np.array([a for e in js["actions"] for a in e])
    py_phase = [s["pushing"] for e in episodes for s in e]
    js_phase = [p for e in js["pushing"] for p in e]
    py_plan = np.array([s["plan"] for e in episodes for s in e])
    js_plan = np.array(
        [[*p["contact"], *p["direction"], p["depth"]] for e in js["plans"] for p in e]
    )
    return {
        "states": len(py_phase),
        "action_worst": float(np.abs(js_actions - py_actions).max()),
        "plan_worst": float(np.abs(js_plan - py_plan).max()),
        "phase_mismatches": sum(
            a != b for a, b in zip(py_phase, js_phase, strict=True)
        ),
        "pushing_steps": sum(py_phase),
        "phase_switches": sum(
            a["pushing"] != b["pushing"]
            for e in episodes
            for a, b in zip(e, e[1:], strict=False)
        ),
    }


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    episodes = play_episodes()
    js = run_js(episodes, tmp_path_factory.mktemp("expert"))
    figures = compare(episodes, js) | {"ms_per_state_node": js["ms_per_act"]}
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "expert-parity.json").write_text(json.dumps(figures, indent=2) + "\n")
    return episodes, figures


def test_the_states_leave_the_expert_s_paths_and_the_phase_switches(cases):
    _, figures = cases
    assert figures["states"] >= 3000, figures
    assert figures["phase_switches"] >= 100, figures
    assert 0.1 < figures["pushing_steps"] / figures["states"] < 0.9, figures


def test_the_js_expert_s_action_is_python_s_on_every_state(cases):
    _, figures = cases
    assert figures["action_worst"] <= ACTION_TOL, figures


def test_the_js_expert_s_phase_is_python_s_at_every_step(cases):
    _, figures = cases
    assert figures["phase_mismatches"] == 0, figures


def test_the_js_expert_s_plan_is_python_s_on_every_state(cases):
    _, figures = cases
    assert figures["plan_worst"] <= PLAN_TOL, figures


def test_the_check_fails_when_the_js_expert_forgets_its_phase(cases, tmp_path):
    """A memoryless expert (the phase reset before every step) is wrong wherever the
    pusher sits in the funnel's hysteresis band having come from inside it."""
    episodes, _ = cases
    figures = compare(episodes, run_js(episodes, tmp_path, {"memoryless": True}))
    assert figures["phase_mismatches"] > 0
    assert figures["action_worst"] > 100 * ACTION_TOL, figures


def test_the_check_fails_when_a_constant_is_off_by_a_millimetre(cases, tmp_path):
    episodes, _ = cases
    detour = _configs()[0]["detour_radius"] + 0.001
    figures = compare(
        episodes, run_js(episodes, tmp_path, {"expert": {"detour_radius": detour}})
    )
    assert figures["action_worst"] > 100 * ACTION_TOL, figures
