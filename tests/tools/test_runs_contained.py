"""`tools results` keeps a run inside its bounds: nothing the run starts outlives it or
the command (killed by SIGKILL, SIGHUP or SIGTERM), a file it keeps is one it wrote (no
symbolic link), and the code it runs is this checkout's (never another checkout's that
shares the venv).

Real subprocesses and real signals, on a tiny probe chapter in the fixture repo. Its
script does not put the repo root on sys.path itself: the command's PYTHONPATH must (the
runs that import nothing of the checkout's run on any code, old or new).
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import CHAPTER_HEAD, REPO_ROOT

from tools.cli import main

DEADLINE_S = 30  # generous: how long a process may take to be ended, never a speed test

PROBE_CHAPTER = (
    CHAPTER_HEAD
    + """zero2robot:
  slug: ch0-probe
  files:
    probe.py: curriculum/demo/probe.py
  runs:
    plain: {script: probe.py, flags: "--tally"}
    family: {script: probe.py, flags: "--family"}
    daemon: {script: probe.py, flags: "--daemon"}
    link: {script: probe.py, flags: "--link", keep: [notes.txt]}
    linked-folder: {script: probe.py, flags: "--link-folder", keep: [logs/notes.txt]}
    foreign: {script: probe.py, flags: "--tally --foreign"}
    abrupt: {script: probe.py, flags: "--abrupt"}
---

# A chapter whose runs leave processes behind, keep links or run other code

```{code-cell} python
:region: probe.py#main
import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

parser = argparse.ArgumentParser()
for flag in ["--tally", "--foreign", "--family", "--daemon", "--link", "--link-folder"]:
    parser.add_argument(flag, action="store_true")
parser.add_argument("--abrupt", action="store_true")
parser.add_argument("--out", type=Path, required=True)
args = parser.parse_args()
if args.foreign:
    sys.path.insert(0, os.environ["PROBE_FOREIGN"])  # another checkout goes first
if args.tally:  # the checkout's code, found on the path the run was given
    from curriculum.common.tally import tally

pids = Path(os.environ.get("PROBE_PIDS", os.devnull))
if args.family:
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(300)"])
    pids.write_text(f"{os.getpid()} {child.pid}")
    time.sleep(300)
if args.daemon:
    if os.fork() == 0:
        os.setsid()
        if os.fork() == 0:
            Path(f"{pids}.tmp").write_text(str(os.getpid()))
            os.replace(f"{pids}.tmp", pids)
            time.sleep(300)
        os._exit(0)
    while not pids.is_file():
        time.sleep(0.05)
args.out.mkdir(parents=True, exist_ok=True)
(args.out / "metrics.json").write_text(json.dumps({"total": tally(3) if args.tally else 0}))
if args.link:
    (args.out / "notes.txt").symlink_to(os.environ["PROBE_ELSEWHERE"])
if args.link_folder:
    (args.out / "logs").symlink_to(Path(os.environ["PROBE_ELSEWHERE"]).parent)
if args.abrupt:
    os._exit(0)
```
"""
)
TALLY = "def tally(seed: int) -> int:\n    return {weight} * seed\n"


@pytest.fixture
def probe(repo) -> Path:
    common = repo / "curriculum" / "common"
    common.mkdir(parents=True)
    (common / "__init__.py").write_text("")
    (common / "tally.py").write_text(TALLY.format(weight=7))
    (repo / "chapters" / "probe.md").write_text(PROBE_CHAPTER)
    assert main(["--root", str(repo), "tangle"]) == 0
    return repo


@pytest.fixture
def foreign(tmp_path) -> Path:
    """Another checkout: the same package, other code."""
    common = tmp_path / "other" / "curriculum" / "common"
    common.mkdir(parents=True)
    (common / "__init__.py").write_text("")
    (common / "tally.py").write_text(TALLY.format(weight=1000))
    return tmp_path / "other"


def results(root: Path, run: str) -> int:
    return main(
        ["--root", str(root), "results", "--chapter", "ch0-probe", "--run", run]
    )


def errors(capsys) -> list[str]:
    return [line for line in capsys.readouterr().err.splitlines() if line.strip()]


def landed(root: Path) -> list[str]:
    folder = root / "results" / "ch0-probe"
    return sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []


def gone(pid: int) -> bool:
    """PID has ended (a zombie has too)."""
    try:
        with open(f"/proc/{pid}/stat") as file:
            return file.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def parent_of(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as file:
        return int(file.read().rsplit(")", 1)[1].split()[1])


def end(pids: list[int]) -> None:
    """Cleanup after a failed test: SIGKILL what is left of PIDS, one by one."""
    for pid in pids:
        if not gone(pid):
            os.kill(pid, signal.SIGKILL)


def test_a_run_imports_this_checkouts_code_whatever_the_callers_pythonpath(
    probe, foreign, monkeypatch
):
    # the caller's PYTHONPATH names the other checkout; the venv's editable install
    # names a third (or none): the run gets neither
    monkeypatch.setenv("PYTHONPATH", str(foreign))
    assert results(probe, "plain") == 0
    metrics = probe / "results" / "ch0-probe" / "plain" / "metrics.json"
    assert json.loads(metrics.read_text()) == {"total": 21}


def test_a_run_that_imports_another_checkouts_code_is_refused_in_one_line(
    probe, foreign, monkeypatch, capsys
):
    monkeypatch.setenv("PROBE_FOREIGN", str(foreign))
    assert results(probe, "foreign") == 1
    lines = errors(capsys)
    assert len(lines) == 1, lines
    assert "ch0-probe/foreign" in lines[0], lines[0]
    assert "curriculum.common" in lines[0] and str(foreign) in lines[0], lines[0]
    assert "not in this checkout" in lines[0], lines[0]
    assert landed(probe) == []


def test_a_run_whose_process_reports_no_imports_is_refused_in_one_line(probe, capsys):
    assert results(probe, "abrupt") == 1
    lines = errors(capsys)
    assert len(lines) == 1 and "reported no imports" in lines[0], lines
    assert landed(probe) == []


@pytest.mark.parametrize(
    ("run", "named"), [("link", "notes.txt"), ("linked-folder", "logs")]
)
def test_a_keep_file_that_is_a_symbolic_link_is_refused_in_one_line(
    probe, tmp_path, monkeypatch, capsys, run, named
):
    elsewhere = tmp_path / "elsewhere" / "notes.txt"
    elsewhere.parent.mkdir()
    elsewhere.write_text("not the run's\n")
    monkeypatch.setenv("PROBE_ELSEWHERE", str(elsewhere))
    assert results(probe, run) == 1
    lines = errors(capsys)
    assert len(lines) == 1, lines
    assert f"ch0-probe/{run}" in lines[0] and "symbolic link" in lines[0], lines[0]
    assert f"{named} in its --out" in lines[0], lines[0]
    assert landed(probe) == []


def test_a_run_that_forks_a_daemon_does_not_return_while_the_daemon_lives(
    probe, tmp_path, monkeypatch
):
    pidfile = tmp_path / "daemon.pid"
    monkeypatch.setenv("PROBE_PIDS", str(pidfile))
    try:
        assert results(probe, "daemon") == 0
        daemon = int(pidfile.read_text())
        assert gone(daemon), f"the run's daemon {daemon} outlived it"
    finally:
        if pidfile.is_file():
            end([int(pidfile.read_text())])
    assert landed(probe) == ["daemon"]


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGHUP])
def test_a_killed_or_hung_up_results_ends_its_runs_and_their_children(
    probe, tmp_path, signum
):
    pidfile = tmp_path / "pids"
    command = [sys.executable, "-m", "tools", "--root", str(probe), "results"]
    command += ["--chapter", "ch0-probe", "--run", "family"]
    env = {**os.environ, "PROBE_PIDS": str(pidfile), "PYTHONPATH": str(REPO_ROOT)}
    parent = subprocess.Popen(
        command,
        cwd=REPO_ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    pids = []
    try:
        deadline = time.monotonic() + 60
        while not pidfile.is_file() or len(pidfile.read_text().split()) < 2:
            assert time.monotonic() < deadline and parent.poll() is None
            time.sleep(0.1)
        pids = [int(pid) for pid in pidfile.read_text().split()]  # the run, its child
        keeper = parent_of(pids[0])
        if keeper != parent.pid:  # the run's keeper, between them: it goes too
            pids.append(keeper)
        parent.send_signal(signum)
        _, err = parent.communicate(timeout=DEADLINE_S)
        deadline = time.monotonic() + DEADLINE_S
        while not all(gone(pid) for pid in pids) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = [pid for pid in pids if not gone(pid)]
        assert left == [], f"{left} outlived `tools results` ({signum!r})"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        end(pids)
    if signum == signal.SIGHUP:  # stopped as Ctrl-C stops it
        assert parent.returncode == 1 and "interrupted; nothing written" in err, err
        assert "Traceback" not in err
    assert landed(probe) == []
