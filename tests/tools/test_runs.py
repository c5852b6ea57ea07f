"""`python -m tools results`: reference runs rerun into results/, with provenance the
checker accepts; each run lands when it succeeds, and a failed run of any kind writes
nothing.

The fixture repo gets a second, tiny chapter (written here, then really tangled) whose
script imports a curriculum/common module that itself imports another, and writes
metrics.json to --out. Its runs are real subprocesses.
"""

import csv
import hashlib
import json
import shutil
from pathlib import Path

import pytest
from helpers import CHAPTER_HEAD, snapshot

from tools import results as results_reader
from tools.chapter import parse_chapter
from tools.check import check, check_results
from tools.cli import main
from tools.fingerprint import code_fingerprints
from tools.imports import local_modules

CHAPTER = "chapters/probe.md"
SCRIPT = "curriculum/demo/probe.py"
COMMON = {
    "curriculum/common/__init__.py": "",
    "curriculum/common/tally.py": (
        "from .weights import WEIGHT\n\n\ndef tally(seed: int) -> int:\n"
        "    return WEIGHT * seed  # scaled\n"
    ),
    "curriculum/common/weights.py": "WEIGHT = 7\n",
}
PROBE_CHAPTER = (
    CHAPTER_HEAD
    + """zero2robot:
  slug: ch0-probe
  files:
    probe.py: curriculum/demo/probe.py
  runs:
    default: {script: probe.py, flags: "--seed 3", keep: [notes.txt]}
    other: {script: probe.py, flags: "--seed 5"}
    broken: {script: probe.py, flags: "--seed 1 --fail"}
    silent: {script: probe.py, flags: "--seed 1 --no-metrics"}
---

# A chapter whose runs the results tests run

```{code-cell} python
:region: probe.py#setup
import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root, as the real scripts do
from curriculum.common.tally import tally

parser = argparse.ArgumentParser()
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--fail", action="store_true")
parser.add_argument("--no-metrics", action="store_true")
parser.add_argument("--out", type=Path, required=True)
args = parser.parse_args()
```

```{code-cell} python
:region: probe.py#main
if args.fail:
    print("probe: step 1 of 2")
    sys.exit("probe: failing on purpose")
args.out.mkdir(parents=True, exist_ok=True)
if not args.no_metrics:
    (args.out / "metrics.json").write_text(json.dumps({"seed": args.seed, "total": tally(args.seed)}))
(args.out / "notes.txt").write_text("a small artifact the run keeps\\n")
(args.out / "scratch.bin").write_bytes(bytes(64))
```
"""
)


@pytest.fixture
def repo(repo) -> Path:
    """The fixture repo plus the probe chapter, whose runs these tests run."""
    root = repo
    for rel, text in COMMON.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    (root / CHAPTER).write_text(PROBE_CHAPTER)
    assert main(["--root", str(root), "tangle"]) == 0
    return root


def results(repo: Path, *args: str) -> int:
    """The command on the probe chapter (the fixture's own run, hello.py, takes no
    --out)."""
    chapter = [] if "--chapter" in args else ["--chapter", "ch0-probe"]
    return main(["--root", str(repo), "results", *chapter, *args])


def run_folder(repo: Path, run: str) -> Path:
    return repo / "results" / "ch0-probe" / run


def provenance(repo: Path, run: str) -> dict:
    return json.loads((run_folder(repo, run) / "provenance.json").read_text())


def test_a_run_writes_its_metrics_and_provenance_and_the_checker_passes(repo):
    assert results(repo, "--chapter", "ch0-probe", "--run", "default") == 0
    assert json.loads((run_folder(repo, "default") / "metrics.json").read_text()) == {
        "seed": 3,
        "total": 21,
    }
    recorded = provenance(repo, "default")
    assert (
        recorded["command"]
        == f"python {SCRIPT} --seed 3 --out results/ch0-probe/default"
    )
    assert recorded["flags"] == ["--seed", "3"]
    assert recorded["code"] == code_fingerprints(repo, [SCRIPT, *COMMON])
    assert set(recorded["packages"]) == {
        "python",
        "torch",
        "numpy",
        "mujoco",
        "lerobot",
        "onnxruntime",
    }
    assert recorded["machine"]["cpus"] >= 1 and recorded["wall_time_s"] > 0
    assert str(repo) not in json.dumps(recorded) and "/tmp" not in json.dumps(recorded)
    written = [
        p for p in run_folder(repo, "default").iterdir() if p.name != "provenance.json"
    ]
    assert recorded["artifacts"] == {
        p.name: "sha256:" + hashlib.sha256(p.read_bytes()).hexdigest() for p in written
    }
    assert "metrics.json" in recorded["artifacts"]
    assert recorded["data_files"] == {}
    # as `make results` does: notebooks show results
    assert main(["--root", str(repo), "notebooks"]) == 0
    failures, _ = check(repo)
    assert failures == []


def test_the_imports_followed_include_a_module_reached_only_through_a_relative_import(
    repo,
):
    assert local_modules(repo, SCRIPT) == sorted([SCRIPT, *COMMON])


def test_keep_commits_the_listed_files_and_no_other_output(repo):
    assert results(repo, "--run", "default") == 0
    assert sorted(p.name for p in run_folder(repo, "default").iterdir()) == [
        "metrics.json",
        "notes.txt",
        "provenance.json",
    ]


def test_runs_in_parallel_each_write_their_own_folder(repo):
    assert results(repo, "--run", "default", "other", "--jobs", "2") == 0
    assert (
        json.loads((run_folder(repo, "other") / "metrics.json").read_text())["total"]
        == 35
    )
    assert provenance(repo, "other")["command"].endswith(
        "--seed 5 --out results/ch0-probe/other"
    )


def test_a_rerun_replaces_the_folder_and_leaves_no_staging_behind(repo):
    assert results(repo, "--run", "default") == 0
    (run_folder(repo, "default") / "stale-extra.txt").write_text("from an older run")
    assert results(repo, "--run", "default") == 0
    assert not (run_folder(repo, "default") / "stale-extra.txt").exists()
    assert sorted(p.name for p in (repo / "results" / "ch0-probe").iterdir()) == [
        "default"
    ]


def test_stale_skips_a_fresh_run_and_runs_a_missing_one(repo, capsys):
    assert results(repo, "--run", "default") == 0
    kept = snapshot(run_folder(repo, "default"))
    capsys.readouterr()
    assert results(repo, "--stale", "--run", "default", "other") == 0
    out = capsys.readouterr().out
    assert "ch0-probe/other: not yet run" in out
    assert "1 of 2 selected run(s) fresh, skipped; 1 to rerun" in out
    assert "[start] ch0-probe/default" not in out
    assert snapshot(run_folder(repo, "default")) == kept
    assert provenance(repo, "other")["flags"] == ["--seed", "5"]
    assert check_results(repo, parse_chapter(repo / CHAPTER, repo))[0] == []


@pytest.mark.parametrize(
    "edit, reason",
    [
        (("curriculum/common/weights.py", "WEIGHT = 7", "WEIGHT = 8"), "stale:"),
        (
            ("results/ch0-probe/default/notes.txt", "small", "edited"),
            "edited after the run",
        ),
        ((CHAPTER, 'flags: "--seed 3"', 'flags: "--seed 4"'), "records the command"),
    ],
)
def test_stale_reruns_a_run_the_checker_would_flag_saying_why(
    repo, capsys, edit, reason
):
    assert results(repo, "--run", "default") == 0
    path, old, new = edit
    (repo / path).write_text((repo / path).read_text().replace(old, new, 1))
    capsys.readouterr()
    assert results(repo, "--stale", "--run", "default") == 0
    line = next(
        line
        for line in capsys.readouterr().out.splitlines()
        if line.startswith("results: ch0-probe/default:")
    )
    assert reason in line
    assert check_results(repo, parse_chapter(repo / CHAPTER, repo))[0] == []


def test_stale_with_every_run_fresh_runs_nothing_and_writes_nothing(repo, capsys):
    assert results(repo, "--run", "default", "other") == 0
    before = snapshot(repo)
    capsys.readouterr()
    assert results(repo, "--stale", "--run", "default", "other") == 0
    out = capsys.readouterr().out
    assert "2 of 2 selected run(s) fresh, skipped; nothing to rerun" in out
    assert "[start]" not in out
    assert snapshot(repo) == before


def test_a_failing_run_leaves_its_committed_results_untouched(repo, capsys):
    assert results(repo, "--run", "default") == 0
    before = snapshot(repo)
    chapter = repo / CHAPTER
    chapter.write_text(
        chapter.read_text().replace('flags: "--seed 3"', 'flags: "--seed 3 --fail"')
    )
    before[Path(CHAPTER)] = chapter.read_bytes()
    capsys.readouterr()
    assert results(repo, "--run", "default") == 1
    assert snapshot(repo) == before
    err = capsys.readouterr().err
    assert "probe: failing on purpose" in err  # the log's last lines
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert (
        len(errors) == 1
        and "ch0-probe/default" in errors[0]
        and "exited with status 1" in errors[0]
    )


def test_a_failing_run_stops_the_rest_and_what_landed_before_it_stays(repo, capsys):
    # one at a time, none timed yet so in declaration order: default, broken, silent
    assert results(repo, "--run", "default", "broken", "silent", "--jobs", "1") == 1
    err = capsys.readouterr().err
    assert (run_folder(repo, "default") / "metrics.json").is_file()
    assert not run_folder(repo, "broken").exists()
    assert not run_folder(repo, "silent").exists()  # never started after the failure
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "ch0-probe/broken" in errors[0], err
    assert "1 of 3 run(s) landed" in err and "--stale" in err, err
    failures, _ = check_results(repo, parse_chapter(repo / CHAPTER, repo))
    assert not [f for f in failures if "/default" in f], failures


def test_stale_after_a_failure_reruns_only_what_did_not_land(repo, capsys):
    assert results(repo, "--run", "default", "broken", "--jobs", "1") == 1
    landed = snapshot(run_folder(repo, "default"))
    edit_chapter(repo, 'flags: "--seed 1 --fail"', 'flags: "--seed 1"')  # the fix
    capsys.readouterr()
    assert results(repo, "--run", "default", "broken", "--stale") == 0
    out = capsys.readouterr().out
    assert "ch0-probe/broken" in out and "[start] ch0-probe/default" not in out, out
    assert snapshot(run_folder(repo, "default")) == landed
    assert provenance(repo, "broken")["flags"] == ["--seed", "1"]


def test_a_run_that_writes_no_metrics_is_an_error_and_writes_nothing(repo, capsys):
    before = snapshot(repo)
    assert results(repo, "--run", "silent") == 1
    assert snapshot(repo) == before
    err = capsys.readouterr().err
    assert "error: ch0-probe/silent:" in err and "wrote no metrics.json" in err


def test_tier_records_a_measured_row_and_keeps_every_other_row(repo):
    wallclock = repo / "results" / "wallclock.csv"
    old_rows = list(csv.DictReader(wallclock.open()))
    assert results(repo, "--run", "default", "--tier", "cpu-laptop") == 0
    rows = results_reader.read_wallclock(repo)  # still valid
    assert rows[: len(old_rows)] == old_rows
    (new,) = rows[len(old_rows) :]
    wall_s = provenance(repo, "default")["wall_time_s"]
    assert (new["chapter"], new["run"], new["tier"], new["status"]) == (
        "ch0-probe",
        "default",
        "cpu-laptop",
        "measured",
    )
    assert (
        float(new["minutes"]) == max(0.01, round(wall_s / 60, 2))
        and "cpus" in new["machine"]
        and new["date"]
    )


def test_tier_replaces_the_row_it_measured_again(repo):
    assert results(repo, "--run", "default", "--tier", "t4") == 0
    assert results(repo, "--run", "default", "--tier", "t4") == 0
    keys = [
        (r["chapter"], r["run"], r["tier"]) for r in results_reader.read_wallclock(repo)
    ]
    assert keys.count(("ch0-probe", "default", "t4")) == 1


def test_without_tier_wallclock_is_unchanged(repo):
    wallclock = repo / "results" / "wallclock.csv"
    before = wallclock.read_bytes()
    assert results(repo, "--run", "default") == 0
    assert wallclock.read_bytes() == before


@pytest.mark.parametrize(
    "path, old, new",
    [
        (
            SCRIPT,
            'json.dumps({"seed": args.seed,',
            'json.dumps({"seed": args.seed + 1,',
        ),
        # reached only through tally.py
        (
            "curriculum/common/weights.py",
            "WEIGHT = 7",
            "WEIGHT = 8",
        ),
    ],
)
def test_a_logic_edit_afterwards_makes_the_checker_flag_the_result_stale(
    repo, path, old, new
):
    assert results(repo, "--run", "default") == 0
    target = repo / path
    target.write_text(target.read_text().replace(old, new))
    chapter = parse_chapter(repo / CHAPTER, repo)
    failures, _ = check_results(repo, chapter)
    assert len(failures) == 1 and "stale" in failures[0] and path in failures[0]


@pytest.mark.parametrize(
    "path, old, new",
    [
        (
            SCRIPT,
            "if args.fail:",
            "# a comment a reader asked for\nif args.fail:  # and another",
        ),
        ("curriculum/common/tally.py", "# scaled", "# scaled by the weight"),
    ],
)
def test_a_comment_edit_afterwards_leaves_the_result_fresh(repo, path, old, new):
    assert results(repo, "--run", "default") == 0
    target = repo / path
    target.write_text(target.read_text().replace(old, new))
    assert check_results(repo, parse_chapter(repo / CHAPTER, repo)) == (
        [],
        [
            (
                "chapters/probe.md: run 'other' declared but not yet run"
                " (results/ch0-probe/other/)"
            ),
            (
                "chapters/probe.md: run 'broken' declared but not yet run"
                " (results/ch0-probe/broken/)"
            ),
            (
                "chapters/probe.md: run 'silent' declared but not yet run"
                " (results/ch0-probe/silent/)"
            ),
        ],
    )


# --- bad input: one error line, non-zero exit, nothing written ------------------------


def edit_chapter(repo: Path, old: str, new: str) -> None:
    chapter = repo / CHAPTER
    assert old in chapter.read_text()
    chapter.write_text(chapter.read_text().replace(old, new))


@pytest.mark.parametrize(
    "args, edit, message",
    [
        (["--chapter", "ch9-nope"], None, "no chapter has slug 'ch9-nope'"),
        (
            ["--chapter", "ch0-probe", "--run", "nope"],
            None,
            "no run named 'nope' in ch0-probe",
        ),
        (
            ["--run", "default", "--tier", "cpu-laptop", "--jobs", "2"],
            None,
            "use --jobs 1",
        ),
        (["--run", "default", "--tier", "../x"], None, "'../x' is not a tier name"),
        (["--run", "default", "--jobs", "0"], None, "must be at least 1"),
        (
            ["--run", "default"],
            (
                'script: probe.py, flags: "--seed 3"',
                'script: nope.py, flags: "--seed 3"',
            ),
            "script 'nope.py' is not a file declared",
        ),
        (
            ["--run", "default"],
            ('flags: "--seed 3"', 'flags: "--seed 3 --out elsewhere"'),
            "must not give --out",
        ),
        (
            ["--run", "default"],
            ("keep: [notes.txt]", "keep: [../notes.txt]"),
            "keep entry '../notes.txt'",
        ),
        (
            ["--run", "default"],
            ("keep: [notes.txt]", "keep: [missing.txt]"),
            "declares keep: missing.txt",
        ),
        (
            ["--run", "default"],
            ("sys.exit(", "raise SystemExit("),
            "tangled files differ",
        ),
    ],
)
def test_bad_input_is_one_error_line_and_writes_nothing(
    repo, capsys, args, edit, message
):
    if edit:
        edit_chapter(repo, *edit)
    before = snapshot(repo)
    capsys.readouterr()
    assert results(repo, *args) == 1
    assert snapshot(repo) == before
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0], err
    assert "Traceback" not in err


def test_stale_files_flags_a_changed_model_file_but_not_an_unchanged_one(tmp_path):
    # Data files a run loads (provenance "data_files", e.g. pusht.xml) go stale like
    # code.
    from tools.fingerprint import file_fingerprint
    from tools.provenance import stale_files

    model = tmp_path / "scene.xml"
    model.write_text("<mujoco/>\n")
    provenance = {"code": {}, "data_files": {"scene.xml": file_fingerprint(model)}}
    assert stale_files(tmp_path, provenance) == []
    model.write_text('<mujoco model="edited"/>\n')
    assert [rel for rel, _, _ in stale_files(tmp_path, provenance)] == ["scene.xml"]
    assert (
        stale_files(tmp_path, {"data_files": ["scene.xml"]})[0][0] == "provenance.json"
    )


# --- what provenance binds: uses, data files, artifacts; what the command may replace


def add_run(repo: Path, line: str) -> None:
    chapter = repo / CHAPTER
    chapter.write_text(
        chapter.read_text().replace("    other: {", f"    {line}\n    other: {{", 1)
    )


def test_a_script_named_in_uses_is_recorded_with_its_imports_and_its_edit_makes_the_run_stale(
    repo,
):
    (repo / "curriculum/demo/child.py").write_text(
        "from curriculum.common.weights import WEIGHT\n"
    )
    add_run(
        repo,
        'driver: {script: probe.py, flags: "--seed 2", uses:'
        " [curriculum/demo/child.py]}",
    )
    assert results(repo, "--run", "driver") == 0
    recorded = provenance(repo, "driver")
    assert recorded["uses"] == ["curriculum/demo/child.py"]
    assert {"curriculum/demo/child.py", "curriculum/common/weights.py"} <= set(
        recorded["code"]
    )
    (repo / "curriculum/demo/child.py").write_text(
        "from curriculum.common.weights import WEIGHT as W\n"
    )
    failures, _ = check(repo)
    assert any(
        f.startswith(
            "results/ch0-probe/driver/provenance.json: stale: curriculum/demo/child.py"
        )
        for f in failures
    )


def test_a_data_file_a_module_names_is_recorded_and_its_edit_makes_the_run_stale(repo):
    (repo / "curriculum/common/scene.xml").write_text("<mujoco/>\n")
    weights = repo / "curriculum/common/weights.py"
    weights.write_text(
        "from pathlib import Path\n\nSCENE ="
        ' Path(__file__).with_name("scene.xml")\nWEIGHT = 7\n'
    )
    assert results(repo, "--run", "default") == 0
    assert list(provenance(repo, "default")["data_files"]) == [
        "curriculum/common/scene.xml"
    ]
    assert main(["--root", str(repo), "notebooks"]) == 0
    assert check(repo)[0] == []
    (repo / "curriculum/common/scene.xml").write_text('<mujoco model="edited"/>\n')
    failures, _ = check(repo)
    assert any(
        "default/provenance.json: stale: curriculum/common/scene.xml" in f
        for f in failures
    )


def test_a_run_whose_script_is_a_repo_path_runs_like_a_declared_one(repo):
    (repo / "curriculum/demo/plain.py").write_text(
        "import argparse, json\nfrom pathlib import Path\np ="
        " argparse.ArgumentParser()\np.add_argument('--out', type=Path)\nout ="
        " p.parse_args().out\nout.mkdir(parents=True, exist_ok=True)\n(out /"
        " 'metrics.json').write_text(json.dumps({'ok': 1}))\n"
    )
    add_run(repo, "plain: {script: curriculum/demo/plain.py}")
    assert results(repo, "--run", "plain") == 0
    assert (
        provenance(repo, "plain")["command"]
        == "python curriculum/demo/plain.py --out results/ch0-probe/plain"
    )


def test_results_never_replaces_a_folder_it_did_not_write(repo, capsys):
    foreign = run_folder(repo, "default")
    foreign.mkdir(parents=True)
    (foreign / "mine.txt").write_text("someone's work\n")
    before = snapshot(repo)
    assert results(repo, "--run", "default") == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "error: results/ch0-probe/default: exists and was not written by `python -m"
        " tools results` (no provenance.json of ours); move it away, nothing was run"
    ]
    assert snapshot(repo) == before


def test_the_time_left_is_estimated_from_each_runs_last_wall_time():
    from tools.landing import Run
    from tools.runs import time_left

    runs = [
        Run(None, name, "s.py", [], [], expected_s=seconds)
        for name, seconds in (("a", 600), ("b", 300))
    ]
    assert time_left(runs, runs, {}, jobs=1) == "15.0 min"
    assert time_left(runs, runs, {}, jobs=2) == "7.5 min"
    # nothing timed yet: no guess
    assert time_left([Run(None, "c", "s.py", [], [])], [], {}, jobs=1) is None


def test_jobs_default_to_the_cores_this_process_may_use():
    from tools.provenance import available_cores
    from tools.runs import default_jobs

    assert default_jobs() == available_cores() >= 1


def test_runs_start_longest_first_by_their_last_wall_time_the_untimed_first():
    from tools.landing import Run
    from tools.runs import longest_first

    runs = [
        Run(None, name, "s.py", [], [], expected_s=seconds)
        for name, seconds in (
            ("short", 60),
            ("long", 900),
            ("new", 0.0),
            ("mid", 300),
            ("also-mid", 300),
        )
    ]
    assert [r.name for r in longest_first(runs)] == [
        "new",
        "long",
        "mid",
        "also-mid",
        "short",
    ]


def test_a_run_never_timed_starts_before_one_already_timed(repo, capsys):
    assert results(repo, "--run", "default") == 0
    capsys.readouterr()
    assert results(repo, "--run", "default", "other", "--jobs", "1") == 0
    starts = [
        line.split()[1]
        for line in capsys.readouterr().out.splitlines()
        if line.startswith("[start]")
    ]
    assert starts == ["ch0-probe/other:", "ch0-probe/default:"], starts


# --- the datasets a run reads (provenance "inputs") ----------------------------------


DATA_SCRIPT = (
    "import argparse, json\nfrom pathlib import Path\np ="
    " argparse.ArgumentParser()\np.add_argument('--data', type=Path,"
    " default=Path('outputs/probe-demos'))\np.add_argument('--smoke',"
    " action='store_true')\np.add_argument('--out', type=Path)\na ="
    " p.parse_args()\na.out.mkdir(parents=True, exist_ok=True)\nn ="
    " 0 if a.smoke else len(list(a.data.iterdir()))\n(a.out /"
    " 'metrics.json').write_text(json.dumps({'files': n}))\n"
)


def probe_demos(repo: Path, name: str = "probe-demos") -> Path:
    folder = repo / "outputs" / name
    (folder / "meta").mkdir(parents=True, exist_ok=True)
    (folder / "meta" / "stats.json").write_text('{"b": [1, 2], "a": {"y": 1, "x": 2}}')
    (folder / "data.bin").write_bytes(bytes(range(16)))
    return folder


def test_a_run_records_the_dataset_it_reads_and_goes_stale_when_it_changes(repo):
    from tools.fingerprint import dataset_fingerprint

    demos = probe_demos(repo)
    (repo / "curriculum/demo/reader.py").write_text(DATA_SCRIPT)
    add_run(repo, "reader: {script: curriculum/demo/reader.py}")
    assert results(repo, "--run", "reader") == 0
    assert provenance(repo, "reader")["inputs"] == {
        "outputs/probe-demos": dataset_fingerprint(demos)
    }
    assert main(["--root", str(repo), "notebooks"]) == 0
    assert check(repo)[0] == []
    # the same data, its JSON keys written in another order: still the same dataset
    (demos / "meta" / "stats.json").write_text('{"a": {"x": 2, "y": 1}, "b": [1, 2]}')
    assert check(repo)[0] == []
    # one byte of it changed: the run no longer rests on the data here
    (demos / "data.bin").write_bytes(bytes(range(1, 17)))
    failures, _ = check(repo)
    assert any(
        "reader/provenance.json: stale: outputs/probe-demos" in f for f in failures
    ), failures
    # and --stale reruns it, recording the data as it is now
    assert results(repo, "--run", "reader", "--stale") == 0
    assert provenance(repo, "reader")["inputs"] == {
        "outputs/probe-demos": dataset_fingerprint(demos)
    }
    # a clone without the dataset cannot compare, and says nothing
    shutil.rmtree(repo / "outputs")
    assert check(repo)[0] == []


def test_inputs_follow_the_data_flag_and_none_with_smoke_or_without_one(repo):
    from tools.inputs import run_inputs

    (repo / "curriculum/demo/reader.py").write_text(DATA_SCRIPT)
    script = "curriculum/demo/reader.py"
    assert run_inputs(repo, script, []) == ["outputs/probe-demos"]
    assert run_inputs(repo, script, ["--data", "outputs/other"]) == ["outputs/other"]
    assert run_inputs(repo, script, ["--data=outputs/x/"]) == ["outputs/x"]
    assert run_inputs(repo, script, ["--smoke"]) == []
    assert run_inputs(repo, script, ["--data", "/elsewhere/demos"]) == []
    assert run_inputs(repo, script, ["--data", "../demos"]) == []
    assert run_inputs(repo, SCRIPT, ["--seed", "3"]) == []  # no --data: reads none


def test_a_dataset_changed_while_its_run_runs_is_refused_and_nothing_lands(
    repo, capsys
):
    demos = probe_demos(repo)
    slow = DATA_SCRIPT.replace(
        "a = p.parse_args()",
        "a = p.parse_args()\n(a.data / 'data.bin').write_bytes(b'rewritten meanwhile')",
    )
    (repo / "curriculum/demo/reader.py").write_text(slow)
    add_run(repo, "reader: {script: curriculum/demo/reader.py}")
    assert results(repo, "--run", "reader") == 1
    assert "outputs/probe-demos" in capsys.readouterr().err
    assert not run_folder(repo, "reader").exists()
    assert demos.is_dir()


def test_a_policy_file_a_run_grades_is_an_input_and_a_new_one_makes_it_stale(repo):
    from tools.fingerprint import artifact_fingerprint
    from tools.inputs import run_inputs

    grader = DATA_SCRIPT.replace("'--data'", "'--policy'").replace(
        "len(list(a.data.iterdir()))", "len(a.policy.read_bytes())"
    )
    (repo / "curriculum/demo/grader.py").write_text(grader)
    script = "curriculum/demo/grader.py"
    assert run_inputs(repo, script, ["--policy", "results/policy.onnx"]) == [
        "results/policy.onnx"
    ]
    # (not under results/, where a file no run wrote fails the checker)
    policy = repo / "curriculum/demo/policy.onnx"
    policy.write_bytes(b"weights v1")
    add_run(
        repo,
        'grade: {script: curriculum/demo/grader.py, flags: "--policy'
        ' curriculum/demo/policy.onnx"}',
    )
    assert results(repo, "--run", "grade") == 0
    assert provenance(repo, "grade")["inputs"] == {
        "curriculum/demo/policy.onnx": artifact_fingerprint(policy)
    }
    assert main(["--root", str(repo), "notebooks"]) == 0
    assert check(repo)[0] == []
    policy.write_bytes(b"weights v2")
    failures, _ = check(repo)
    assert any(
        "grade/provenance.json: stale: curriculum/demo/policy.onnx" in f
        for f in failures
    ), failures
