"""The tools on damaged numbers and signals: one line each, never a traceback, nothing
orphaned.

A claim dividing by a committed zero, a `{result}` format spec too wide to render, a NaN
in a committed metrics.json or in a run's output, SIGTERM to `tools results`, and the
one leftover rule that tools/writer.py shares with curriculum/common/outputs.py.
"""

import json
import math
import os
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import pytest
from helpers import CHAPTER_HEAD, REPO_ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

from curriculum.common import outputs
from tools import results, writer
from tools.check import check
from tools.claims import ClaimError, evaluate
from tools.cli import main

CHAPTER = "chapters/demo.md"
RUN = "results/ch0-demo/default"


# ---- claims: a committed zero --------------------------------------------------------


@given(st.integers(-(10**6), 10**6) | st.floats(allow_nan=False, allow_infinity=False))
def test_a_claim_dividing_by_a_zero_result_is_a_claim_error_naming_the_values(
    numerator,
):
    values = {"run/top": numerator, "run/bottom": 0}
    with pytest.raises(ClaimError) as error:
        evaluate("{run/top} / {run/bottom} > 1", values.__getitem__)
    assert "divides by zero" in str(error.value) and "run/bottom = 0" in str(
        error.value
    )


@pytest.mark.parametrize(
    "condition",
    ["wilson_low({run/k}, {run/n}) > 0.1", "intervals_overlap({run/k}, {run/n}, 1, 2)"],
)
def test_a_function_refusing_a_zero_result_is_a_claim_error(condition):
    with pytest.raises(
        ClaimError, match="cannot be evaluated: a Wilson interval needs"
    ):
        evaluate(condition, {"run/k": 0, "run/n": 0}.__getitem__)


def test_check_reports_a_claim_over_a_committed_zero_in_one_line(repo):
    chapter = repo / CHAPTER
    claim = (
        ":::{claim}\n:holds: {default/success_rate} / ({default/eval_episodes} - 5) >"
        " 1\nThe demo run is better than itself.\n:::\n"
    )
    chapter.write_text(chapter.read_text() + "\n" + claim)
    failures, _ = check(repo)
    [line] = [f for f in failures if "claim" in f and not f.startswith("notebooks/")]
    assert line.startswith(f"{CHAPTER}:") and "divides by zero" in line, line
    assert "default/eval_episodes = 5" in line


# ---- {result} format specs -----------------------------------------------------------


@pytest.mark.parametrize(
    "fmt", [">99999999999999", ".999999999f", "0>1000", "x^101", ".31e"]
)
def test_a_format_spec_too_wide_or_too_precise_is_refused_before_formatting(fmt):
    # refused before format() builds anything: `>99999999999999` would exhaust memory,
    # `.999999999f` build a gigabyte; what was allocated says so, on any machine
    tracemalloc.start()
    try:
        with pytest.raises(
            results.MissingResult, match="width and precision are at most 100 and 30"
        ):
            results.render(0.6, fmt)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000, f"{peak} bytes allocated while refusing {fmt!r}"


@given(
    st.integers(0, results.MAX_WIDTH),
    st.integers(0, results.MAX_PRECISION),
    st.sampled_from(["f", "e", "%", "g"]),
    st.floats(-1e6, 1e6),
)
@settings(max_examples=200)
def test_a_format_spec_within_the_bounds_renders_as_python_formats_it(
    width, precision, kind, v
):
    fmt = f">{width}.{precision}{kind}"
    assert results.render(v, fmt) == format(v, fmt)


def test_check_reports_a_huge_format_spec_in_one_line(repo):
    chapter = repo / CHAPTER
    chapter.write_text(
        chapter.read_text() + "\nWide: {result}`default/success_rate:.999999999f`.\n"
    )
    failures, _ = check(repo)
    [line] = [
        f for f in failures if "999999999" in f and not f.startswith("notebooks/")
    ]
    assert line.startswith(f"{CHAPTER}:") and "at most 100 and 30" in line, line


# ---- NaN in committed results --------------------------------------------------------


@pytest.mark.parametrize("value", ["NaN", "Infinity", "-Infinity"])
def test_check_on_a_committed_nan_is_one_line_not_a_crash(repo, value):
    metrics = repo / RUN / "metrics.json"
    metrics.write_text(
        metrics.read_text().replace('"success_rate": 0.6', f'"success_rate": {value}')
    )
    chapter = repo / CHAPTER
    # a summary over runs: statistics.stdev used to raise AttributeError on a NaN
    chapter.write_text(
        chapter.read_text() + "\nOver runs: {result}`default+default/success_rate`.\n"
    )
    failures, _ = check(repo)
    lines = [f for f in failures if "not a finite number" in f]
    assert lines and all("success_rate is " in line for line in lines), failures


# ---- tools results: NaN in a run's output, SIGTERM -----------------------------------

PROBE_CHAPTER = (
    CHAPTER_HEAD
    + """zero2robot:
  slug: ch0-probe
  files:
    probe.py: curriculum/demo/probe.py
  runs:
    nan: {script: probe.py, flags: "--nan"}
    ok: {script: probe.py, flags: ""}
    hang: {script: probe.py, flags: "--hang"}
---

# A chapter whose runs write a NaN or hang

```{code-cell} python
:region: probe.py#main
import argparse
import json
import os
import time
from pathlib import Path

parser = argparse.ArgumentParser()
parser.add_argument("--nan", action="store_true")
parser.add_argument("--hang", action="store_true")
parser.add_argument("--out", type=Path, required=True)
args = parser.parse_args()
if args.hang:
    Path(os.environ["PROBE_PIDFILE"]).write_text(str(os.getpid()))
    time.sleep(300)
args.out.mkdir(parents=True, exist_ok=True)
loss = float("nan") if args.nan else 0.5
(args.out / "metrics.json").write_text(json.dumps({"curve": [1.0, {"val": loss}]}))
```
"""
)


@pytest.fixture
def probe(repo) -> Path:
    (repo / "chapters" / "probe.md").write_text(PROBE_CHAPTER)
    assert main(["--root", str(repo), "tangle"]) == 0
    return repo


def test_results_refuses_a_run_whose_metrics_hold_nan_naming_run_and_key(probe, capsys):
    before = sorted(p for p in (probe / "results").rglob("*"))
    code = main(
        ["--root", str(probe), "results", "--chapter", "ch0-probe", "--run", "nan"]
    )
    errors = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code != 0 and len(errors) == 1, errors
    assert "nan" in errors[0] and "metrics.json: curve.1.val is nan" in errors[0], (
        errors[0]
    )
    assert sorted(p for p in (probe / "results").rglob("*")) == before


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    # a zombie is gone too
    return Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"


def test_sigterm_to_results_stops_its_runs_like_ctrl_c_keeping_what_landed(
    probe, tmp_path
):
    pidfile = tmp_path / "pid"
    command = [sys.executable, "-m", "tools", "--root", str(probe), "results"]
    # one at a time: `ok` has ended and landed when `hang` starts
    command += ["--chapter", "ch0-probe", "--run", "ok", "hang", "--jobs", "1"]
    env = {**os.environ, "PROBE_PIDFILE": str(pidfile), "PYTHONPATH": str(REPO_ROOT)}
    results_process = subprocess.Popen(
        command,
        cwd=REPO_ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while not pidfile.is_file() or not pidfile.read_text():
        assert time.monotonic() < deadline and results_process.poll() is None
        time.sleep(0.1)
    child = int(pidfile.read_text())
    results_process.send_signal(signal.SIGTERM)
    try:
        _, err = results_process.communicate(timeout=30)
        deadline = time.monotonic() + 10
        while not _gone(child) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _gone(child), f"the run {child} outlived `tools results`"
    finally:
        if not _gone(child):
            os.kill(child, signal.SIGKILL)
    assert results_process.returncode != 0, err
    assert "interrupted; 1 of 2 run(s) landed" in err and "--stale" in err, err
    assert "Traceback" not in err
    landed = probe / "results" / "ch0-probe"
    assert (landed / "ok" / "metrics.json").is_file() and not (landed / "hang").exists()


# ---- the one leftover rule -----------------------------------------------------------


def test_a_staging_folder_this_process_holds_is_never_cleaned_as_a_leftover(tmp_path):
    # writer's old rule skipped only other live pids, so a commit in this same process
    # lost its staging folder to a clean-up; the lock says it is in use
    staging = writer.stage(tmp_path / "run", {"metrics.json": b"{}"})
    folder = staging.folder
    removed, kept = writer.clean_leftovers(tmp_path)
    assert (removed, kept) == ([], []) and (staging.path / "metrics.json").is_file()
    outputs.release(folder)  # as a killed process's: now a leftover
    removed, _ = writer.clean_leftovers(tmp_path)
    assert removed == [folder] and not folder.exists()


def test_a_killed_writers_staging_folder_is_cleaned(tmp_path):
    script = (
        "import sys, time; from pathlib import Path; from tools import"
        " writer\nprint(writer.stage(Path(sys.argv[1]) / 'run', {'a': b'1'}).folder,"
        " flush=True)\ntime.sleep(600)"
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", script, str(tmp_path)],
        cwd=REPO_ROOT,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO_ROOT)},
    )
    try:
        folder = Path(holder.stdout.readline().strip())
        assert writer.clean_leftovers(tmp_path) == ([], []) and folder.is_dir()
    finally:
        holder.kill()
        holder.wait()
    assert writer.clean_leftovers(tmp_path)[0] == [folder]


def test_nonfinite_is_the_one_rule_for_metrics(tmp_path):
    assert outputs.nonfinite(json.loads('{"a": [1, 2.5, {"b": -0.0}]}')) is None
    assert outputs.nonfinite(json.loads('{"a": [1, {"b": NaN}]}'))[0] == "a.1.b"
    assert math.isinf(outputs.nonfinite(json.loads("[Infinity]"))[1])
