"""Test hygiene: everything a test (or a library it calls) writes goes to a temp dir.

Set at import time, before any test module imports lerobot, torch or mujoco, because
those read HF_HOME, TMPDIR and MUJOCO_GL once, on import.
"""

import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
# The temp dir the suite was started with. pytest-xdist's workers inherit the TMPDIR set
# below, so each would nest its own session dir inside the controller's; beside it, the
# paths stay short (Ray's AF_UNIX sockets must fit in 107 bytes:
# tests/tools/test_cluster.py).
_BASE_TMP = os.environ.setdefault("ZERO2ROBOT_TESTS_BASE_TMP", tempfile.gettempdir())
_SESSION_TMP = Path(tempfile.mkdtemp(prefix="zero2robot-tests-", dir=_BASE_TMP))

os.environ["TMPDIR"] = str(_SESSION_TMP)  # torchinductor and tempfile write here
os.environ["HF_HOME"] = str(_SESSION_TMP / "hf-home")  # datasets' Arrow cache
os.environ["HF_HUB_OFFLINE"] = "1"  # a local dataset must never fall back to the Hub
# book/_ext/precompress.py's sizes of compressed copies (the build's and the checker's)
os.environ["ZERO2ROBOT_CACHE"] = str(_SESSION_TMP / "zero2robot-cache")
# `import mujoco` loads no GL library, with or without libOSMesa on the machine; a test
# that renders gets OSMesa from PushTEnv.render()
# (curriculum/common/envs/pusht/offscreen_gl.py).
os.environ["MUJOCO_GL"] = "disable"
tempfile.tempdir = str(_SESSION_TMP)

# Tests import project code as `curriculum...` and `tools...` from the repo root, and
# the shared test code as `helpers` from tests/ (pyproject's pytest `pythonpath` does
# the same; this keeps a bare `pytest FILE` working).
for path in (REPO_ROOT / "tests", REPO_ROOT):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))


# a complete miniature repo: chapter, tangled files, results
MINIREPO = REPO_ROOT / "tests" / "fixtures" / "minirepo"


@pytest.fixture(scope="session")
def minirepo() -> Path:
    """The pristine fixture repo (read it; write only to a copy: the `repo` fixture)."""
    return MINIREPO


@pytest.fixture
def repo(tmp_path) -> Path:
    """A fresh copy of the fixture repo, for a test to change."""
    shutil.copytree(MINIREPO, tmp_path / "repo")
    return tmp_path / "repo"


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The checkout's root (conftest is not importable under
    --import-mode=importlib)."""
    return REPO_ROOT


def pytest_sessionfinish(session, exitstatus):
    shutil.rmtree(_SESSION_TMP, ignore_errors=True)


@pytest.fixture(scope="session")
def playground_policy() -> Path:
    """The ONNX policy the chapter's playground runs: chapter 1.1's default run keeps it
    in results/ (`keep: [bc_policy.onnx]`). ZERO2ROBOT_PLAYGROUND_POLICY points
    elsewhere for a development build made before the reference runs exist (the book
    build reads it too).
    """
    override = os.environ.get("ZERO2ROBOT_PLAYGROUND_POLICY")
    path = (
        Path(override)
        if override
        else REPO_ROOT / "results" / "ch1.1-bc" / "default" / "bc_policy.onnx"
    )
    if not path.is_file():
        pytest.fail(
            f"{path} does not exist: the playground's policy comes from the default run"
            " (fix: make results, or set ZERO2ROBOT_PLAYGROUND_POLICY to an ONNX"
            " export)"
        )
    return path


@pytest.fixture(scope="session")
def built_site(tmp_path_factory, playground_policy) -> Path:
    """The real book, built once per session with `tools book`'s command into a temp
    dir; its html folder."""
    import subprocess

    from tools.book_build import book_command

    out = tmp_path_factory.mktemp("built-book")
    done = subprocess.run(
        book_command(out),
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"},
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return out / "_build" / "html"


@pytest.fixture(scope="session")
def expert_demos(tmp_path_factory) -> Path:
    """Three real expert episodes (seed 0), as `make demos` writes them (smaller), made
    once: tests read them, or copy them to change them."""
    from curriculum.common.envs.pusht import gen_demos

    root = tmp_path_factory.mktemp("demos") / "demos"
    argv = ["--episodes", "3", "--seed", "0", "--out", str(root), "--no-video"]
    assert gen_demos.main(argv) == 0
    return root


@pytest.fixture(scope="session")
def site_url(built_site):
    """The built site served over HTTP on 127.0.0.1 (a free port) for the browser
    tests."""
    import functools
    import http.server
    import threading

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Quiet, directory=str(built_site))
    )
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()


def _can_mount() -> bool:
    probe = [
        "unshare",
        "-m",
        "--propagation",
        "private",
        "mount",
        "-t",
        "tmpfs",
        "none",
        "/mnt",
    ]
    return bool(shutil.which("unshare")) and (
        __import__("subprocess").run(probe, capture_output=True).returncode == 0
    )


@pytest.fixture(scope="session")
def small_disk():
    """``small_disk(folder, size="256k", fill=False, read_only=False)``: a command
    prefix that runs a command in a private mount namespace where ``folder`` is a real
    tmpfs of ``size`` (filled to the last byte with ``fill``), or a read-only bind mount
    of itself. Needs root (or a user namespace) and unshare(1); skips the test
    otherwise."""
    if not _can_mount():
        pytest.skip("needs root and unshare(1) to mount a small file system")

    def prefix(folder, size="256k", fill=False, read_only=False):
        if read_only:
            mount = f'mount --bind -o ro "{folder}" "{folder}"'
        else:
            mount = f'mount -t tmpfs -o size={size} tmpfs "{folder}"'
            if fill:
                mount += f' && (cat /dev/zero > "{folder}/filler" 2>/dev/null; true)'
        return [
            "unshare",
            "-m",
            "--propagation",
            "private",
            "sh",
            "-c",
            f'{mount} && exec "$@"',
            "sh",
        ]

    return prefix


# ---- pytest-xdist: heavy fixtures built once -----------------------------------------

# Session fixtures too costly to build on both workers (a book build; an expert run).
# Under `--dist loadgroup` (make test, make test-fast) every file that uses one runs on
# the worker of that fixture's group; every other file is a group of its own, so its
# module fixtures are built once too (what --dist loadfile does). A test's own
# xdist_group mark (tests/tools/test_cluster.py: one Ray head) wins.
HEAVY_SESSION_FIXTURES = ("built_site", "expert_demos")


def pytest_collection_modifyitems(config, items):
    # a worker's own `dist` is "no"; pytest-xdist tells it `loadgroup` (group names are
    # read on the workers, after this hook)
    if not getattr(config.option, "loadgroup", False):
        return
    heavy: dict[str, str] = {}
    for item in items:
        path = item.nodeid.split("::", 1)[0]
        for name in HEAVY_SESSION_FIXTURES:
            if name in item.fixturenames and path not in heavy:
                heavy[path] = name.replace("_", "-")
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            path = item.nodeid.split("::", 1)[0]
            item.add_marker(pytest.mark.xdist_group(heavy.get(path, path)))


# ---- the suite's cost (tests/cost_report.py) -----------------------------------------


def pytest_addoption(parser):
    parser.addoption(
        "--cost-report",
        metavar="PATH",
        help="write each test's setup, call and teardown seconds to PATH (JSON) and"
        " print the suite's time by area and chapter and its slowest tests",
    )


_DURATIONS: dict[str, dict] = {}
_STARTED: list[float] = []


def pytest_sessionstart(session):
    import time

    _STARTED.append(time.monotonic())


def pytest_runtest_logreport(report):
    # under xdist the controller gets every worker's reports here too
    _DURATIONS.setdefault(report.nodeid, {})[report.when] = report.duration


def pytest_terminal_summary(terminalreporter, config):
    path = config.getoption("--cost-report")
    if not path or hasattr(config, "workerinput"):
        return
    import json
    import time

    from cost_report import summary

    data = {
        "wall_s": time.monotonic() - _STARTED[0],
        "workers": getattr(config.option, "numprocesses", None) or 1,
        "tests": _DURATIONS,
    }
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    terminalreporter.write_sep("=", f"test cost (written to {path})")
    terminalreporter.write_line(summary(data))
