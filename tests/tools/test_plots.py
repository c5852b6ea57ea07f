"""Build-time plots (tools/plots.py): real matplotlib SVG, deterministic, marked when
stale."""

import xml.etree.ElementTree as ET

import pytest

from tools import plots

EPISODES = [{"start_distance": d / 100, "success": d % 3 != 0} for d in range(2, 30)]
DRAWINGS = {
    "loss": lambda stale: plots.loss_curves(
        [
            ("full", [0.5, 0.2, 0.1], [0.6, 0.3, 0.2]),
            ("narrow", [0.7, 0.3, 0.2], [0.8, 0.4, 0.3]),
        ],
        stale=stale,
    ),
    "distance": lambda stale: plots.success_by_distance(
        [("full", EPISODES), ("narrow", EPISODES[::2])], [0, 0.1, 0.2, 0.3], stale=stale
    ),
    "shove": lambda stale: plots.success_by_shove(
        [("50 demos", [0, 0.02, 0.04], [30, 20, 5], [50, 50, 50])], stale=stale
    ),
    "curve": lambda stale: plots.learning_curve(
        [
            ("bc.py", [(50, 0.2), (50, 0.3), (50, 0.25), (600, 0.6), (600, 0.62)]),
            ("chunking.py", [(50, 0.1), (50, 0.12), (50, 0.2)]),
        ],
        "epochs (data passes)",
        stale=stale,
    ),
}


LABELS = {
    "loss": ["full, train", "narrow, val", "epoch"],
    "distance": ["full", "narrow", "success rate", "0.10–0.20"],
    "shove": ["50 demos", "success rate", "shove"],
    "curve": ["bc.py", "chunking.py", "epochs (data passes)", "600"],
}


@pytest.mark.parametrize("kind", DRAWINGS)
def test_a_plot_is_an_svg_document_with_its_labels_as_text(kind):
    root = ET.fromstring(DRAWINGS[kind](False))
    assert root.tag.endswith("svg")
    text = " ".join(root.itertext())
    assert [label for label in LABELS[kind] if label not in text] == []


@pytest.mark.parametrize("kind", DRAWINGS)
def test_the_same_data_draws_the_same_bytes(kind):
    assert DRAWINGS[kind](False) == DRAWINGS[kind](False)


@pytest.mark.parametrize("kind", DRAWINGS)
def test_a_stale_plot_says_so_and_a_fresh_one_does_not(kind):
    assert "stale" in " ".join(ET.fromstring(DRAWINGS[kind](True)).itertext())
    assert "stale" not in " ".join(ET.fromstring(DRAWINGS[kind](False)).itertext())


def test_different_data_draws_a_different_plot():
    other = plots.success_by_shove(
        [("50 demos", [0, 0.02, 0.04], [30, 20, 6], [50, 50, 50])]
    )
    assert other != DRAWINGS["shove"](False)


def test_episodes_outside_every_bin_are_left_out_not_misfiled():
    inside = plots.success_by_distance([("full", EPISODES)], [0, 0.1])
    extra = EPISODES + [{"start_distance": 0.5, "success": True}]
    assert plots.success_by_distance([("full", extra)], [0, 0.1]) == inside


def test_a_learning_curve_reads_its_groups_and_each_runs_budget(tmp_path):
    import json

    from tools import directives

    rates = {"a": (50, 30), "b": (50, 20), "c": (600, 60), "d": (50, 10)}
    for run, (epochs, successes) in rates.items():
        folder = tmp_path / "results" / "ch" / run
        folder.mkdir(parents=True)
        metrics = {"epochs": epochs, "successes": successes, "eval_episodes": 100}
        (folder / "metrics.json").write_text(json.dumps(metrics))
    plan = directives.plot_plan(
        ["learning-curve"], {"runs": "a b c | d", "labels": "one, two", "alt": "x"}
    )
    assert plan.runs == ["a", "b", "c", "d"] and plan.groups == [["a", "b", "c"], ["d"]]
    kind, series, extra, _ = plots._inputs(tmp_path, "ch", plan, None)
    assert series == [("one", [(50, 0.3), (50, 0.2), (600, 0.6)]), ("two", [(50, 0.1)])]
    assert extra == ("epochs",)
    for bad, problem in [
        ({"runs": "a | | d"}, "empty group"),
        ({"runs": "a b | d", "labels": "one"}, "2 series but 1"),
    ]:
        with pytest.raises(directives.DirectiveProblem, match=problem):
            directives.plot_plan(["learning-curve"], {"alt": "x", **bad})
    with pytest.raises(directives.DirectiveProblem, match="only in learning-curve"):
        directives.plot_plan(["loss-curves"], {"runs": "a | d", "alt": "x"})
