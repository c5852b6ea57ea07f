"""outputs: which folders a command may replace, and replacing one whole."""

import errno
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import REPO_ROOT
from hypothesis import given
from hypothesis import strategies as st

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
    assert "refusing" in outputs.refusal(
        folder, "pusht-demos", holds=("meta/info.json",)
    )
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
    stale_ours, stale_theirs = (
        tmp_path / ".run.partial-old",
        tmp_path / ".run.partial-x",
    )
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


# ---- a live run's staging folder, and the one rule for leftovers ---------------------

HOLDER = """
import sys, time
from curriculum.common import outputs
print(outputs.make_staging(sys.argv[1], sys.argv[2]), flush=True)
time.sleep(600)
"""


@pytest.fixture
def live_staging(tmp_path):
    """A real other process holding a staging folder for tmp_path/run, as a running
    bc.py would."""
    holders = []

    def start(out, kind="bc-run"):
        holder = subprocess.Popen(
            [sys.executable, "-c", HOLDER, str(out), kind],
            stdout=subprocess.PIPE,
            text=True,
            cwd=REPO_ROOT,
            env={**os.environ, "PYTHONPATH": str(REPO_ROOT)},
        )
        holders.append(holder)
        return holder, Path(holder.stdout.readline().strip())

    yield start
    for holder in holders:
        holder.kill()
        holder.wait()


def test_a_live_runs_staging_folder_is_never_cleaned_and_a_second_run_is_refused(
    tmp_path, live_staging
):
    holder, staging = live_staging(tmp_path / "run")
    (staging / "bc_policy.pt").write_text("training...")
    outputs.clean_stale_staging(tmp_path / "run", "bc-run")
    assert (staging / "bc_policy.pt").read_text() == "training..."
    with pytest.raises(
        outputs.Busy, match=f"another run \\(process {holder.pid}\\) is writing"
    ):
        outputs.make_staging(tmp_path / "run", "bc-run")
    # the refused left none
    assert sorted(p.name for p in tmp_path.iterdir()) == [staging.name]
    holder.kill()  # SIGKILL: no clean-up of its own; the kernel drops its lock
    holder.wait()
    assert not outputs.in_use(staging)
    mine = outputs.make_staging(tmp_path / "run", "bc-run")  # now a leftover: removed
    assert sorted(p.name for p in tmp_path.iterdir()) == [mine.name]
    outputs.remove_staging(mine)


@pytest.mark.parametrize("marked", [True, False])
@pytest.mark.parametrize("live", [True, False])
def test_a_leftover_is_removed_exactly_when_it_is_ours_and_its_process_is_gone(
    tmp_path, live_staging, marked, live
):
    holder, staging = live_staging(tmp_path / "run")
    if not marked:
        (staging / outputs.MARKER).unlink()
    if not live:
        holder.kill()
        holder.wait()
    outputs.clean_stale_staging(tmp_path / "run", "bc-run")
    assert staging.exists() == (live or not marked)


def test_staged_output_refuses_a_second_run_in_one_line(tmp_path, live_staging):
    holder, staging = live_staging(tmp_path / "run")
    done = _staged_script(tmp_path, "pass")
    [line] = done.stderr.strip().splitlines()
    assert done.returncode == 1 and line.startswith("prog: error: --out another run"), (
        line
    )
    assert staging.is_dir() and not (tmp_path / "run").exists()


# ---- outputs inside outputs ----------------------------------------------------------


def test_an_output_inside_another_output_of_ours_is_refused(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    outputs.write_marker(run, "bc-run")
    for inner in (run / "demos", run / "a" / "b"):
        message = outputs.refusal(inner, "pusht-demos")
        assert message and f"lies inside {run}" in message
    assert outputs.refusal(tmp_path / "next-to-it", "pusht-demos") is None


def test_an_output_inside_this_processs_own_staging_folder_is_allowed(tmp_path):
    # bc.py --smoke's demos live here
    staging = outputs.make_staging(tmp_path / "run", "bc-run")
    assert outputs.refusal(staging / "smoke-demos", "pusht-demos") is None
    outputs.remove_staging(staging)


# ---- non-finite numbers --------------------------------------------------------------

finite_json = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False, allow_infinity=False),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=3), inner)
    ),
    max_leaves=12,
)


@given(finite_json)
def test_finite_json_has_no_nonfinite_number(value):
    assert outputs.nonfinite(value) is None


@given(
    finite_json, st.sampled_from([math.nan, math.inf, -math.inf]), st.text(max_size=3)
)
def test_a_nonfinite_number_anywhere_is_found_with_its_key_path(value, bad, key):
    document = {"metrics": [value, {key: bad}]}
    where, found = outputs.nonfinite(document)
    assert where == f"metrics.1.{key}" and (math.isnan(found) or found == bad)


def test_commit_refuses_a_json_file_holding_nan_and_leaves_out_as_it_was(tmp_path):
    done = _staged_script(
        tmp_path,
        "(out.path / 'metrics.json').write_text('{\"final_val_loss\":"
        " NaN}')\nout.commit()",
    )
    [line] = done.stderr.strip().splitlines()
    assert done.returncode == 1 and "metrics.json: final_val_loss is nan" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == []


# ---- the machine's state: full disk, read-only, too little memory --------------------


@pytest.mark.parametrize(
    "error, expected",
    [
        (
            OSError(errno.ENOSPC, "No space left on device", "/d/x.pt"),
            "the disk is full (at /d/x.pt)",
        ),
        (
            OSError(errno.EROFS, "Read-only file system", "/d"),
            "the file system is read-only",
        ),
        (OSError(errno.EACCES, "Permission denied", "/d"), "permission denied (at /d)"),
        (
            OSError(
                "Error writing bytes to file. Detail: [errno 28] No space left on"
                " device"
            ),
            "the disk is full (at /where)",
        ),
        (MemoryError(), "out of memory"),
        (
            RuntimeError(
                "DefaultCPUAllocator: can't allocate memory: you tried to allocate"
                " 360000000000 bytes."
            ),
            "out of memory (tried to allocate 335.3 GiB)",
        ),
        (
            RuntimeError("CUDA out of memory. Tried to allocate 20.00 GiB"),
            "out of memory (tried to allocate 20.00 GiB)",
        ),
    ],
)
def test_the_machines_state_is_one_line_naming_the_path_or_the_size(error, expected):
    assert expected in outputs.environment_error(error, Path("/where"))
    wrapped = ValueError("a library's own wrapper")
    wrapped.__cause__ = error
    assert expected in outputs.environment_error(wrapped, Path("/where"))


@pytest.mark.parametrize(
    "error",
    [
        OSError(errno.ENOENT, "No such file", "/x"),
        ValueError("a bug"),
        KeyError("x"),
        SystemExit("out of memory"),
    ],
)
def test_any_other_error_keeps_its_traceback(error):
    assert outputs.environment_error(error) is None


def _staged_script(tmp_path, body, wrap=None, timeout=120):
    """Run a script that stages tmp_path/run (as bc.py does), then runs `body`."""
    script = (
        "from curriculum.common.outputs import StagedOutput\nout ="
        f" StagedOutput({str(tmp_path / 'run')!r}, kind='bc-run',"
        f" program='prog')\n{body}\n"
    )
    command = [*(wrap or []), sys.executable, "-c", script]
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    return subprocess.run(
        command, capture_output=True, text=True, timeout=timeout, cwd=REPO_ROOT, env=env
    )


@pytest.mark.parametrize("fill", [False, True], ids=["fills up", "already full"])
def test_a_full_disk_is_one_line_and_leaves_no_staging_folder(
    tmp_path, small_disk, fill
):
    disk = tmp_path / "disk"
    disk.mkdir()
    script = (
        "from curriculum.common.outputs import StagedOutput\n"
        f"out = StagedOutput({str(disk / 'run')!r}, kind='bc-run', program='prog')\n"
        "(out.path / 'big.bin').write_bytes(bytes(1 << 20))\nout.commit()\n"
    )
    # the listing is printed in the namespace, where the small disk is mounted
    lister = (
        f"import os, sys; print(sorted(p for p in os.listdir({str(disk)!r}) if p !="
        " 'filler'))"
    )
    command = [
        *small_disk(disk, fill=fill),
        "sh",
        "-c",
        f'"{sys.executable}" -c "$1"; rc=$?; "{sys.executable}" -c "$2"; exit $rc',
        "sh",
        script,
        lister,
    ]
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    done = subprocess.run(
        command, capture_output=True, text=True, timeout=120, cwd=REPO_ROOT, env=env
    )
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 1 and len(lines) == 1, done.stderr
    assert lines[0].startswith("prog: ") and (
        "the disk is full" in lines[0] or "No space" in lines[0]
    )
    assert done.stdout.strip() == "[]"  # no run, no staging folder


def test_a_read_only_out_is_one_line(tmp_path, small_disk):
    disk = tmp_path / "disk"
    disk.mkdir()
    script = (
        "from curriculum.common.outputs import StagedOutput\n"
        f"StagedOutput({str(disk / 'run')!r}, kind='bc-run', program='prog')\n"
    )
    command = [*small_disk(disk, read_only=True), sys.executable, "-c", script]
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    done = subprocess.run(
        command, capture_output=True, text=True, timeout=120, cwd=REPO_ROOT, env=env
    )
    [line] = done.stderr.strip().splitlines()
    assert done.returncode == 1 and "Read-only file system" in line, line
    assert list(disk.iterdir()) == []
