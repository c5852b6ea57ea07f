"""Chapter 0.4's teleop recorder: a session driven in headless Chromium with the
keyboard, the mouse, a finger and a synthetic gamepad (web/test/teleop.mjs), its session
file (pusht-demos version 2), the page's session figures against the Python definitions
(evaluation.stalled, episode_measures.hesitation) on the same positions, and the session
kept in localStorage across a reload.

The page is chapter 0.4's playground as the site serves it, assembled from the
extension's own `render` and `write_assets` (helpers.teleop_page), so no book build is
needed; the script steps the table itself, one control step at a time, so no test
depends on the machine's speed.
"""

import hashlib
import json
import math
import shutil
import subprocess

import numpy as np
import pytest
from helpers import REPO_ROOT, teleop_page

pytestmark = pytest.mark.slow  # headless Chromium

PAGE = "chapters/phase0_foundations/ch0.4_teleop.html"
V1_FIELDS = {
    "seed",
    "start",
    "observations",
    "actions",
    "success",
    "final_coverage",
    "final_pos_err",
}
V2_FIELDS = V1_FIELDS | {"paused_s", "duration_s", "input"}
TOP = {
    "schema",
    "version",
    "model_sha256",
    "discarded",
    "control_hz",
    "obs_layout",
    "act_layout",
    "episodes",
}


def _node(*args, stdin=None, timeout=300):
    node = shutil.which("node")
    assert node and shutil.which("chromium"), "the browser tests need node and chromium"
    return subprocess.run(
        [node, *map(str, args)],
        cwd=REPO_ROOT,
        input=stdin,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def teleop_url(tmp_path_factory):
    import functools
    import http.server
    import threading

    site = tmp_path_factory.mktemp("teleop-site")
    teleop_page(site)

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Quiet, directory=str(site))
    )
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{server.server_address[1]}/{PAGE}"
    server.shutdown()


def _browser(*args):
    done = _node(REPO_ROOT / "web" / "test" / "teleop.mjs", *args)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    return json.loads(done.stdout)


@pytest.fixture(scope="module")
def session(teleop_url, tmp_path_factory):
    path = tmp_path_factory.mktemp("session") / "session.json"
    report = _browser("session", teleop_url, path)
    return {"report": report, "data": json.loads(path.read_text()), "text": path}


@pytest.fixture(scope="module")
def config():
    import sys

    sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))
    from playground import env_config

    from curriculum.common.episode_measures import BLOCK_STILL_M
    from curriculum.common.evaluation import STALL_FRACTION

    return {
        "env": env_config(),
        "measures": {"stall_fraction": STALL_FRACTION, "block_still_m": BLOCK_STILL_M},
    }


def _python_measures(pusher, block):
    """evaluation.stalled and episode_measures.hesitation on one episode's positions."""
    from curriculum.common.episode_measures import hesitation
    from curriculum.common.evaluation import stalled

    pusher = np.asarray(pusher, dtype=np.float64)[:, None, :]
    block = np.asarray(block, dtype=np.float64)[:, None, :]
    steps = np.array([len(pusher) - 1])
    stalls = int(stalled(pusher, steps).sum())
    h = hesitation(pusher, block, steps)
    return {
        "steps": int(steps[0]),
        "stalls": stalls,
        "stall_share": stalls / max(int(steps[0]), 1),
        "no_progress_share": float(h["no_progress_share"][0]),
        "pusher_path_m": float(h["pusher_path_m"][0]),
        "pusher_net_m": float(h["pusher_net_m"][0]),
    }


def _agree(page, python):
    for key, value in python.items():
        if key in ("steps", "stalls"):
            assert page[key] == value, (key, page[key], value)
        else:
            assert math.isclose(page[key], value, rel_tol=0, abs_tol=1e-9), (
                key,
                page[key],
                value,
            )


# ---- the session file ----------------------------------------------------------------


def test_the_session_file_is_pusht_demos_version_2_with_exactly_its_fields(session):
    from curriculum.common.envs.pusht import import_demos, pusht_env
    from curriculum.common.envs.pusht.pusht_env import PushTEnv

    data = session["data"]
    assert set(data) == TOP and data["schema"] == import_demos.SCHEMA
    assert data["version"] == 2 and data["control_hz"] == PushTEnv.CONTROL_HZ
    model = hashlib.sha256(open(pusht_env.XML_PATH, "rb").read()).hexdigest()
    assert data["model_sha256"] == model
    assert type(data["discarded"]) is int and data["discarded"] == 1
    for episode in data["episodes"]:
        assert set(episode) == V2_FIELDS, set(episode) ^ V2_FIELDS
        for key in ("paused_s", "duration_s"):
            value = episode[key]
            assert isinstance(value, int | float) and not isinstance(value, bool)
            assert math.isfinite(value) and value >= 0, (key, value)
        assert episode["seed"] in import_demos.RECORD_SEEDS
        assert all(-1 <= a <= 1 for action in episode["actions"] for a in action)
    inputs = [e["input"] for e in data["episodes"]]
    assert inputs == ["keys", "pointer", "gamepad", "mixed"]
    assert session["report"]["consoleErrors"] == [] and not session["report"]["offHost"]


def test_besides_its_new_fields_the_file_is_what_the_version_1_importer_reads(session):
    from curriculum.common.envs.pusht import import_demos

    data = json.loads(json.dumps(session["data"]))
    for key in ("model_sha256", "discarded"):
        del data[key]
    data["version"] = import_demos.VERSION
    for episode in data["episodes"]:
        for key in ("paused_s", "duration_s", "input"):
            del episode[key]
    episodes = import_demos.parse(json.dumps(data), "session.json")
    assert len(episodes) == 4
    for episode in episodes:  # each replays from the very start its seed draws
        report = import_demos.replay(episode)
        assert report["start_err"] <= 1e-9


def test_an_episode_runs_to_the_step_limit_and_is_kept_with_its_pause(session):
    from curriculum.common.envs.pusht.pusht_env import PushTEnv

    report, first = session["report"], session["data"]["episodes"][0]
    assert report["firstEnded"] == {
        "seed": first["seed"],
        "steps": PushTEnv.MAX_STEPS,
        "done": True,
        "started": True,
    }
    assert len(first["actions"]) == PushTEnv.MAX_STEPS and first["success"] is False
    assert "paused" in report["pausedLabel"]
    paused = [e["paused_s"] > 0 for e in session["data"]["episodes"]]
    assert paused == [True, False, True, False]  # Space, then the gamepad's Start
    # arrows first (full speed along x), then W (along y)
    assert (
        first["actions"][:6] == [[1, 0]] * 6 and first["actions"][6:12] == [[0, 1]] * 6
    )


def test_the_gamepad_stick_commands_with_y_up_and_its_dead_zone_is_no_command(session):
    report = session["report"]
    assert report["deadZone"]["started"] is False and report["deadZone"]["steps"] == 0
    gamepad = session["data"]["episodes"][2]
    # 12 steps of the stick; then, after the pad's Start resumed it, 2 steps at rest
    assert gamepad["actions"] == [[-0.6, -0.9]] * 12 + [[0, 0]] * 2


def test_the_gamepad_buttons_pause_resume_and_keep_once_per_press(session):
    report = session["report"]
    paused = report["padPaused"]
    assert "paused" in report["padPausedLabel"] and report["padResumed"] is False
    # the paused ticks recorded none
    assert paused["steps"] == 12 and not paused["done"]
    steps = {s["what"]: s for s in report["steps"]}
    kept = steps["gamepad episode kept"]
    assert kept["kept"] == 3 and kept["discarded"] == 1  # A held over two polls: once


def test_discard_drops_the_episode_and_counts_it(session):
    steps = {s["what"]: s for s in session["report"]["steps"]}
    discarded = steps["gamepad episode discarded"]
    assert discarded["kept"] == 2 and discarded["discarded"] == 1
    seeds = [e["seed"] for e in session["data"]["episodes"]]
    assert seeds == [30000, 30001, 30003, 30004], seeds  # 30002 was discarded


def test_retry_starts_the_same_start_again_and_discards_nothing(session):
    report = session["report"]
    before, after = report["beforeRetry"], report["afterRetry"]
    assert after["seed"] == before["seed"] and after["steps"] == 0
    assert not after["started"]
    retried = {s["what"]: s for s in report["steps"]}["retried"]
    assert retried["discarded"] == 1 and retried["kept"] == 2


# ---- the figures: the page against Python --------------------------------------------


def test_the_panels_figures_are_the_python_definitions_on_the_same_session(session):
    before = session["report"]["before"]
    episodes, figures = before["session"]["episodes"], before["figures"]
    assert len(episodes) == figures["kept"] == 4
    stalls = steps = no_progress = 0
    for episode, page in zip(episodes, figures["episodes"], strict=True):
        python = _python_measures(episode["pusher"], episode["block"])
        _agree(page, python)
        stalls += python["stalls"]
        steps += python["steps"]
        no_progress += round(python["no_progress_share"] * python["steps"])
    assert figures["steps"] == steps and figures["stalls"] == stalls
    assert figures["no_progress_steps"] == no_progress
    assert math.isclose(figures["stall_share"], stalls / steps, abs_tol=1e-12)
    assert figures["successes"] == sum(e["success"] for e in episodes)
    assert figures["discarded"] == 1 and figures["retries"] == 1
    assert before["rows"] == 4


def test_the_positions_measured_are_the_ones_the_file_observed(session):
    from curriculum.common.envs.pusht.pusht_env import PushTEnv

    layout = list(PushTEnv.OBS_LAYOUT)
    px, bx = layout.index("pusher_x"), layout.index("block_x")
    stored = session["report"]["before"]["session"]["episodes"]
    for kept, episode in zip(stored, session["data"]["episodes"], strict=True):
        obs = np.array(episode["observations"], dtype=np.float32)
        assert np.array_equal(
            obs[:, px : px + 2], np.array(kept["pusher"][:-1], dtype=np.float32)
        )
        assert np.array_equal(
            obs[:, bx : bx + 2], np.array(kept["block"][:-1], dtype=np.float32)
        )


def _random_episodes(config):
    """Trajectories that cross both thresholds, some steps exactly at a threshold."""
    rng = np.random.default_rng(0)
    env, m = config["env"], config["measures"]
    stall = m["stall_fraction"] * env["max_speed"] / env["control_hz"]
    episodes = []
    for steps in (1, 2, 7, 50, 200):
        lengths = rng.choice([0.0, stall / 2, stall, stall * 3, 0.04], size=steps)
        angles = rng.uniform(-np.pi, np.pi, size=steps)
        moves = np.stack([lengths * np.cos(angles), lengths * np.sin(angles)], axis=1)
        pusher = np.vstack([[0.01, -0.02], 0.01 + np.cumsum(moves, axis=0)])
        block_moves = rng.choice([0.0, m["block_still_m"] / 2, 0.01], size=(steps, 1))
        block = np.vstack([[0.0, 0.0], np.cumsum(block_moves * [[1, 0]], axis=0)])
        episodes.append({"pusher": pusher.tolist(), "block": block.tolist()})
    # a step of exactly the threshold along x: not a stall (moved < threshold is false)
    episodes.append({"pusher": [[0.0, 0.0], [stall, 0.0]], "block": [[0, 0], [0, 0]]})
    return episodes


def test_session_js_agrees_with_python_on_random_and_edge_trajectories(config):
    episodes = _random_episodes(config)
    request = {
        "measures": {
            **config,
            "episodes": [{**e, "steps": len(e["pusher"]) - 1} for e in episodes],
        }
    }
    done = _node(REPO_ROOT / "web" / "test" / "session.mjs", stdin=json.dumps(request))
    assert done.returncode == 0, done.stderr
    answers = json.loads(done.stdout)["measures"]
    for episode, page in zip(episodes, answers, strict=True):
        _agree(page, _python_measures(episode["pusher"], episode["block"]))
    assert answers[-1]["stalls"] == 0 and answers[-1]["no_progress_share"] == 1.0


def test_session_js_refuses_positions_that_do_not_match_the_steps(config):
    request = {
        "measures": {
            **config,
            "episodes": [{"pusher": [[0, 0]], "block": [[0, 0], [1, 1]], "steps": 1}],
        }
    }
    done = _node(REPO_ROOT / "web" / "test" / "session.mjs", stdin=json.dumps(request))
    assert "need 2 positions" in json.loads(done.stdout)["measures"][0]["error"]


# ---- the session in the browser ------------------------------------------------------


def test_a_reload_restores_the_session_and_a_download_releases_it(session):
    report = session["report"]
    before, reloaded = report["before"], report["reloaded"]
    assert before["stored"] and reloaded["session"] == before["session"]
    assert reloaded["figures"] == before["figures"] and reloaded["rows"] == 4
    assert "Restored the session" in reloaded["summary"]
    assert report["downloadName"].endswith(".json")
    assert not report["afterDownload"]["stored"]
    assert report["reloadedAfterDownload"]["figures"]["kept"] == 0


def test_discard_session_asks_twice_then_empties_the_page_and_the_browser(teleop_url):
    report = _browser("clear", teleop_url)
    assert report["kept"]["figures"]["kept"] == 1 and report["kept"]["stored"]
    assert report["armed"]["figures"]["kept"] == 1 and report["armed"]["stored"]
    assert report["cleared"]["figures"]["kept"] == 0 and not report["cleared"]["stored"]
    assert report["reloaded"]["figures"]["kept"] == 0
    assert report["consoleErrors"] == []


def test_a_stored_session_that_is_damaged_or_from_another_model_is_not_restored(
    session, config
):
    stored = session["report"]["before"]["session"]
    good = {
        "format": "zero2robot/teleop-session-in-browser",
        "model_sha256": "abc",
        **stored,
    }
    cut = json.loads(json.dumps(good))
    cut["episodes"][1]["pusher"].pop()
    record = {"model_sha256": "abc"}
    texts = [
        json.dumps(good),
        json.dumps({**good, "model_sha256": "other"}),
        json.dumps(cut),
        "{not json",
        None,
    ]
    request = {"stored": {"config": {**config, "record": record}, "texts": texts}}
    done = _node(REPO_ROOT / "web" / "test" / "session.mjs", stdin=json.dumps(request))
    assert done.returncode == 0, done.stderr
    ok, other, damaged, garbled, empty = json.loads(done.stdout)["stored"]
    assert len(ok["session"]["episodes"]) == 4 and ok["session"]["discarded"] == 1
    assert "another version of pusht.xml" in other["problem"]
    assert "episode 1" in damaged["problem"] and "damaged" in damaged["problem"]
    assert "not readable JSON" in garbled["problem"]
    assert empty == {"session": None}


# ---- the committed recording (tests/fixtures/record_teleop_session.py made it) -------


def test_the_committed_session_is_a_small_version_2_file_of_every_input():
    from curriculum.common.envs.pusht import import_demos, pusht_env

    path = REPO_ROOT / "tests" / "fixtures" / "teleop-session.json"
    assert path.stat().st_size < 200_000
    data = json.loads(path.read_text())
    assert set(data) == TOP and data["version"] == 2
    model = hashlib.sha256(open(pusht_env.XML_PATH, "rb").read()).hexdigest()
    assert data["model_sha256"] == model, "pusht.xml changed: record the session again"
    assert all(set(e) == V2_FIELDS for e in data["episodes"])
    assert {e["input"] for e in data["episodes"]} == {
        "keys",
        "pointer",
        "gamepad",
        "mixed",
    }
    assert all(e["seed"] in import_demos.RECORD_SEEDS for e in data["episodes"])
