"""False greens of `check` over results that hold together only on their face: a
metrics.json whose derived fields disagree with its counts, numbers no run writes,
provenance with impossible dates or times, a wall-clock row that is not its run's time,
and claims that are bounds of their results' own kind (issue 39).

Every bad input is made in a temp copy of the fixture repo (its files rehashed in its
provenance, so only the rule under test can see it), or in the real chapter's text in
memory over the committed results; each has a good twin that passes.
"""

import json
from pathlib import Path

import pytest
from helpers import REPO_ROOT

from tools import check, directives
from tools.chapter import parse_chapter
from tools.cli import main
from tools.fingerprint import artifact_fingerprint

RUN = "results/ch0-demo/default"
CHAPTER = "chapters/demo.md"


def verdict(root: Path) -> list[str]:
    failures, _ = check.check(root)
    return [f for f in failures if not f.startswith("notebooks/")]


def write_metrics(root: Path, metrics: dict | str) -> None:
    """METRICS as the run's metrics.json, its provenance's artifact rehashed."""
    path = root / RUN / "metrics.json"
    path.write_text(metrics if isinstance(metrics, str) else json.dumps(metrics))
    record = json.loads((root / RUN / "provenance.json").read_text())
    record["artifacts"]["metrics.json"] = artifact_fingerprint(path)
    (root / RUN / "provenance.json").write_text(json.dumps(record, indent=2))


def edit_provenance(root: Path, **fields) -> None:
    path = root / RUN / "provenance.json"
    path.write_text(json.dumps({**json.loads(path.read_text()), **fields}))


def metrics(root: Path) -> dict:
    return json.loads((root / RUN / "metrics.json").read_text())


# --- a metrics.json consistent in itself ----------------------------------------------


STARTS = [{"success": n < 3, "steps": n} for n in range(5)]


def test_a_success_rate_that_is_its_count_out_of_its_trials_passes(repo):
    write_metrics(repo, {**metrics(repo), "successes": 3})  # 3 of 5 = 0.6
    assert verdict(repo) == []


def test_starts_whose_count_and_means_agree_with_their_summaries_pass(repo):
    # 5 starts, 3 solved, steps 0..4: a mean of 2 (written to 6 decimals)
    good = {"successes": 3, "episodes": STARTS, "mean_steps": 2.0000004}
    write_metrics(repo, {**metrics(repo), **good})
    assert verdict(repo) == []


@pytest.mark.parametrize(
    "change, message",
    [
        (
            {"successes": 3, "success_rate": 0.618},
            "success_rate is 0.618, but successes 3 of eval_episodes 5 is 0.6",
        ),
        ({"successes": 6}, "successes is 6, not between 0 and eval_episodes 5"),
        ({"successes": -1}, "successes is -1, not between 0 and eval_episodes 5"),
        (
            {"near": {"episodes": 2, "successes": 3}},
            "near.successes is 3, not between 0 and near.episodes 2",
        ),
        (
            {"successes": 3, "episodes": [{"success": s} for s in [1, 1, 0, 0, 0]]},
            "successes is 3, but episodes solves 0 of 5 starts",
        ),
        (
            {"successes": 3, "episodes": STARTS[:4] + [{"success": False}] * 2},
            "eval_episodes is 5, but episodes lists 6 starts",
        ),
        (
            {"episodes": STARTS, "mean_steps": 2.1},
            "mean_steps is 2.1, but the mean of episodes' steps is 2.000000",
        ),
        ({"success_rate": 1.5}, "success_rate is 1.5, but a rate lies in [0, 1]"),
        ({"mean_stall_share": -0.1}, "mean_stall_share is -0.1, but a rate lies in"),
        ({"curve": [0.1, float("nan")]}, "curve.1 is nan (not a finite number)"),
        ({"final_val": float("-inf")}, "final_val is -inf (not a finite number)"),
        ({"frames": 10**400}, "frames is a 401-digit number (more than 2**53"),
        ({"scale": 1e39}, "scale is 1e+39 (more than 2**53"),
    ],
)
def test_a_metrics_json_that_disagrees_with_itself_is_one_line(repo, change, message):
    write_metrics(repo, {**metrics(repo), **change})
    failures = verdict(repo)
    assert len(failures) == 1, failures
    assert failures[0].startswith(f"{RUN}/metrics.json: {message}"), failures


def test_a_claim_reading_a_400_digit_integer_is_one_line_not_a_traceback(repo, capsys):
    write_metrics(repo, {**metrics(repo), "eval_episodes": 10**400})
    chapter = repo / CHAPTER
    chapter.write_text(
        chapter.read_text()
        + "\n:::{claim}\n:holds: {default/eval_episodes} > 4\nMany episodes.\n:::\n"
    )
    assert main(["--root", str(repo), "check"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and "OverflowError" not in err
    claim = [line for line in err.splitlines() if "claim 'Many episodes.'" in line]
    assert len(claim) == 1 and "eval_episodes is a 401-digit number" in claim[0], err


# --- provenance: real dates, real times -----------------------------------------------


@pytest.mark.parametrize(
    "fields, message",
    [
        (
            {"date": "2999-01-01T00:00:00Z"},
            "date '2999-01-01T00:00:00Z' is in the future",
        ),
        ({"date": "yesterday"}, "date 'yesterday' is not a UTC time"),
        ({"date": "2026-02-30T10:00:00Z"}, "date '2026-02-30T10:00:00Z' is not a UTC"),
        ({"wall_time_s": -5}, "wall_time_s -5 is not a finite number of seconds > 0"),
        ({"wall_time_s": 0}, "wall_time_s 0 is not a finite number of seconds > 0"),
        ({"wall_time_s": float("nan")}, "wall_time_s is nan (not a finite number)"),
        ({"wall_time_s": "3.0"}, "wall_time_s '3.0' is not a finite number"),
        ({"wall_time_s": 10**400}, "wall_time_s is a 401-digit number (more than"),
    ],
)
def test_a_provenance_with_an_impossible_date_or_time_is_one_line(
    repo, fields, message
):
    edit_provenance(repo, **fields)
    failures = verdict(repo)
    assert len(failures) == 1, failures
    assert failures[0].startswith(f"{RUN}/provenance.json: {message}"), failures


def test_a_provenance_holding_a_5000_digit_integer_is_one_line(repo, capsys):
    path = repo / RUN / "provenance.json"
    path.write_text(
        path.read_text().replace('"wall_time_s": 3.0', '"wall_time_s": ' + "9" * 5000)
    )
    assert main(["--root", str(repo), "check"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    assert f"{RUN}/provenance.json: not readable (Exceeds the limit" in err, err


def test_a_provenance_dated_by_the_writer_or_as_a_day_passes(repo):
    edit_provenance(repo, date="2026-12-14T02:07:47Z")
    assert verdict(repo) == []
    edit_provenance(repo, date="2026-12-14")
    assert verdict(repo) == []


# --- a wall-clock row is its run's time -----------------------------------------------

MACHINE = {"arch": "x86_64", "cpus": 2, "processor": "Fixture CPU", "system": "Linux"}
ROW = (
    'ch0-demo,default,cpu-laptop,measured,{minutes},"x86_64, 2 cpus, Fixture CPU",{day}'
)


def measured_by_the_run(root: Path, minutes: str, day: str = "2026-12-14") -> None:
    """The fixture's run made on MACHINE, its cpu-laptop row written with it."""
    edit_provenance(root, machine=MACHINE, date="2026-12-14T23:59:30Z")
    path = root / "results" / "wallclock.csv"
    lines = path.read_text().splitlines()
    lines[1] = ROW.format(minutes=minutes, day=day)
    path.write_text("\n".join(lines) + "\n")


def test_a_row_written_with_its_run_agrees_with_its_wall_time(repo):
    measured_by_the_run(repo, "0.05")  # 3.0 s
    assert verdict(repo) == []
    measured_by_the_run(repo, "0.05", day="2026-12-15")  # stamped past midnight
    assert verdict(repo) == []


def test_a_row_edited_away_from_its_runs_wall_time_is_not_green(repo):
    measured_by_the_run(repo, "0.50")
    failures = verdict(repo)
    assert failures == [
        "results/wallclock.csv:2: ch0-demo/default cpu-laptop says 0.50 min, but the"
        " run it measured took 3.0 s (0.05 min) by its provenance.json; fix: `python -m"
        " tools results --chapter ch0-demo --run default --tier cpu-laptop`"
    ]


def test_a_row_an_earlier_run_measured_is_named_in_a_note(repo):
    measured_by_the_run(repo, "0.50", day="2026-12-01")
    failures, notes = check.check(repo)
    assert not [f for f in failures if f.startswith("results/wallclock.csv")]
    assert any(
        "rows measured by an earlier run" in n and "line 2 (ch0-demo/default" in n
        for n in notes
    ), notes


def test_a_row_dated_after_the_run_it_times_is_not_green(repo):
    measured_by_the_run(repo, "0.05", day="2026-12-16")  # two days after the run
    failures = verdict(repo)
    assert failures == [
        "results/wallclock.csv:2: ch0-demo/default cpu-laptop is dated 2026-12-16,"
        " after the run it times ran (2026-12-14 by its provenance.json), and a timed"
        " run lands its results with its row; fix: `python -m tools results --chapter"
        " ch0-demo --run default --tier cpu-laptop`"
    ]


# --- book pages outside chapters -----------------------------------------------------

PAGE = """# Run it yourself

The demo solves {result}`ch0-demo/default/success_rate:.0%` of its starts.

:::{wallclock}
:run: ch0-demo/default
:tiers: cpu-laptop t4
:::
"""


def test_a_book_page_whose_references_resolve_passes(repo):
    (repo / "book" / "run-it-yourself.md").write_text(PAGE)
    assert verdict(repo) == []


@pytest.mark.parametrize(
    "old, new, message",
    [
        (
            "default/success_rate",
            "default/success_ratio",
            "ch0-demo/default/success_ratio:.0%: results/ch0-demo/default/metrics.json"
            " has no key 'success_ratio'",
        ),
        (
            "ch0-demo/default/success_rate",
            "ch0-demo/ghost/success_rate",
            "ch0-demo/ghost/success_rate:.0%: results/ch0-demo/ghost/metrics.json does"
            " not exist",
        ),
        (
            ":run: ch0-demo/default",
            ":run: ch0-demo/ghost",
            "wallclock: ch0-demo/ghost is not a run any chapter declares",
        ),
        (
            ":run: ch0-demo/default",
            ":run: default",
            "wallclock: run 'default' names no chapter, and this page declares no slug",
        ),
    ],
)
def test_a_book_page_naming_a_missing_result_or_run_fails_at_its_line(
    repo, old, new, message
):
    assert old in PAGE
    text = PAGE.replace(old, new)
    (repo / "book" / "run-it-yourself.md").write_text(text)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if new in t)
    if new.startswith(":run:"):
        line -= 1  # the directive's line
    failures = verdict(repo)
    assert len(failures) == 1, failures
    assert failures[0].startswith(f"book/run-it-yourself.md:{line}: {message}"), (
        failures
    )


# --- claims that are bounds of their results' own kind --------------------------------

REAL = REPO_ROOT / "chapters" / "phase1_imitation" / "ch1.1_bc.md"


def claim_failures(condition: str) -> tuple[int, list[str]]:
    """check_claims over the real chapter whose first claim reads CONDITION."""
    chapter = parse_chapter(REAL, REPO_ROOT)
    line, first, _ = next(directives.claims("".join(chapter.lines), chapter.rel))
    chapter.lines = [text.replace(first, condition) for text in chapter.lines]
    return line, check.check_claims(REPO_ROOT, chapter)


@pytest.mark.parametrize(
    "condition",
    [
        "{default/successes} >= 0",
        "{default/eval_episodes} > -1",
        "{default/mean_stall_share} <= 1",
        "{default/success_rate} >= 0",
        "{default/success_rate} <= 1",
        "{default/mean_final_coverage} >= 0 and {default/mean_final_coverage} <= 1",
        "{default/successes} <= {default/eval_episodes}",
        "{default/near_far.far.successes} <= {default/near_far.far.episodes}",
        (
            "wilson_low({default/successes}, {default/eval_episodes}) <="
            " {default/success_rate}"
        ),
        (
            "wilson_high({default/successes}, {default/eval_episodes}) >="
            " {default/success_rate}"
        ),
    ],
)
def test_a_claim_bounded_by_its_results_own_kind_is_refused_at_its_line(condition):
    line, failures = claim_failures(condition)
    assert len(failures) == 1, failures
    assert failures[0].startswith(f"{REAL.relative_to(REPO_ROOT)}:{line}: claim ")
    assert "cannot fail" in failures[0]


@pytest.mark.parametrize(
    "condition",
    [
        "{default/successes} >= 300",
        "{default/success_rate} > 0.6",
        "{default/mean_stall_share} < 0.2",
        "{default/successes} < {default/eval_episodes}",
        "wilson_low({default/successes}, {default/eval_episodes}) > 0.5",
        "{default/success_rate} - wilson_low({default/successes}, 500) < 0.05",
        "{default/final_train_loss} >= 0",
    ],
)
def test_a_claim_some_possible_result_would_falsify_is_accepted(condition):
    assert claim_failures(condition)[1] == []


# --- a directive option given twice ---------------------------------------------------


def test_a_holds_given_twice_is_an_error_at_its_second_line():
    chapter = parse_chapter(REAL, REPO_ROOT)
    line, condition, _ = next(directives.claims("".join(chapter.lines), chapter.rel))
    at = next(i for i, text in enumerate(chapter.lines) if condition in text)
    chapter.lines.insert(at + 1, ":holds: {default/successes} > 0\n")
    failures = check.check_claims(REPO_ROOT, chapter)
    assert failures == [
        f"{REAL.relative_to(REPO_ROOT)}:{at + 2}: {{claim}}: option `:holds:` is given"
        f" twice (first on line {at + 1}); myst-parser would keep only the last, so"
        " give it once"
    ]


def test_any_directive_option_given_twice_fails_the_checker(repo, capsys):
    chapter = repo / CHAPTER
    chapter.write_text(
        chapter.read_text()
        + "\n:::{wallclock}\n:run: default\n:tiers: t4\n:run: default\n:::\n"
    )
    assert main(["--root", str(repo), "check"]) == 1
    assert "option `:run:` is given twice" in capsys.readouterr().err
