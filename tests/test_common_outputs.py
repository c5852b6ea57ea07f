"""outputs: which folders a command may replace, and replacing one whole."""

import os

import pytest

from curriculum.common import outputs


def test_a_new_or_empty_folder_or_one_of_ours_may_be_replaced(tmp_path):
    assert outputs.refusal(tmp_path / "new", "bc-run") is None
    (tmp_path / "empty").mkdir()
    assert outputs.refusal(tmp_path / "empty", "bc-run") is None
    ours = tmp_path / "ours"
    ours.mkdir()
    outputs.write_marker(ours, "bc-run")
    (ours / "metrics.json").write_text("{}")
    assert outputs.refusal(ours, "bc-run") is None


@pytest.mark.parametrize(
    "setup, expected",
    [
        ("git", "a git repository (.git)"),
        ("notes", "1 entries (notes.txt)"),
        ("other kind", "not a bc-run this project wrote"),
        ("forged marker", "not a bc-run this project wrote"),
    ],
)
def test_any_other_folder_is_refused_saying_what_is_there(tmp_path, setup, expected):
    folder = tmp_path / "victim"
    folder.mkdir()
    if setup == "git":
        (folder / ".git").mkdir()
    elif setup == "notes":
        (folder / "notes.txt").write_text("x")
    elif setup == "other kind":
        outputs.write_marker(folder, "pusht-demos")
    else:
        (folder / outputs.MARKER).write_text("{not json")
    message = outputs.refusal(folder, "bc-run")
    assert message and expected in message and "refusing to replace it" in message


def test_a_kind_that_always_holds_a_file_needs_it(tmp_path):
    folder = tmp_path / "demos"
    folder.mkdir()
    outputs.write_marker(folder, "pusht-demos")
    assert "refusing" in outputs.refusal(folder, "pusht-demos", holds=("meta/info.json",))
    (folder / "meta").mkdir()
    (folder / "meta" / "info.json").write_text("{}")
    assert outputs.refusal(folder, "pusht-demos", holds=("meta/info.json",)) is None


def test_a_file_or_a_link_is_not_a_folder(tmp_path):
    (tmp_path / "file").write_text("x")
    assert "is not a folder" in outputs.refusal(tmp_path / "file", "bc-run")
    os.symlink(tmp_path, tmp_path / "link")
    assert "is not a folder" in outputs.refusal(tmp_path / "link", "bc-run")


def test_swap_in_replaces_the_whole_folder(tmp_path):
    out, new = tmp_path / "out", tmp_path / "new"
    out.mkdir()
    (out / "old-only.txt").write_text("old")
    new.mkdir()
    (new / "metrics.json").write_text("new")
    outputs.swap_in(new, out)
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_staging_is_a_hidden_sibling_marked_as_ours_and_stale_ones_of_ours_go(tmp_path):
    stale_ours, stale_theirs = tmp_path / ".run.partial-old", tmp_path / ".run.partial-x"
    stale_ours.mkdir()
    outputs.write_marker(stale_ours, "bc-run")
    stale_theirs.mkdir()
    staging = outputs.make_staging(tmp_path / "run", "bc-run")
    assert staging.parent == tmp_path and staging.name.startswith(".run.partial-")
    assert outputs.is_ours(staging, "bc-run")
    assert not stale_ours.exists() and stale_theirs.exists()


def test_staging_under_a_file_raises_oserror(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OSError):
        outputs.make_staging(tmp_path / "file" / "run", "bc-run")
