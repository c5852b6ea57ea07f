"""The claims chapter 1.1's prose makes about its committed results, checked against them.

If `make results` produces numbers that flip a claim, these tests fail and the prose must be
rewritten to say what was measured.
"""

import json
import shlex
from pathlib import Path

import pytest

from tools.chapter import parse_chapter

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
CHAPTER = parse_chapter(ROOT / "chapters/phase1_imitation/ch1.1_bc.md", ROOT)


def declared_flags(run: str) -> dict[str, str]:
    """The run's flags as the chapter declares them (zero2robot.runs): {"seed": "0", ...}."""
    words = shlex.split(CHAPTER.runs[run].get("flags", ""))
    return {
        flag.removeprefix("--"): value for flag, value in zip(words[::2], words[1::2], strict=True)
    }


def assert_ran_as_declared(run: str) -> None:
    """Each flag the chapter gives the run is what its metrics.json says the run used."""
    m = metrics(run)
    for key, value in declared_flags(run).items():
        assert str(m[key]) == value, (
            f"{run}: --{key} {value} declared, but metrics.json says {m[key]!r}"
        )


def metrics(run: str) -> dict:
    path = RESULTS / "ch1.1-bc" / run / "metrics.json"
    if not path.is_file():
        pytest.fail(f"{path} is missing: run `make results`")
    return json.loads(path.read_text())


def test_the_clone_works_often_but_clearly_below_the_expert():
    # Run it: "a good part of the competence is lost in the copying"; See it work: it works often.
    expert = metrics("expert-heldout")["success_rate"]
    clone = metrics("default")["success_rate"]
    assert expert >= 0.98
    assert 0.2 <= clone <= expert - 0.2


def test_the_default_run_is_the_chapter_default():
    # "the default run": only the seed is given, so every other setting is bc.py's own default.
    assert set(declared_flags("default")) == {"seed"}
    assert_ran_as_declared("default")
    assert not metrics("default")["smoke"]


def test_narrow_stats_lose_rollouts():
    assert metrics("break-narrow")["success_rate"] < metrics("break-full")["success_rate"]


def test_narrow_losses_are_higher_but_keep_the_honest_val_to_train_ratio():
    # Break it: "The narrow run's are higher ... validation loss sits above its training loss
    # by about the same factor as the honest run's".
    full, narrow = metrics("break-full"), metrics("break-narrow")
    assert narrow["final_train_loss"] > full["final_train_loss"]
    assert narrow["final_val_loss"] > full["final_val_loss"]
    full_gap = full["final_val_loss"] / full["final_train_loss"]
    narrow_gap = narrow["final_val_loss"] / narrow["final_train_loss"]
    assert abs(narrow_gap / full_gap - 1) < 0.3


def test_most_of_what_narrow_loses_is_far_starts():
    full, narrow = metrics("break-full")["near_far"], metrics("break-narrow")["near_far"]
    assert full["far"]["episodes"] == narrow["far"]["episodes"]  # the same 50 starts
    lost_far = full["far"]["successes"] - narrow["far"]["successes"]
    lost_near = full["near"]["successes"] - narrow["near"]["successes"]
    assert lost_far > 0 and lost_far > lost_near  # "most of the episodes the narrow policy loses"


def test_the_break_it_runs_differ_only_in_normalize():
    full, narrow = declared_flags("break-full"), declared_flags("break-narrow")
    assert {k: v for k, v in narrow.items() if k != "normalize"} == full and narrow[
        "normalize"
    ] == "narrow"
    assert_ran_as_declared("break-full")
    assert_ran_as_declared("break-narrow")
    assert (
        metrics("break-full")["normalize"] == "full"
    )  # bc.py's default, which break-full leaves alone


def test_the_expert_eval_run_plays_exactly_the_starts_bc_is_graded_on():
    # BC and the expert compare start by start: the same reset seeds, in the same order.
    expert, clone = metrics("expert-eval")["episodes"], metrics("default")["episodes"]
    assert [e["seed"] for e in expert] == [e["seed"] for e in clone]
