"""tests/cost_report.py: the suite's time by area and chapter, and its slowest tests."""

import json

from cost_report import NO_CHAPTER, area, chapter, main, summary

DATA = {
    "wall_s": 30.0,
    "workers": 2,
    "tests": {
        "tests/tools/test_check.py::test_a": {"setup": 1.0, "call": 2.0},
        "tests/tools/test_check.py::test_b": {"call": 0.5, "teardown": 0.5},
        "tests/chapters/test_ch1_1_bc.py::test_c": {"setup": 20.0, "call": 1.0},
        "tests/chapters/test_panel_width.py::test_d[chapters/x/ch1.2_chunking.md]": {
            "call": 3.0
        },
        "tests/test_formatting.py::test_e": {"call": 2.0},
    },
}


def test_a_test_counts_in_the_folder_under_tests_and_the_chapter_its_id_names():
    assert area("tests/tools/test_check.py::test_a") == "tools"
    assert area("tests/curriculum/common/envs/test_x.py::t") == "curriculum"
    assert area("tests/test_formatting.py::test_e") == "(top)"
    assert chapter("tests/chapters/test_ch1_1_bc.py::test_c") == "ch1.1"
    assert (
        chapter("tests/chapters/test_p.py::t[chapters/x/ch1.2_chunking.md]") == "ch1.2"
    )
    assert chapter("tests/tools/test_check.py::test_a") == NO_CHAPTER


def test_the_summary_sums_setup_call_and_teardown_and_names_the_slowest_first():
    lines = summary(DATA, top=2).splitlines()
    assert (
        lines[0]
        == "test cost: 5 tests, 30.0 s of test time on 2 worker(s), 30.0 s wall"
    )
    by_area = lines[lines.index("by area:") + 1 : lines.index("by chapter:")]
    assert [line.split()[0] for line in by_area] == ["chapters", "tools", "(top)"]
    assert by_area[0].split()[1:3] == ["24.0", "s"] and "2 tests" in by_area[0]
    assert "ch1.1" in lines[lines.index("by chapter:") + 1]
    assert lines[-3] == "the 2 slowest tests (setup + call + teardown):"
    assert lines[-2].split() == ["21.0", "s", "tests/chapters/test_ch1_1_bc.py::test_c"]
    # a tie (3.0 s each) goes by node id
    spent, _, nodeid = lines[-1].split()
    assert spent == "3.0" and nodeid.startswith("tests/chapters/test_panel_width.py")


def test_the_command_prints_a_written_report_and_says_how_to_make_a_missing_one(
    tmp_path, capsys
):
    path = tmp_path / "cost.json"
    assert main([str(path)]) == 1
    assert "make test" in capsys.readouterr().err
    path.write_text(json.dumps(DATA))
    assert main([str(path), "--top", "1"]) == 0
    assert capsys.readouterr().out.splitlines()[-1].endswith("test_ch1_1_bc.py::test_c")
