"""The playgrounds' posters against their live runs: chapter 1.1's `poster-live` run.

A poster is the page's exported policy rolled out in Python (native MuJoCo,
onnxruntime); the live run is the same file from the same start in the page (MuJoCo's
wasm build, onnxruntime-web). The two round differently, so their episodes part, and
the pages say by how much from the committed run (results/ch1.1-bc/poster-live,
written by poster_live.py). These tests hold those words to what the code does now:
each poster, drawn as the build draws it, says its own rollout's steps, which are what
grade_policy.py's committed grading of the same file recorded for that start and what
the committed run measured; and, measured again here with poster_live.py in headless
Chromium, each page's live run on its poster's start ends as the poster does, after
the steps the committed run measured and parting where it says, the policy first. A
drift in either engine, in the page's loop or in the poster fails here instead of
leaving the pages' figures silently out of date (the fix is to rerun the run)."""

import json
import sys

import numpy as np
import pytest
from helpers import REPO_ROOT, playground_pages, run_script

SCRIPT = "curriculum/phase1_imitation/ch1.1_bc/poster_live.py"
COMMITTED = REPO_ROOT / "results" / "ch1.1-bc" / "poster-live" / "metrics.json"
# what the page cites of each poster's start: none of it depends on the other starts
POSTER_KEYS = (
    "policy",
    "poster_seed",
    "poster_steps",
    "poster_success",
    "live_steps",
    "live_success",
    "first_action_gap_step",
    "first_action_gap",
    "policy_parts_first",
    "first_state_gap_step",
    "apart_1mm_step",
    "gap_before_apart_m",
    "gap_at_apart_m",
    "first_contact_step",
    "policy_on_python_obs",
    "physics_on_python_states",
)


@pytest.fixture(scope="module")
def committed():
    if not COMMITTED.is_file():
        pytest.fail(
            f"{COMMITTED.relative_to(REPO_ROOT)} is missing: land chapter 1.1's"
            " poster-live run (python -m tools results --chapter ch1.1-bc --run"
            " poster-live)"
        )
    return json.loads(COMMITTED.read_text())["pages"]


def _script():
    folder = str(REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.1_bc")
    if folder not in sys.path:
        sys.path.insert(0, folder)
    import poster_live

    return poster_live


@pytest.fixture(scope="module")
def posters():
    """Each policy playground's poster as the build draws it now: {slug: (its rollout's
    figures, the page's HTML)}."""
    script = _script()
    playground, _, _ = script.extension()
    shown = {}
    for chapter, options, line in script.policy_pages():
        page = playground.render(REPO_ROOT, chapter, options, line)
        shown[chapter.slug] = (page["poster"], page["html"])
    return shown


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    out = tmp_path_factory.mktemp("poster-live")
    done = run_script(SCRIPT, "--starts", 0, "--out", out)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads((out / "metrics.json").read_text())["pages"]


def _graded_records(policy: str) -> list[dict]:
    """Each committed grade_policy.py run of POLICY (a repo path): its episodes by
    seed."""
    found = []
    for path in sorted((REPO_ROOT / "results").glob("*/*/provenance.json")):
        provenance = json.loads(path.read_text())
        flags = provenance.get("flags", [])
        if "grade_policy.py" in provenance.get("command", "") and "--policy" in flags:
            if flags[flags.index("--policy") + 1] == policy:
                graded = json.loads((path.parent / "metrics.json").read_text())
                found.append({e["seed"]: e for e in graded["episodes"]})
    return found


@pytest.mark.slow  # a Python rollout of every playground's poster
def test_each_poster_says_the_steps_and_outcome_of_its_own_rollout(posters):
    for slug, (poster, page) in posters.items():
        said = (
            f"it succeeded after {poster['steps']} control steps"
            if poster["success"]
            else "it had not succeeded when the episode ended"
        )
        assert f"evaluation seed {poster['seed']}," in page and said in page, slug


@pytest.mark.slow
def test_each_poster_takes_the_steps_grade_policy_recorded_for_its_file(
    posters, committed
):
    checked = 0
    for slug, (poster, _) in posters.items():
        for episodes in _graded_records(committed[slug]["policy"]):
            record = episodes[poster["seed"]]
            assert (record["steps"], record["success"]) == (
                poster["steps"],
                poster["success"],
            ), (slug, record)
            checked += 1
    assert checked >= 2, "no committed grading of a playground's file to compare with"


@pytest.mark.slow
def test_each_poster_is_the_one_the_committed_run_measured(posters, committed):
    assert sorted(posters) == sorted(committed)
    for slug, (poster, _) in posters.items():
        for key in ("seed", "steps", "success"):
            assert poster[key] == committed[slug][f"poster_{key}"], (slug, key)


@pytest.mark.slow  # headless Chromium over every playground page
def test_every_playground_that_runs_a_policy_is_measured(measured, committed):
    assert sorted(measured) == sorted(committed)
    assert len(measured) == len(playground_pages())


@pytest.mark.slow
def test_live_on_each_poster_s_start_ends_as_the_poster_does(measured):
    for slug, page in measured.items():
        assert page["live_success"] == page["poster_success"], (slug, page)
        assert page["live_repeats_agree"], (slug, "two live runs of one start differ")


@pytest.mark.slow
def test_live_takes_the_steps_the_page_states_and_parts_where_it_says(
    measured, committed
):
    for slug, page in measured.items():
        for key in POSTER_KEYS:
            assert page[key] == committed[slug][key], (slug, key, page[key])


@pytest.mark.slow
def test_the_policy_parts_first_and_the_physics_mostly_agrees_on_the_same_action(
    measured,
):
    for slug, page in measured.items():
        assert page["policy_parts_first"], slug
        physics = page["physics_on_python_states"]
        # a contact-free step is bit-identical (test_playground_parity.py); a contact
        # step may round differently, by far less than a millimetre
        assert physics["steps_bit_identical"] >= 0.8 * physics["steps"], (slug, physics)
        assert physics["max_position_gap_m"] < 1e-3, (slug, physics)


def _divergence():
    return _script().divergence


def _trace(steps=6):
    rng = np.random.default_rng(0)
    states = rng.normal(size=(steps + 1, 12))
    return {
        "obs": rng.normal(size=(steps, 10)).astype(np.float32).tolist(),
        "actions": rng.normal(size=(steps, 2)).astype(np.float32).tolist(),
        "states": states.tolist(),
        "contact": [False, False, True, True, False, False][:steps],
    }


def test_the_divergence_names_the_policy_when_one_observation_gets_two_actions():
    divergence, python = _divergence(), _trace()
    live = json.loads(json.dumps(python))
    live["actions"][3][0] = float(np.nextafter(np.float32(live["actions"][3][0]), 9))
    for t in range(4, 7):
        live["states"][t][1] += 1e-8
    for t in range(4, 6):
        live["obs"][t][0] += 1e-3
    found = divergence(python, live, python["actions"], python["states"][1:])
    assert found["first_action_gap_step"] == 3 and found["policy_parts_first"]
    assert found["first_state_gap_step"] == 4 and found["apart_1mm_step"] is None
    assert found["physics_on_python_states"]["steps_bit_identical"] == 6


def test_the_divergence_names_the_physics_when_the_state_parts_before_the_action():
    divergence, python = _divergence(), _trace()
    live = json.loads(json.dumps(python))
    for t in range(2, 7):
        live["states"][t][2] += 0.01
    for t in range(2, 6):
        live["obs"][t][0] += 0.01
        live["actions"][t][1] += 0.1
    found = divergence(python, live, python["actions"], live["states"][1:])
    assert found["first_action_gap_step"] == 2 and not found["policy_parts_first"]
    assert found["first_state_gap_step"] == 2 and found["apart_1mm_step"] == 2
    assert found["gap_before_apart_m"] == 0 and found["gap_at_apart_m"] > 1e-3
    assert found["first_contact_step"] == 3
    assert found["physics_on_python_states"]["steps_bit_identical"] == 1
