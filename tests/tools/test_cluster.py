"""`python -m tools results --cluster ADDRESS`: declared runs as tasks on a real Ray
cluster.

COST: about 90 s on 2 (busy) cores. The module starts one real Ray head (`ray start
--head --block`, bound to 127.0.0.1, 2 CPUs, a free port: about 6 s) shared by
the tests that need one, and each `--cluster` call is a real `python -m tools` process
that joins it (about 5-8 s: Ray starts a worker for the shipped checkout, which imports
torch to record the machine). No mocks: the runs are the fixture book's cheap probe
runs, really run by Ray workers from the shipped checkout; the faults are real (a worker
process killed with SIGKILL, SIGINT to the command, a port nobody listens on, and one
where a plain socket listens: 20 s, the command's own deadline for Ray to connect). The
head is stopped at the end and no process of it may be left.
"""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import psutil
import pytest
from helpers import CHAPTER_HEAD, snapshot

from tools.check import check
from tools.cli import main
from tools.provenance import stale

# How long a test waits for Ray (the head to start, a run to start, a command to exit):
# generous, since on a loaded machine (two trainings on two cores) a niced head gets
# little CPU; a wait that runs out says where the command was (finish).
WAIT_S = 300
# 107 bytes less "/session_YYYY-MM-DD_HH-MM-SS_ffffff_PID/sockets/plasma_store"
RAY_TEMP_MAX = 43
# One head per module: under pytest-xdist (--dist loadgroup) its tests share one worker.
# Every test that runs `python -m tools` or a Ray head is slow; the edit loop keeps the
# one that calls the cluster module in process (what it ships).
pytestmark = pytest.mark.xdist_group("ray-head")
SLUG = "ch0-cluster"
SCRIPT = "curriculum/demo/cluster_probe.py"
# `curriculum` a regular package, as in the real repo: the probe's `sys.path.insert`
# then finds it in the shipped checkout, where a namespace package would lose to any
# regular `curriculum` on the path (PYTHONPATH, an editable install).
COMMON = {
    "curriculum/__init__.py": "",
    "curriculum/common/__init__.py": "",
    "curriculum/common/tally.py": (
        "from .weights import WEIGHT\n\n\ndef tally(seed: int) -> int:\n"
        "    return WEIGHT * seed\n"
    ),
    "curriculum/common/weights.py": "WEIGHT = 7\n",
}
CHAPTER = (
    CHAPTER_HEAD
    + f"""zero2robot:
  slug: {SLUG}
  files:
    probe.py: {SCRIPT}
  runs:
    a: {{script: probe.py, flags: "--seed 3", keep: [notes.txt]}}
    b: {{script: probe.py, flags: "--seed 5", cpus: 2}}
    hold: {{script: probe.py, flags: "--seed 9 --hold 120"}}
    big: {{script: probe.py, flags: "--seed 1", cpus: 3}}
---

# A chapter whose runs go to a cluster

```{{code-cell}} python
:region: probe.py#main
import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root, as the real scripts do
from curriculum.common.tally import tally

parser = argparse.ArgumentParser()
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--hold", type=float, default=0)
parser.add_argument("--out", type=Path, required=True)
args = parser.parse_args()
args.out.mkdir(parents=True, exist_ok=True)
(args.out / "notes.txt").write_text("a small artifact the run keeps\\n")
time.sleep(args.hold)
(args.out / "metrics.json").write_text(json.dumps({{"seed": args.seed, "total": tally(args.seed)}}))
```
"""
)


@pytest.fixture(scope="module")
def head():
    """A real Ray head on 127.0.0.1 (a free port, not a fixed one: another checkout's
    suite may run its own head on this machine) with 2 CPUs; stopped afterwards, nothing
    left."""
    # Ray's AF_UNIX socket paths (TEMP/session_<time>_<pid>/sockets/plasma_store) must
    # fit in 107 bytes: the head's temp dir goes straight into the suite's base temp
    # dir, not nested in a session's, and a base too long for it is said so.
    temp = Path(
        tempfile.mkdtemp(prefix="ray-", dir=os.environ["ZERO2ROBOT_TESTS_BASE_TMP"])
    )
    if len(str(temp)) > RAY_TEMP_MAX:
        shutil.rmtree(temp)
        pytest.fail(f"{temp} is too long for Ray's socket paths: set a shorter TMPDIR")
    env = {
        **os.environ,
        "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",
        "RAY_USAGE_STATS_ENABLED": "0",
    }
    ray = Path(sys.executable).with_name("ray")
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    log = (temp / "head.log").open("w")
    process = subprocess.Popen(
        [
            ray,
            "start",
            "--head",
            "--block",
            "--node-ip-address=127.0.0.1",
            f"--port={port}",
        ]
        + ["--num-cpus=2", "--include-dashboard=false", f"--temp-dir={temp}"],
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        # the head and every process it starts share this session
        start_new_session=True,
    )
    try:
        # generous: on a loaded machine the head's processes get little CPU
        deadline = time.monotonic() + WAIT_S
        while "Ray runtime started" not in (temp / "head.log").read_text():
            assert process.poll() is None, (temp / "head.log").read_text()
            assert time.monotonic() < deadline, (temp / "head.log").read_text()
            time.sleep(0.2)
        HEAD["sid"] = process.pid
        yield f"127.0.0.1:{port}"
    finally:  # a head that never came up is stopped too
        process.send_signal(signal.SIGTERM)  # `ray start --block` stops what it started
        process.wait(timeout=WAIT_S)
        log.close()
        left = wait_gone(lambda: session_processes(process.pid), 20)
        for leftover in left:  # ours (the head's session): end them, then fail
            leftover.kill()
        shutil.rmtree(temp, ignore_errors=True)
    assert not left, f"the Ray head left processes running: {[p.pid for p in left]}"


# the session of this module's head: its Ray workers, and so the runs they start
HEAD: dict[str, int] = {}


def session_processes(sid: int) -> list[psutil.Process]:
    found = []
    for process in psutil.process_iter():
        try:
            if os.getsid(process.pid) == sid:
                found.append(process)
        except (ProcessLookupError, PermissionError, psutil.Error):
            pass
    return found


def wait_gone(find, seconds: float) -> list:
    deadline = time.monotonic() + seconds
    while (left := find()) and time.monotonic() < deadline:
        time.sleep(0.2)
    return left


@pytest.fixture
def repo(repo) -> Path:
    """The fixture book plus the chapter above, tangled, as a git checkout (files added,
    not committed: --cluster ships what git tracks, as it is on disk)."""
    for rel, text in COMMON.items():
        (repo / rel).parent.mkdir(parents=True, exist_ok=True)
        (repo / rel).write_text(text)
    (repo / "chapters/cluster.md").write_text(CHAPTER)
    assert main(["--root", str(repo), "tangle"]) == 0
    assert main(["--root", str(repo), "notebooks"]) == 0  # the checker wants them
    subprocess.run(["git", "init", "-q"], cwd=repo, check=True)
    subprocess.run(["git", "add", "-A"], cwd=repo, check=True)
    return repo


def tools(repo: Path, *args: str, **options) -> subprocess.CompletedProcess:
    """`python -m tools results --chapter SLUG ARGS` as its own process, as a user runs
    it."""
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "tools",
            "--root",
            str(repo),
            "results",
            "--chapter",
            SLUG,
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=WAIT_S,
        **options,
    )


def start_tools(repo: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tools",
            "--root",
            str(repo),
            "results",
            "--chapter",
            SLUG,
            *args,
        ],
        # a command that hangs says where (finish)
        env={**os.environ, "PYTHONFAULTHANDLER": "1"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def finish(command: subprocess.Popen, timeout: float) -> tuple[str, str]:
    """The command's stdout and stderr once it has exited. One still running after
    TIMEOUT seconds gets SIGABRT, on which its faulthandler (start_tools sets
    PYTHONFAULTHANDLER) prints where each of its threads is: the test fails with that,
    and leaves no process behind."""
    try:
        return command.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        command.send_signal(signal.SIGABRT)
        out, err = command.communicate(timeout=60)
        pytest.fail(
            f"`python -m tools` did not exit within {timeout} s; where its threads"
            f" were:\n{err[-10000:]}\nstdout:\n{out[-3000:]}"
        )


def errors(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("error:")]


def folder(repo: Path, run: str) -> Path:
    return repo / "results" / SLUG / run


def the_hold_run(timeout: float = WAIT_S) -> psutil.Process:
    """The hold run's process, once a Ray worker of this module's head has started it
    (not another checkout's, whose suite may hold a run on this machine too)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for process in psutil.process_iter(["cmdline"]):
            cmdline = process.info["cmdline"] or []
            try:
                ours = os.getsid(process.ppid()) == HEAD["sid"]
            except (ProcessLookupError, PermissionError, psutil.Error):
                continue
            if (
                any(part.endswith("cluster_probe.py") for part in cmdline)
                and "--hold" in cmdline
                and ours
            ):
                return process
        time.sleep(0.2)
    pytest.fail("the hold run never started on the cluster")


# --- good input: the same bytes as a local run, and a green check ---------------------


@pytest.mark.slow
def test_cluster_runs_land_the_bytes_a_local_run_writes_and_check_is_green(repo, head):
    # An edit not yet added to git: the cluster gets the files as they are on disk.
    (repo / "curriculum/common/weights.py").write_text("WEIGHT = 8\n")
    local = tools(repo, "--run", "a", "b", "--jobs", "2")
    assert local.returncode == 0, local.stderr
    local_files = {run: snapshot(folder(repo, run)) for run in ("a", "b")}
    local_provenance = {run: provenance(repo, run) for run in ("a", "b")}

    remote = tools(repo, "--run", "a", "b", "--cluster", head)
    assert remote.returncode == 0, remote.stdout + remote.stderr
    assert remote.stderr == "", remote.stderr  # no Ray log lines
    assert (
        "wrote: results/ch0-cluster/a/ (metrics.json, notes.txt, provenance.json)"
        in remote.stdout
    )
    for run in ("a", "b"):
        files = snapshot(folder(repo, run))
        assert files.keys() == local_files[run].keys()
        assert files[Path("metrics.json")] == local_files[run][Path("metrics.json")]
        recorded, before = provenance(repo, run), local_provenance[run]
        for key in ("command", "flags", "code", "data_files", "artifacts"):
            assert recorded[key] == before[key], key
        assert recorded["ran_on"]["engine"] == "ray" and "ran_on" not in before
        assert recorded["machine"]["torch_threads_default"] >= 1
    assert json.loads((folder(repo, "a") / "metrics.json").read_text()) == {
        "seed": 3,
        "total": 24,
    }
    assert check(repo)[0] == []

    # ran_on is no input of any check: whatever it says, the result stays fresh...
    recorded = provenance(repo, "a")
    recorded["ran_on"] = {"engine": "somewhere else entirely"}
    (folder(repo, "a") / "provenance.json").write_text(json.dumps(recorded))
    assert check(repo)[0] == []
    assert not stale(repo, SLUG, "a")
    # ...while the code it recorded still counts.
    (repo / "curriculum/common/weights.py").write_text("WEIGHT = 9\n")
    assert stale(repo, SLUG, "a")


def provenance(repo: Path, run: str) -> dict:
    return json.loads((folder(repo, run) / "provenance.json").read_text())


# --- faults ---------------------------------------------------------------------------


@pytest.mark.slow
def test_a_killed_worker_fails_its_run_in_one_line_and_the_other_run_lands(repo, head):
    command = start_tools(repo, "--run", "a", "hold", "--cluster", head)
    run = the_hold_run()
    worker = run.parent()
    # the Ray worker, not the run
    assert worker.name().startswith("ray::"), worker.cmdline()
    worker.kill()
    out, err = finish(command, WAIT_S)
    assert command.returncode == 1, out + err
    assert len(errors(err)) == 1, err
    (line,) = errors(err)
    assert (
        line.startswith(f"error: {SLUG}/hold: the Ray worker running")
        and "died" in line
    ), err
    assert "Traceback" not in err
    assert (folder(repo, "a") / "metrics.json").is_file()  # the other run landed
    assert not folder(repo, "hold").exists()
    # no staging
    assert sorted(p.name for p in (repo / "results" / SLUG).iterdir()) == ["a"]
    # the run died too
    assert wait_gone(lambda: [run] if run.is_running() else [], 20) == []


@pytest.mark.slow
def test_ctrl_c_cancels_the_runs_on_the_cluster_and_writes_nothing(repo, head):
    before = snapshot(repo)
    command = start_tools(repo, "--run", "hold", "--cluster", head)
    run = the_hold_run()
    command.send_signal(signal.SIGINT)
    out, err = finish(command, WAIT_S)
    assert command.returncode == 1, out + err
    (line,) = errors(err)
    assert "interrupted; the cluster's runs were cancelled" in line, err
    assert "[cancelled] ch0-cluster/hold" in out
    assert wait_gone(lambda: [run] if run.is_running() else [], 20) == []
    assert snapshot(repo) == before


@pytest.mark.slow
def test_a_run_asking_more_cpus_than_any_node_has_is_refused_before_anything_runs(
    repo, head
):
    done = tools(repo, "--run", "a", "big", "--cluster", head)
    assert done.returncode == 1
    (line,) = errors(done.stderr)
    assert "run big asks for cpus: 3, but the largest node of the cluster has 2" in line
    assert not (repo / "results" / SLUG).exists()


@pytest.mark.slow
@pytest.mark.parametrize(
    "listening", [False, True], ids=["nobody-listens", "not-ray-listens"]
)
def test_an_unreachable_address_is_one_line_and_nothing_runs(repo, listening):
    # a port nobody listens on, or something that is not Ray
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        port = server.getsockname()[1]
        if listening:
            server.listen()
        else:
            server.close()
        # Ray alone would retry for minutes: tools()'s timeout bounds that hang; how
        # soon the line comes, benchmarks/bench_tools.py prints against its target
        done = tools(repo, "--run", "a", "--cluster", f"127.0.0.1:{port}")
    assert done.returncode == 1
    (line,) = errors(done.stderr)
    expected = (
        "answers, but no Ray cluster joined"
        if listening
        else "no Ray cluster answers at"
    )
    assert expected in line and f"127.0.0.1:{port}" in line, done.stderr
    # and nothing else: no Ray log lines, no traceback
    assert done.stderr.strip() == line
    assert not (repo / "results" / SLUG).exists()


# --- bad input, no cluster needed -----------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, edit, message",
    [
        (["--cluster", "nowhere"], None, "'nowhere' is not HOST:PORT"),
        (
            ["--cluster", "127.0.0.1:1", "--jobs", "2"],
            None,
            "--jobs: not with --cluster",
        ),
        (
            ["--cluster", "127.0.0.1:1", "--tier", "t4"],
            None,
            "--tier: not with --cluster",
        ),
        (
            [],
            ("cpus: 2", "cpus: 0"),
            "run b: `cpus` must be a whole number >= 1, not 0",
        ),
        (
            [],
            ("cpus: 2", "cpus: two"),
            "run b: `cpus` must be a whole number >= 1, not 'two'",
        ),
    ],
)
def test_bad_cluster_input_is_one_error_line_and_writes_nothing(
    repo, args, edit, message
):
    if edit:
        chapter = repo / "chapters/cluster.md"
        chapter.write_text(chapter.read_text().replace(*edit))
    before = snapshot(repo)
    done = tools(repo, "--run", "a", *args)
    assert done.returncode == 1
    (line,) = errors(done.stderr)
    assert message in line, done.stderr
    assert snapshot(repo) == before


@pytest.mark.slow
def test_a_module_git_does_not_track_is_refused_before_anything_is_shipped(repo):
    (repo / "curriculum/common/extra.py").write_text("EXTRA = 1\n")
    (repo / "curriculum/common/weights.py").write_text(
        "from .extra import EXTRA\n\nWEIGHT = 7\n"
    )
    done = tools(repo, "--run", "a", "--cluster", "127.0.0.1:1")
    assert done.returncode == 1
    (line,) = errors(done.stderr)
    assert line.startswith(
        "error: curriculum/common/extra.py: run ch0-cluster/a needs it, but git"
    )
    assert "fix: git add it" in line


@pytest.mark.slow
def test_a_root_that_is_no_git_checkout_is_refused(repo):
    shutil.rmtree(repo / ".git")
    done = tools(repo, "--run", "a", "--cluster", "127.0.0.1:1")
    assert done.returncode == 1
    (line,) = errors(done.stderr)
    assert "--cluster ships the repo's tracked files, but `git ls-files` failed" in line


@pytest.mark.slow
def test_without_ray_cluster_is_one_line_that_says_what_to_install(repo):
    # The interpreter as it is, with ray made unimportable the way a missing package is.
    program = (
        "import sys; sys.modules['ray'] = None\n"
        "from tools.cli import main\n"
        f"sys.exit(main(['--root', {str(repo)!r}, 'results', '--chapter', {SLUG!r}, "
        "'--run', 'a', '--cluster', 'auto']))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", program], capture_output=True, text=True
    )
    assert done.returncode == 1
    assert (
        done.stderr.strip()
        == "error: --cluster: needs Ray, which is not installed; fix: pip install -e"
        " .[cluster]"
    )


@pytest.mark.slow
def test_only_the_cluster_module_imports_ray_and_a_local_run_never_does(
    repo, repo_root
):
    importers = [
        path.relative_to(repo_root).as_posix()
        for folder_ in ("tools", "curriculum")
        for path in (repo_root / folder_).rglob("*.py")
        if any(
            line.strip().startswith(("import ray", "from ray"))
            for line in path.read_text().splitlines()
        )
    ]
    assert importers == ["tools/cluster.py"]
    program = (
        f"import sys\nfrom tools.cli import main\ncode = main(['--root', {str(repo)!r},"
        f" 'results', '--chapter', {SLUG!r}, '--run', 'a'])\nassert code == 0 and 'ray'"
        " not in sys.modules, sorted(sys.modules)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", program], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr


def test_the_demo_dataset_is_shipped_with_the_tracked_files_and_other_outputs_are_not(
    repo, tmp_path
):
    from tools.cluster import ship

    demos = repo / "outputs" / "pusht-demos"
    (demos / "data").mkdir(parents=True)
    (demos / "data" / "file-000.parquet").write_bytes(b"rows")
    (demos / "meta").mkdir()
    (demos / "meta" / "info.json").write_text("{}")
    (repo / "outputs" / "my-run").mkdir()
    (repo / "outputs" / "my-run" / "metrics.json").write_text("{}")
    with zipfile.ZipFile(ship(repo, [], tmp_path / "checkout.zip")) as archive:
        names = set(archive.namelist())
    assert {
        "outputs/pusht-demos/data/file-000.parquet",
        "outputs/pusht-demos/meta/info.json",
    } <= names
    assert not any(name.startswith("outputs/my-run") for name in names)
    assert any(name.endswith(".md") for name in names)  # the tracked files, as before
