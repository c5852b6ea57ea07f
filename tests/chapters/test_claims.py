"""Chapter 1.1's claims and reference runs, checked against the committed results.

The prose's claims are claim blocks in the chapter (sentence plus condition); if `make
results` produces numbers that flip one, the claim test fails naming the sentence, and
the prose must be rewritten to say what was measured. The other tests check that each
run ran with the flags the chapter declares, so a comparison is the one the prose
describes.
"""

import shlex

from helpers import REPO_ROOT, metrics

from tools import directives
from tools.chapter import parse_chapter
from tools.check import check_claims

RUNS = REPO_ROOT / "results" / "ch1.1-bc"
CHAPTER = parse_chapter(REPO_ROOT / "chapters/phase1_imitation/ch1.1_bc.md", REPO_ROOT)


def declared_flags(run: str) -> dict[str, str]:
    """The run's flags as the chapter declares them (zero2robot.runs): {"seed": "0",
    ...}."""
    words = shlex.split(CHAPTER.runs[run].get("flags", ""))
    return {
        flag.removeprefix("--"): value
        for flag, value in zip(words[::2], words[1::2], strict=True)
    }


def assert_ran_as_declared(run: str) -> None:
    """Each flag the chapter gives the run is what its metrics.json says the run
    used."""
    m = metrics(RUNS / run)
    for key, value in declared_flags(run).items():
        assert str(m[key]) == value, (
            f"{run}: --{key} {value} declared, but metrics.json says {m[key]!r}"
        )


def test_every_claim_block_of_the_chapter_holds():
    # The prose's qualitative claims are claim blocks in the chapter, each with its
    # condition over results/; this runs the checker's own claim check, with no numbers
    # of its own.
    claims = list(directives.claims("".join(CHAPTER.lines), CHAPTER.rel))
    assert len(claims) >= 8, "the chapter's claims went missing"
    assert check_claims(REPO_ROOT, CHAPTER) == []


def test_the_default_run_is_the_chapter_default():
    # "the default run": only the seed is given, so every other setting is bc.py's own
    # default.
    assert set(declared_flags("default")) == {"seed"}
    assert_ran_as_declared("default")
    assert not metrics(RUNS / "default")["smoke"]


def test_the_seed_runs_differ_from_the_default_run_only_in_the_seed():
    for run, seed in (("seed-1", "1"), ("seed-2", "2")):
        assert declared_flags(run) == {"seed": seed}
        assert_ran_as_declared(run)


def test_the_constant_lr_and_narrow_runs_change_one_flag_of_the_default_run():
    assert declared_flags("constant-lr") == {"seed": "0", "lr_schedule": "constant"}
    assert declared_flags("narrow") == {"seed": "0", "normalize": "narrow"}
    for run in ("constant-lr", "narrow"):
        assert_ran_as_declared(run)


def test_the_break_it_runs_differ_only_in_normalize():
    full, narrow = declared_flags("break-full"), declared_flags("break-narrow")
    assert {k: v for k, v in narrow.items() if k != "normalize"} == full and narrow[
        "normalize"
    ] == "narrow"
    assert_ran_as_declared("break-full")
    assert_ran_as_declared("break-narrow")
    # bc.py's default, which break-full leaves alone
    assert metrics(RUNS / "break-full")["normalize"] == "full"


def test_the_expert_eval_run_plays_exactly_the_starts_bc_is_graded_on():
    # BC and the expert compare start by start: the same reset seeds, in the same order.
    expert, clone = (
        metrics(RUNS / "expert-eval")["episodes"],
        metrics(RUNS / "default")["episodes"],
    )
    assert [e["seed"] for e in expert] == [e["seed"] for e in clone]
