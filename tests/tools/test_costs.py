"""What the declared runs cost (tools/costs.py): lane-minutes and the pool's wall time,
from each run's recorded wall time."""

import json
import shutil
import subprocess
import sys

import pytest
from helpers import MINIREPO, REPO_ROOT

from tools import costs


def test_the_makespan_is_longest_first_on_the_lane_that_frees_up_first():
    assert costs.makespan([10, 10, 10, 10], 2) == 20
    # longest first: 7 | 5 + 2, so 7, not the 9 that declaration order (5, 2 | 7) gives
    assert costs.makespan([5, 2, 7], 2) == 7
    assert costs.makespan([5, 2, 7], 1) == 14
    assert costs.makespan([3], 4) == 3 and costs.makespan([], 2) == 0
    with pytest.raises(ValueError, match="at least 1"):
        costs.makespan([1], 0)


def repo_with_runs(tmp_path, seconds: dict):
    """The fixture repo with one declared run per entry; None: never run."""
    root = tmp_path / "repo"
    shutil.copytree(MINIREPO, root)
    chapter = root / "chapters" / "demo.md"
    declared = "".join(
        f'    {run}: {{script: hello.py, flags: "--seed 0"}}\n' for run in seconds
    )
    text = chapter.read_text()
    text = text.replace(
        '    default: {script: hello.py, flags: "--seed 0"}\n', declared, 1
    )
    chapter.write_text(text)
    template = root / "results" / "ch0-demo" / "default"
    for run, wall in seconds.items():
        folder = root / "results" / "ch0-demo" / run
        if wall is None:
            shutil.rmtree(folder, ignore_errors=True)
            continue
        if folder != template:
            shutil.copytree(template, folder)
        provenance = json.loads((folder / "provenance.json").read_text())
        (folder / "provenance.json").write_text(
            json.dumps(provenance | {"wall_time_s": wall})
        )
    return root


def test_each_chapter_and_the_book_are_costed_from_recorded_wall_times(tmp_path):
    root = repo_with_runs(
        tmp_path, {"default": 600.0, "b": 300.0, "c": 300.0, "never": None}
    )
    chapter, book = costs.book_costs(root)
    assert chapter.name == "ch0-demo" and book.name == "the book"
    assert chapter.lane_minutes == 20 and chapter.untimed == 1 and chapter.runs == 4
    assert chapter.wall_minutes(2) == 10 and chapter.wall_minutes(1) == 20
    header, rows = costs.table([chapter, book])
    assert header == ["chapter", "runs", "lane-minutes", "wall at --jobs 1",
                      "wall at --jobs 2"]  # fmt: skip
    assert rows[0] == ["ch0-demo", "4 (1 never timed)", "20", "20 min", "10 min"]


def test_the_command_prints_the_table_and_refuses_a_bad_jobs(tmp_path):
    root = repo_with_runs(tmp_path, {"default": 120.0, "b": 60.0})
    command = [sys.executable, "-m", "tools", "--root", str(root), "results", "--cost"]
    shown = subprocess.run(
        [*command, "--jobs", "3"], cwd=REPO_ROOT, capture_output=True, text=True
    )
    assert shown.returncode == 0, shown.stderr
    assert "wall at --jobs 3" in shown.stdout
    assert "ch0-demo  2     3" in shown.stdout  # 2 runs, 3 lane-minutes
    refused = subprocess.run(
        [*command, "--jobs", "0"], cwd=REPO_ROOT, capture_output=True, text=True
    )
    assert refused.returncode != 0
    assert refused.stderr.strip().splitlines() == [
        "error: --jobs: must be at least 1, not 0"
    ]
