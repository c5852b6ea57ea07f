"""The one staged-output primitive (outputs.Staging) and its one leftover rule, for the
scripts (StagedOutput, gen_demos) and the tools (tools/writer.py) alike: a live run's
staging folder is never removed, a dead one's is, whoever made it, and a folder the
project did not make is never touched."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import REPO_ROOT

from curriculum.common import outputs
from tools import writer

DEAD_PID = 2**22 + 12345  # above Linux's pid_max default: no process has it

# what a script (bc.py, gen_demos) and a tools commit each stage, then wait, as mid-run
HOLDERS = {
    "script": "print(outputs.make_staging(out, 'bc-run'), flush=True)",
    "tools": (
        "staged = writer.stage(out, {'metrics.json': b'{}'})\n"
        "print(getattr(staged, 'folder', staged), flush=True)"
    ),
}
# a staging folder's layout (outputs.py): the version being built, the previous one
NEW, OLD = "new", "old"


def python(code: str, *args, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", code, *map(str, args)],
        cwd=REPO_ROOT,
        env={**os.environ, "PYTHONPATH": str(REPO_ROOT)},
        text=True,
        **kwargs,
    )


@pytest.fixture
def holder():
    """holder(side, out): another process staging `out` as `side` does, still running;
    its staging folder."""
    started = []

    def start(side, out):
        code = (
            "import sys, time\nfrom pathlib import Path\n"
            "from curriculum.common import outputs\nfrom tools import writer\n"
            f"out = Path(sys.argv[1])\n{HOLDERS[side]}\ntime.sleep(600)\n"
        )
        process = python(code, out, stdout=subprocess.PIPE)
        started.append(process)
        line = process.stdout.readline().strip()
        assert line, f"the {side} holder printed no staging folder"
        return process, Path(line)

    yield start
    for process in started:
        process.kill()
        process.wait()


def names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_a_live_tools_commit_survives_a_scripts_cleanup_and_refuses_the_script(
    tmp_path, holder
):
    process, staging = holder("tools", tmp_path / "run")
    with pytest.raises(outputs.Busy, match=f"process {process.pid}"):
        outputs.make_staging(tmp_path / "run", "bc-run")
    assert writer.clean_leftovers(tmp_path) == ([], [])
    assert names(tmp_path) == [staging.name]
    assert (staging / NEW / "metrics.json").read_bytes() == b"{}"


def test_a_live_scripts_staging_folder_survives_a_tools_cleanup(tmp_path, holder):
    _, staging = holder("script", tmp_path / "run")
    (staging / "bc_policy.pt").write_text("training...")
    assert writer.clean_leftovers(tmp_path) == ([], [])
    assert (staging / "bc_policy.pt").read_text() == "training..."


def test_a_live_pid_keeps_its_staging_folder_even_with_its_lock_free(tmp_path):
    # a process that is alive but holds no lock (pid named in the folder): never removed
    alive = python("import time; time.sleep(600)")
    try:
        folder = tmp_path / f".run.partial-{alive.pid}-abc123"
        folder.mkdir()
        outputs.write_marker(folder, "bc-run")
        outputs.clean_stale_staging(tmp_path / "run", "bc-run")
        assert writer.clean_leftovers(tmp_path) == ([], []) and folder.is_dir()
    finally:
        alive.kill()
        alive.wait()
    assert writer.clean_leftovers(tmp_path) == ([folder], [])


@pytest.mark.parametrize("maker, cleaner", [("script", "tools"), ("tools", "script")])
def test_a_killed_runs_staging_folder_is_removed_whichever_side_made_it(
    tmp_path, holder, maker, cleaner
):
    process, staging = holder(maker, tmp_path / "run")
    process.kill()  # SIGKILL: no clean-up of its own; the kernel drops its lock
    process.wait()
    if cleaner == "tools":
        assert writer.clean_leftovers(tmp_path) == ([staging], [])
    else:
        mine = outputs.make_staging(tmp_path / "run", "bc-run")  # the next run
        assert names(tmp_path) == [mine.name]
        outputs.remove_staging(mine)
    assert not staging.exists()


def test_a_folder_the_project_did_not_make_is_never_removed(tmp_path):
    (tmp_path / "run").mkdir()  # its target exists, so no last copy is at stake
    foreign = [
        tmp_path / name
        for name in (
            f".run.staging-{DEAD_PID}-abc_1234",
            f".run.old-{DEAD_PID}-1765000000000000000",
            f".run.partial-{DEAD_PID}-abc_1234",
            ".run.partial-x",
        )
    ]
    for folder in foreign:
        folder.mkdir()
        (folder / "notes.txt").write_text("someone's")
    assert writer.clean_leftovers(tmp_path) == ([], [])
    outputs.remove_staging(outputs.make_staging(tmp_path / "run", "bc-run"))
    assert all((folder / "notes.txt").read_text() == "someone's" for folder in foreign)
    assert names(tmp_path) == sorted(["run", *(f.name for f in foreign)])


def test_the_last_copy_of_a_folder_is_kept_and_the_next_run_refused(tmp_path):
    # killed between the swap's two renames: `old` is all that is left of the run
    folder = tmp_path / f".run.partial-{DEAD_PID}-abc_1234"
    (folder / OLD).mkdir(parents=True)
    outputs.write_marker(folder, "bc-run")
    (folder / OLD / "bc_policy.pt").write_text("the only copy")
    with pytest.raises(outputs.Busy, match="holds the previous run.*move it back"):
        outputs.make_staging(tmp_path / "run", "bc-run")
    assert writer.clean_leftovers(tmp_path) == ([], [folder])
    assert (folder / OLD / "bc_policy.pt").read_text() == "the only copy"
    assert names(tmp_path) == [folder.name]


def test_a_tools_commit_swaps_in_whole_and_leaves_only_its_target(tmp_path):
    repo = tmp_path / "repo"
    (repo / "results" / "run").mkdir(parents=True)
    (repo / "results" / "run" / "stale.json").write_text("old")
    transaction = writer.Transaction(repo)
    transaction.replace_folder(Path("results/run"), {"metrics.json": b"{}"})
    transaction.write(Path("results/notes.txt"), "a\n")
    transaction.commit()
    assert names(repo / "results") == ["notes.txt", "run"]
    assert names(repo / "results" / "run") == ["metrics.json"]


def test_a_script_run_inside_another_gives_its_signal_handling_back(tmp_path):
    # gen_demos runs in process inside bc.py --smoke: after it, Ctrl-C is bc.py's again
    script = (
        "import os, signal, sys\nfrom curriculum.common.outputs import StagedOutput\n"
        "outer = StagedOutput(sys.argv[1], kind='bc-run', program='outer')\n"
        "with StagedOutput(outer.path / 'inner', 'pusht-demos', 'inner') as inner:\n"
        "    (inner.path / 'x').write_text('1')\n"
        "    inner.commit()\n"
        "os.kill(os.getpid(), signal.SIGINT)\n"
    )
    done = python(script, tmp_path / "run", stderr=subprocess.PIPE)
    _, err = done.communicate(timeout=60)
    assert done.returncode == 1
    assert err.strip().splitlines() == [
        f"outer: interrupted; {tmp_path / 'run'} left as it was"
    ]
    assert names(tmp_path) == []
