"""measuring.py: a measuring script's parser and its metrics.json, good input and
bad."""

import json

import pytest


def test_a_measuring_script_needs_an_out_folder_and_refuses_a_file(tmp_path, capsys):
    from curriculum.common.envs.pusht.measuring import metrics_parser

    parser = metrics_parser("probe.py", "Measure a probe.\n\nMore words.")
    assert parser.parse_args(["--out", str(tmp_path / "new")]).out == tmp_path / "new"
    assert parser.description == "Measure a probe."
    afile = tmp_path / "a-file"
    afile.write_text("keep me")
    for argv, message in (
        ([], "the following arguments are required: --out"),
        (["--out", str(afile)], "is a file, not a folder"),
    ):
        with pytest.raises(SystemExit) as caught:
            parser.parse_args(argv)
        assert caught.value.code == 2 and message in capsys.readouterr().err
    assert afile.read_text() == "keep me"


def test_write_metrics_makes_the_folder_writes_sorted_json_and_says_where(
    tmp_path, capsys
):
    from curriculum.common.envs.pusht.measuring import write_metrics

    out = tmp_path / "deep" / "run"
    assert write_metrics(out, {"b": 1, "a": [0.5]}, "probe: 2 things") == 0
    text = (out / "metrics.json").read_text(encoding="utf-8")
    assert text == json.dumps({"a": [0.5], "b": 1}, indent=2) + "\n"
    said = capsys.readouterr().out.strip()
    assert said == f"probe: 2 things; wrote {out / 'metrics.json'}"
    assert [p.name for p in out.iterdir()] == ["metrics.json"]  # no temporary left


def test_an_expert_evaluation_into_a_file_is_refused_and_the_file_kept(
    tmp_path, capsys
):
    from curriculum.common.envs.pusht import evaluate_expert

    afile = tmp_path / "taken"
    afile.write_text("mine")
    with pytest.raises(SystemExit) as caught:
        evaluate_expert.main(["--seeds", "0:1", "--out", str(afile)])
    assert caught.value.code == 2
    err = capsys.readouterr().err
    assert "argument --out" in err and "is a file, not a folder" in err
    assert afile.read_text() == "mine"
