"""The claims chapter 1.1's prose makes about its committed results, checked against them.

If `make results` produces numbers that flip a claim, these tests fail and the prose must be
rewritten to say what was measured.
"""

import json
from pathlib import Path

import pytest

RESULTS = Path(__file__).resolve().parents[1] / "results"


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
    default = metrics("default")
    assert (default["epochs"], default["hidden_dim"], default["eval_episodes"]) == (600, 512, 50)
    assert default["normalize"] == "full" and not default["smoke"]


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
    full, narrow = metrics("break-full"), metrics("break-narrow")
    same = ("epochs", "hidden_dim", "seed", "eval_episodes")
    assert [full[k] for k in same] == [narrow[k] for k in same] == [300, 256, 0, 50]
    assert (full["normalize"], narrow["normalize"]) == ("full", "narrow")
