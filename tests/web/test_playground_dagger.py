"""Chapter 1.4's playground (``:mode: dagger``): the policy live with the scripted
expert riding along, the reader taking over (HG-DAgger), and the corrections loop: the
file the page downloads, the copy the browser keeps across reloads,
aggregate_corrections.py's dataset and its refusals, and dagger.py retraining on it.

The page is assembled from the extension's own render and write_assets (no book
build) and driven in headless Chromium with real key and mouse events and a synthetic
gamepad (navigator.getGamepads replaced in the page, as chapter 0.4's test does)
(web/test/dagger.mjs). The expert the page ran is replayed in Python over the very
observations the page showed it, in order, and must give scripted_expert.py's actions
bit for bit. A corrections file is also made in Python from a real PushTEnv rollout, so
the command's tests do not hang on the browser's.
"""

import copy
import functools
import http.server
import json
import math
import os
import shutil
import subprocess
import sys
import threading

import numpy as np
import pytest
from helpers import REPO_ROOT, playground_page

from tools.chapter import parse_chapter
from tools.errors import UserError

pytestmark = pytest.mark.slow  # Chromium, lerobot's writer and a dagger.py run

CHAPTER = "phase1_imitation/ch1.4_dagger"
SOURCE = REPO_ROOT / "chapters" / f"{CHAPTER}.md"
FOLDER = REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.4_dagger"
AGGREGATE = FOLDER / "aggregate_corrections.py"
DAGGER = FOLDER / "dagger.py"
ARTIFACTS = REPO_ROOT / "_build" / "test-artifacts"
ENV = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}


def _ext():
    sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))
    import playground
    import playground_expert

    return playground, playground_expert


def _options():
    from tools import directives

    chapter = parse_chapter(SOURCE, REPO_ROOT)
    (parsed,) = [
        parsed
        for block, parsed, _ in directives.walk("".join(chapter.lines), chapter.rel)
        if block.name == "playground"
    ]
    return chapter, dict(parsed.options)


# ---- the build -----------------------------------------------------------------------
def test_the_chapter_s_playground_is_a_dagger_page_with_the_expert_s_constants():
    playground, playground_expert = _ext()
    from curriculum.common.envs.pusht import import_demos

    chapter, options = _options()
    assert options["mode"] == "dagger"
    shown = playground.render(REPO_ROOT, chapter, options, 1)
    config = shown["config"]
    assert config["mode"] == "dagger"
    assert config["expert"] == playground_expert.expert_config()
    assert [s["seed"] for s in config["starts"]] == list(import_demos.RECORD_SEEDS)
    aggregate = playground_expert.aggregate_module()
    assert config["corrections"] == {
        "schema": aggregate.SCHEMA,
        "version": aggregate.VERSION,
        "model_sha256": import_demos.model_sha256(),
    }
    for needle in (
        "z2r-pg-disagreement",
        'data-action="takeover"',
        'data-action="corrections"',
        "z2r-pg-key-expert",
    ):
        assert needle in shown["html"], needle


def test_the_build_refuses_a_missing_policy_file_in_one_line():
    playground, _ = _ext()
    chapter, options = _options()
    run, _ = options["policy"].split("/")
    options["policy"] = f"{run}/missing_policy.onnx"
    with pytest.raises(UserError) as error:
        playground.render(REPO_ROOT, chapter, options, 7)
    text = str(error.value)
    assert "missing_policy.onnx does not exist" in text and "\n" not in text, text


# ---- in Chromium ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def page_url(tmp_path_factory):
    site = tmp_path_factory.mktemp("dagger-site")
    playground_page(site, CHAPTER)

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Quiet, directory=str(site))
    )
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{server.server_address[1]}/chapters/{CHAPTER}.html"
    server.shutdown()


@pytest.fixture(scope="module")
def page(page_url, tmp_path_factory):
    if shutil.which("node") is None or shutil.which("chromium") is None:
        pytest.fail(
            "the browser test needs node and chromium (make test installs them)"
        )
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    corrections = tmp_path_factory.mktemp("downloaded") / "corrections.json"
    done = subprocess.run(
        [
            "node",
            str(REPO_ROOT / "web" / "test" / "dagger.mjs"),
            page_url,
            str(corrections),
            str(ARTIFACTS),
        ],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return {"report": json.loads(done.stdout), "corrections": corrections}


def test_the_page_s_expert_is_scripted_expert_py_on_the_states_it_was_shown(page):
    from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert

    steps = page["report"]["steps"]
    assert len(steps) == 40
    expert = ScriptedExpert()  # fresh at the reset, as the page's
    for t, step in enumerate(steps):
        action = expert.act(np.asarray(step["obs"], dtype=np.float32))
        assert action.tolist() == step["expert"], (t, action, step["expert"])
        assert expert.pushing == step["pushing"], t


def test_both_arrows_are_drawn_and_the_disagreement_is_their_distance(page):
    report = page["report"]
    for step in report["steps"]:
        assert step["arrows"] == 2 and step["reader"] is None
        gap = math.dist(step["expert"], step["policy"])
        assert abs(step["gap"] - gap) <= 1e-9
    last = report["steps"][-1]
    assert f"= {last['gap']:.3f} at this state" in report["readout"]
    assert "policy" in report["legend"] and "expert" in report["legend"]
    assert "no evaluation plays" in report["startLabel"]


def test_t_takes_over_the_arrow_key_drives_and_t_hands_back(page):
    report = page["report"]
    assert report["takenByKey"] == "key" and "Hand back" in report["buttonTaken"]
    steps = report["keySteps"]
    assert len(steps) == 8 and all(s["reader"] == [1, 0] for s in steps)
    assert all(s["arrows"] == 3 for s in steps)  # the reader's arrow too
    assert steps[-1]["pusher"][0] > steps[0]["pusher"][0] + 0.1
    after = report["afterKey"]
    assert after["taken"] is None and after["segments"] == 1 and after["steps"] == 8
    assert all(s["reader"] is None for s in report["policySteps"])


def test_the_pointer_held_on_the_pusher_takes_over_until_released(page):
    report = page["report"]
    assert report["takenByPointer"] == "pointer"
    steps = report["pointerSteps"]
    assert len(steps) == 6 and steps[0]["reader"][1] > 0.5
    after = report["afterPointer"]
    assert after["taken"] is None and after["segments"] == 2 and after["steps"] == 14
    assert (
        report["downloadEnabled"] and "2 segment(s), 14 steps" in report["corrections"]
    )


def test_the_downloaded_corrections_are_what_the_command_reads(page):
    _, playground_expert = _ext()
    aggregate = playground_expert.aggregate_module()
    report, path = page["report"], page["corrections"]
    assert report["downloadName"] == "zero2robot-pusht-corrections.json"
    data = json.loads(path.read_text())
    segments = aggregate.parse_corrections(path.read_text(), "corrections.json")
    assert [len(s["actions"]) for s in segments] == [8, 6]
    assert [s["input"] for s in data["segments"]] == ["keys", "pointer"]
    first = data["segments"][0]
    assert first["seed"] == report["start"]["seed"] and first["placed"] is False
    assert first["start_step"] == 40
    taken = report["keySteps"]
    assert first["observations"][0] == taken[0]["obs"]
    assert first["expert_actions"] == [s["expert"] for s in taken]
    assert first["policy_actions"] == [s["policy"] for s in taken]


def test_a_reload_gives_the_corrections_back_and_says_how_many(page):
    report, path = page["report"], page["corrections"]
    assert report["beforeReload"]["stored"] is not None
    reloaded = report["reloaded"]
    # the two downloaded, and the take-over the reload cut short (3 steps)
    assert reloaded["segments"][:2] == json.loads(path.read_text())["segments"]
    assert len(reloaded["segments"]) == 3 and reloaded["steps"] == 17
    assert len(reloaded["segments"][2]["actions"]) == 3
    assert "Restored 3 segment(s), 17 steps" in reloaded["summary"]
    assert reloaded["clearEnabled"]


def test_a_gamepad_s_a_button_toggles_the_take_over_and_its_stick_steers(page):
    report = page["report"]
    assert all(s["taken"] is None and s["reader"] is None for s in report["padIdle"])
    # A held over two polls takes over once
    assert [s["taken"] for s in report["padPressed"]] == ["gamepad", "gamepad"]
    steps = report["padSteps"]
    assert all(s["taken"] == "gamepad" for s in steps)
    assert all(s["reader"] == [0.5, 0.5] for s in steps)  # stick up is +y
    moved = np.subtract(steps[-1]["pusher"], report["padPressed"][-1]["pusher"])
    assert moved[0] > 0.08 and moved[1] > 0.08, moved
    (back,) = report["padReleased"]
    assert back["taken"] is None and back["reader"] is None
    segment = report["afterPad"]["segments"][-1]
    assert segment["input"] == "gamepad" and len(segment["actions"]) == 10
    assert segment["actions"] == [[0, 0]] * 2 + [[0.5, 0.5]] * 8


def test_discard_corrections_empties_the_page_and_the_browser(page):
    report = page["report"]
    assert report["afterPad"]["stored"] is not None
    assert len(report["afterPad"]["segments"]) == 4
    for state in (report["cleared"], report["clearedReloaded"]):
        assert state["segments"] == [] and state["stored"] is None
        assert not state["clearEnabled"]
    assert "Restored" not in report["clearedReloaded"]["summary"]


@pytest.mark.parametrize(
    "name, words",
    [("garbled", "is not readable JSON"), ("damaged", "segment 0 of the copy")],
)
def test_a_kept_copy_that_is_not_json_or_is_damaged_is_dropped_with_a_notice(
    page, name, words
):
    state = page["report"][name]
    assert state["segments"] == [] and state["stored"] is None, state["stored"]
    notice = state["summary"]
    assert words in notice and "was dropped" in notice and "\n" not in notice, notice
    assert state["ticked"] == 2


def test_the_page_logs_no_errors_and_stays_on_127_0_0_1(page):
    report = page["report"]
    assert report["consoleErrors"] == [] and report["offHost"] == []


def test_without_js_the_poster_is_the_playground(page):
    off = page["report"]["jsOff"]
    assert off["poster"] and off["liveHidden"] and off["starterHidden"]
    assert "needs JavaScript" in off["status"]


# ---- the command ---------------------------------------------------------------------
def python_corrections(seed=30_000, take=(12, 30)):
    """A corrections file from a real PushTEnv rollout: chapter 1.1's policy drives, the
    expert rides along, and for steps take[0]..take[1] a 'reader' (the expert's
    action, as a perfect one would) drives and is recorded."""
    import onnxruntime

    from curriculum.common.envs.pusht import import_demos
    from curriculum.common.envs.pusht.pusht_env import PushTEnv
    from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert

    session = onnxruntime.InferenceSession(
        str(REPO_ROOT / "results" / "ch1.1-bc" / "default" / "bc_policy.onnx"),
        providers=["CPUExecutionProvider"],
    )
    env, expert = PushTEnv(), ScriptedExpert()
    obs = env.reset(seed)
    segment = {
        "seed": seed,
        "placed": False,
        "start_step": take[0],
        "input": "keys",
        **{k: [] for k in ("observations", "actions", "policy_actions")},
        "expert_actions": [],
        "expert_pushing": [],
    }
    for t in range(take[1]):
        label = expert.act(obs)
        mine = session.run(["action"], {"obs": obs[None]})[0][0]
        run = mine
        if t >= take[0]:
            run = np.clip(label, -1, 1)
            for key, value in (
                ("observations", obs),
                ("actions", run),
                ("policy_actions", mine),
                ("expert_actions", label),
            ):
                segment[key].append([float(v) for v in value])
            segment["expert_pushing"].append(expert.pushing)
        obs, _, done, _ = env.step(run)
        if done:
            break
    return {
        "schema": "zero2robot/pusht-corrections",
        "version": 1,
        "model_sha256": import_demos.model_sha256(),
        "control_hz": PushTEnv.CONTROL_HZ,
        "obs_layout": list(PushTEnv.OBS_LAYOUT),
        "act_layout": list(PushTEnv.ACT_LAYOUT),
        "policy": "bc_policy.onnx",
        "segments": [segment],
    }


@pytest.fixture(scope="module")
def corrections():
    return python_corrections()


def _aggregate(path, data, out, *extra):
    return subprocess.run(
        [
            sys.executable,
            str(AGGREGATE),
            "--corrections",
            str(path),
            "--data",
            str(data),
            "--out",
            str(out),
            *extra,
        ],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env=ENV,
    )


def _nan(d):
    d["segments"][0]["observations"][3][2] = float("nan")


def _set(key, value):
    def change(d):
        d[key] = value

    return change


def _segment(key, value):
    def change(d):
        d["segments"][0][key] = value

    return change


BAD = [
    ("schema", _set("schema", "zero2robot/pusht-demos"), "not a zero2robot/pusht-corr"),
    ("version", _set("version", 2), "schema version 2"),
    ("model", _set("model_sha256", "0" * 64), "recorded on another model"),
    ("nan", _nan, "segment 0: observations[3]"),
    ("empty", _set("segments", []), "the file holds no corrections"),
    ("zero-steps", _segment("actions", []), "a segment of 0 steps"),
    ("held-out", _segment("seed", 10_003), "is a held-out evaluation start"),
    ("lengths", _segment("policy_actions", [[0.0, 0.0]]), "1 entries for 18 actions"),
    ("hz", _set("control_hz", 20), "control_hz is 20"),
    ("twice", lambda d: d["segments"].append(copy.deepcopy(d["segments"][0])), "twice"),
]


@pytest.mark.parametrize("name, change, message", BAD, ids=[b[0] for b in BAD])
def test_the_command_refuses_a_bad_file_in_one_line_and_writes_nothing(
    corrections, expert_demos, tmp_path, name, change, message
):
    data = copy.deepcopy(corrections)
    change(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))  # NaN as JSON's NaN, which json.loads reads
    out = tmp_path / "out"
    done = _aggregate(path, expert_demos, out)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1, done.stderr
    assert message in lines[0] and "bad.json" in lines[0], lines[0]
    assert not out.exists()


def test_the_command_refuses_an_empty_file(expert_demos, tmp_path):
    path = tmp_path / "empty.json"
    path.write_text("")
    done = _aggregate(path, expert_demos, tmp_path / "out")
    assert done.returncode != 0 and "the file is empty" in done.stderr
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def aggregated(page, corrections, expert_demos, tmp_path_factory):
    """The browser's file and the Python one, each aggregated with the demos."""
    work = tmp_path_factory.mktemp("aggregated")
    (work / "python.json").write_text(json.dumps(corrections))
    outs = {}
    for name, path in (
        ("browser", page["corrections"]),
        ("python", work / "python.json"),
    ):
        out = work / f"{name}-dataset"
        done = _aggregate(path, expert_demos, out)
        assert done.returncode == 0, done.stderr[-3000:]
        outs[name] = {"out": out, "stdout": done.stdout}
    return outs


def test_the_dataset_is_the_demos_then_one_episode_per_segment(
    aggregated, page, corrections, expert_demos
):
    from curriculum.common.demos import load_demos

    demos = load_demos(expert_demos)
    n_demos = len(np.unique(demos["episode_index"]))
    for name, lengths, labels in (
        ("browser", [8, 6], None),
        ("python", [18], corrections["segments"][0]["actions"]),
    ):
        columns = load_demos(aggregated[name]["out"])
        ids = columns["episode_index"]
        assert len(np.unique(ids)) == n_demos + len(lengths)
        assert len(ids) == len(demos["episode_index"]) + sum(lengths)
        assert [int((ids == n_demos + i).sum()) for i in range(len(lengths))] == lengths
        np.testing.assert_array_equal(
            columns["action"][: len(demos["action"])], demos["action"]
        )
        if labels is not None:  # the reader's actions are the labels
            np.testing.assert_array_equal(
                columns["action"][ids == n_demos], np.float32(labels)
            )
        assert (
            "retrain with dagger.py --iterations 1 --data" in aggregated[name]["stdout"]
        )


def test_dagger_py_retrains_on_the_aggregated_dataset(aggregated, tmp_path):
    out = tmp_path / "retrained"
    data = aggregated["browser"]["out"]
    done = subprocess.run(
        [
            sys.executable,
            str(DAGGER),
            "--iterations",
            "1",
            "--data",
            str(data),
            "--out",
            str(out),
            "--epochs",
            "1",
            "--eval_episodes",
            "2",
            "--device",
            "cpu",
        ],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        env=ENV,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    from curriculum.common.demos import load_demos

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["labels"] == len(load_demos(data)["action"])
    assert (out / "dagger_policy.onnx").is_file()
