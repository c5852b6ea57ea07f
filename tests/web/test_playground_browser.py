"""The built chapter page in headless Chromium (Debian chromium + npm playwright-core).

One fresh build of the real book (`tools book`'s command, output in a temp dir), served
over HTTP on 127.0.0.1, then web/test/browser.mjs drives the page once and reports; each
test below asserts one behaviour of that report. Screenshots go to
_build/test-artifacts/.
"""

import json
import math
import os
import shutil
import subprocess

import pytest
from helpers import REPO_ROOT, one_line_per_playground_page

from tools.book_build import book_command

pytestmark = pytest.mark.slow  # headless Chromium over a built site

ARTIFACTS = REPO_ROOT / "_build" / "test-artifacts"
PAGE = "chapters/phase1_imitation/ch1.1_bc.html"


@pytest.fixture(scope="module")
def site(built_site):
    return built_site


@pytest.fixture(scope="module")
def report(site_url, playground_policy):
    node = shutil.which("node")
    if node is None:
        pytest.fail("node is not installed; the browser test needs Node 20")
    if shutil.which("chromium") is None:
        pytest.fail(
            "chromium is not installed; run: apt-get install -y chromium (make test"
            " does)"
        )
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    run = subprocess.run(
        [
            node,
            str(REPO_ROOT / "web" / "test" / "browser.mjs"),
            f"{site_url}/{PAGE}",
            str(ARTIFACTS),
            str(playground_policy),  # "your own policy": the file a reader would pick
        ],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    data = json.loads(run.stdout)
    (ARTIFACTS / "playground-browser.json").write_text(
        json.dumps(data, indent=1) + "\n"
    )
    return data


def test_the_site_serves_the_very_model_file_python_loads(site):
    from curriculum.common.envs.pusht.pusht_env import XML_PATH

    assert (
        site / "_static" / "playground" / "pusht.xml"
    ).read_bytes() == XML_PATH.read_bytes()


def test_the_site_serves_the_policy_the_chapter_run_kept(site, playground_policy):
    assert (
        site / "_static" / "playground" / "ch1.1-bc" / "policy.onnx"
    ).read_bytes() == playground_policy.read_bytes()


def test_a_missing_policy_fails_the_build_with_one_line_naming_it(tmp_path):
    missing = tmp_path / "no-such-policy.onnx"
    done = subprocess.run(
        book_command(tmp_path / "out"),
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env={
            **os.environ,
            "ZERO2ROBOT_PLAYGROUND_POLICY": str(missing),
            "PYTHONDONTWRITEBYTECODE": "1",
        },
    )
    lines = [
        line
        for line in (done.stdout + done.stderr).splitlines()
        if "playground:" in line
    ]
    assert done.returncode != 0 and one_line_per_playground_page(lines), lines
    assert all(f"{missing} does not exist" in line for line in lines), lines
    assert "Traceback" not in done.stdout + done.stderr


def test_no_request_leaves_127_0_0_1(report):
    assert report["load"]["offHost"] == [] and report["noJs"]["offHost"] == []


def test_every_request_of_the_page_succeeds(report):
    assert report["load"]["failed"] == []


def test_the_chapter_page_logs_no_console_errors(report):
    errors = [m["text"] for m in report["load"]["console"] if m["type"] == "error"]
    assert errors == [] and report["load"]["pageErrors"] == []


def test_the_live_playground_replaces_the_poster_once_started(report):
    assert report["load"]["liveVisible"] and not report["load"]["posterVisible"]


def test_the_page_says_which_run_the_live_policy_is(report):
    assert "the policy of this chapter's default run" in report["load"]["status"]
    assert "held-out evaluation starts" in report["load"]["status"]


def test_an_episode_ends_on_success_as_in_pushtenv_and_says_so(report):
    solved = report["policy"]["solved"]
    assert solved["pythonSuccess"] and solved["success"], solved
    assert solved["ended"] == {"success": True, "steps": solved["steps"]}
    assert (
        0 < solved["steps"] < report["policy"]["maxSteps"]
        and solved["ticks"] == solved["steps"]
    )
    assert solved["endErr"] < 0.5 * solved["startErr"], solved
    assert (
        solved["outcome"] == "success"
        and "Episode over: success" in solved["episodeText"]
    )
    assert "Next start" in solved["episodeText"]


def test_after_the_end_the_episode_stays_over_and_the_clock_stops(report):
    for episode in (report["policy"]["solved"], report["policy"]["unsolved"]):
        assert episode["moreTicks"] == [False] * 5 and episode["timeAfter"] == 0, (
            episode
        )
        # success never flips back
        assert episode["success"] == (episode["outcome"] == "success")


def test_an_episode_without_success_ends_at_max_steps_and_says_so(report):
    unsolved, max_steps = report["policy"]["unsolved"], report["policy"]["maxSteps"]
    assert unsolved is not None, (
        "the chapter's run solved every start: no time-limit case"
    )
    # the page's engine may solve what Python's did not, at a contact
    if unsolved["success"]:
        pytest.skip(f"seed {unsolved['seed']} succeeds in the browser")
    assert unsolved["steps"] == max_steps and unsolved["outcome"] == "time-limit", (
        unsolved
    )
    assert "time limit" in unsolved["episodeText"]
    assert "t = 20.0 s of 20 s" in unsolved["readout"]


def test_the_policy_never_pushes_the_block_off_the_drawn_table(report):
    corner = report["corner"]
    assert corner["dragHalf"] < corner["viewHalf"]
    for case in corner["corners"]:
        assert max(map(abs, case["placed"][:2])) <= corner["dragHalf"] + 1e-9, case
        assert case["far"] <= corner["viewHalf"], case


def test_the_status_line_says_what_is_running(report):
    status = report["status"]
    assert status["reference"]["running"] == "reference"
    assert "the policy of this chapter's default run" in status["reference"]["text"]
    assert status["reader"]["running"] == "reader"
    assert "your own policy" in status["reader"]["text"]
    assert "chapter's default run" not in status["reader"]["text"]
    assert status["recording"]["running"] == "recording"
    assert "no policy is running" in status["recording"]["text"]
    # recording ends: the reader's policy again
    assert status["back"]["running"] == "reader"
    assert status["chapter"]["running"] == "reference"


def test_a_scripted_drag_moves_the_block_with_the_pointer(report):
    drag = report["drag"]
    dx, dy = (drag["after"][i] - drag["before"][i] for i in (0, 1))
    expected = [p * drag["metresPerPixel"] for p in drag["pixels"]]
    assert math.isclose(dx, expected[0], abs_tol=0.004) and math.isclose(
        dy, -expected[1], abs_tol=0.004
    ), drag


def test_the_arrow_keys_and_q_move_and_turn_the_block_without_scrolling_the_page(
    report,
):
    keys = report["keys"]
    dx, dy, dyaw = (keys["after"][i] - keys["before"][i] for i in range(3))
    assert math.isclose(dx, 0.02, abs_tol=1e-9) and math.isclose(dy, 0.01, abs_tol=1e-9)
    assert math.isclose(dyaw, 0.1, abs_tol=1e-9)


def test_with_js_disabled_the_poster_shows_with_its_labels(report):
    no_js = report["noJs"]
    assert no_js["posterWidth"] > 200 and not no_js["liveVisible"]
    assert {"pusher", "target", "demonstrated region"} <= set(no_js["labels"])
    assert any(label.startswith("T-block") for label in no_js["labels"])
    assert "The poster is a rollout of this policy in Python" in no_js["status"]


def test_the_playground_fits_a_390_px_phone(report):
    phone = report["phone"]
    assert phone["canvasLeft"] >= 0 and phone["canvasRight"] <= phone["viewport"]
    assert phone["playgroundRight"] <= phone["viewport"], phone


def test_the_chapter_page_does_not_scroll_sideways_on_a_390_px_phone(report):
    phone = report["phone"]
    assert phone["pageScrollWidth"] <= phone["viewport"], phone["wide"]


def test_every_code_panel_line_is_visible_without_scrolling_at_1280_px(report):
    panels = report["panels1280"]
    assert panels, "no code panels found on the page"
    overflowing = [
        p
        for p in panels
        if p["scrollWidth"] > p["clientWidth"] or p["right"] > p["viewport"]
    ]
    assert overflowing == [], overflowing


def test_no_code_panel_line_wraps_at_1280_px(report):
    wrapped = [p for p in report["panels1280"] if p["renderedLines"] > p["lines"]]
    assert wrapped == [], wrapped


def test_code_panels_scroll_sideways_rather_than_wrap_on_a_390_px_phone(report):
    """A wrapped line of Python hides its indentation: on a phone a panel keeps every
    line whole and scrolls inside its own box; the page itself never widens."""
    panels = report["panels390"]
    wrapped = [p for p in panels if p["renderedLines"] > p["lines"]]
    assert wrapped == [], wrapped
    assert [p for p in panels if p["right"] > p["viewport"]] == []
    wide = [p for p in panels if p["scrollWidth"] > p["clientWidth"]]
    assert wide, "no panel is wider than a phone: the case is not exercised"
    assert [p for p in wide if not p["scrolls"]] == []


def test_screenshots_are_saved_as_test_artifacts(report):
    for name in (
        "playground-1280.png",
        "playground-390.png",
        "panels-390.png",
        "poster-no-js.png",
    ):
        assert (ARTIFACTS / name).stat().st_size > 10_000, name
