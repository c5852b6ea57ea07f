"""demo_coverage.py: the demonstrated region (the playground's dashed outline) from real
demos."""

import json

import numpy as np
import pytest
from helpers import REPO_ROOT

from tools.chapter import parse_chapter, run_script


def _inside_or_on(polygon, x, y, tol=1e-9):
    """Inside a convex counter-clockwise polygon, edges included."""
    for (ax, ay), (bx, by) in zip(polygon, polygon[1:] + polygon[:1], strict=True):
        if (bx - ax) * (y - ay) - (by - ay) * (x - ax) < -tol:
            return False
    return True


def test_the_hull_of_a_square_with_inner_points_is_its_four_corners_counter_clockwise():
    from curriculum.common.envs.pusht import demo_coverage

    points = [[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.2, 0.7], [1, 0.5]]
    assert demo_coverage.convex_hull(points) == [
        [0.0, 0.0],
        [1.0, 0.0],
        [1.0, 1.0],
        [0.0, 1.0],
    ]


@pytest.fixture(scope="module")
def demos(expert_demos):
    return expert_demos  # three episodes


def test_the_region_holds_every_block_position_of_the_demos_and_touches_them(
    demos, tmp_path
):
    from curriculum.common.demos import load_demos
    from curriculum.common.envs.pusht import demo_coverage

    assert demo_coverage.main(["--data", str(demos), "--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    xy = demo_coverage.block_positions(load_demos(demos))
    polygon = metrics["polygon"]
    assert metrics["frames"] == len(xy) and metrics["episodes"] == 3
    assert all(_inside_or_on(polygon, x, y, tol=1e-6) for x, y in xy)
    corners = np.array(polygon)
    assert all(np.abs(xy - c).max(axis=1).min() <= 1e-6 for c in corners), (
        "a corner that is no demo position"
    )


def test_no_dataset_is_one_line_naming_the_folder(tmp_path):
    from curriculum.common.envs.pusht import demo_coverage

    with pytest.raises(SystemExit) as caught:
        demo_coverage.main(
            ["--data", str(tmp_path / "none"), "--out", str(tmp_path / "out")]
        )
    assert str(caught.value).startswith("error: no dataset at") and "\n" not in str(
        caught.value
    )
    assert not (tmp_path / "out").exists()


def test_the_chapter_declares_the_coverage_run_with_its_repo_script():
    chapter = parse_chapter(
        REPO_ROOT / "chapters/phase1_imitation/ch1.1_bc.md", REPO_ROOT
    )
    assert (
        run_script(chapter, "demo-coverage")
        == "curriculum/common/envs/pusht/demo_coverage.py"
    )
    assert chapter.runs["default"]["keep"] == ["bc_policy.onnx"]


def test_an_out_that_is_a_file_is_refused_before_anything_is_read(tmp_path, capsys):
    from curriculum.common.envs.pusht import demo_coverage

    afile = tmp_path / "metrics-here"
    afile.write_text("not a folder")
    with pytest.raises(SystemExit) as caught:
        demo_coverage.main(["--data", str(tmp_path / "none"), "--out", str(afile)])
    assert caught.value.code == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    assert afile.read_text() == "not a folder"
