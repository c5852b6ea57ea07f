"""curriculum/common/exercise_checks.py: the predict-then-run check every chapter's
checks.py calls passes a finished exercise and fails each unfinished one in one line."""

import json

import pytest

from curriculum.common import exercise_checks

SCRIPT = """
PREDICTION = {prediction}


def summary(metrics):
    return f"solved {{metrics['solved']}}\\n"
"""


def valid(prediction):
    return None if prediction in ("A", "B") else "it must be 'A' or 'B'"


def exercise(tmp_path, prediction="'A'", recorded="A", printed="solved 7\n"):
    script = tmp_path / "ex2_predict.py"
    script.write_text(SCRIPT.format(prediction=prediction))
    out = tmp_path / "out"
    out.mkdir()
    if recorded is not None:
        metrics = {"prediction": recorded, "solved": 7}
        (out / "metrics.json").write_text(json.dumps(metrics))
    if printed is not None:
        (out / "summary.txt").write_text(printed)
    return script, out


def test_a_finished_exercise_passes_and_gives_its_metrics(tmp_path):
    script, out = exercise(tmp_path)
    metrics = exercise_checks.check_predicted_run("ex2", script, out, valid)
    assert metrics == {"prediction": "A", "solved": 7}


@pytest.mark.parametrize(
    "change, message",
    [
        ({"prediction": "None"}, "ex2: PREDICTION is not filled in: it must be"),
        ({"recorded": None}, "run ex2_predict.py first"),
        ({"printed": None}, "run ex2_predict.py first"),
        ({"recorded": "B"}, "recorded PREDICTION = 'B', the file says 'A'"),
        ({"printed": "solved 8\n"}, "does not agree with its metrics.json"),
        ({"prediction": "'A' +"}, "ex2_predict.py does not import: SyntaxError"),
    ],
)
def test_each_unfinished_exercise_fails_in_one_line(tmp_path, change, message):
    script, out = exercise(tmp_path, **change)
    with pytest.raises(pytest.fail.Exception) as failed:
        exercise_checks.check_predicted_run("ex2", script, out, valid)
    assert message in str(failed.value) and "\n" not in str(failed.value)


def test_metrics_that_are_not_json_are_named(tmp_path):
    script, out = exercise(tmp_path)
    (out / "metrics.json").write_text("{not json")
    with pytest.raises(pytest.fail.Exception, match="metrics.json is not JSON"):
        exercise_checks.check_predicted_run("ex2", script, out, valid)
