"""What a paired comparison's runs differ in (tools/comparisons.py): declared where the
comparison is made, refused by `tools check` otherwise, shown on the page."""

import json

import pytest
from helpers import CHAPTER_HEAD

from tools import check, comparisons, results
from tools.chapter import load_chapters

TRAIN = """import argparse

def detect_device():
    return "cpu"

parser = argparse.ArgumentParser()
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--chunk_size", type=int, default=4)
parser.add_argument("--loss", choices=("l1", "mse"), default="l1")
parser.add_argument("--lr", type=float, default=1e-3)
parser.add_argument("--also", type=int, nargs="+", default=[])
parser.add_argument("--device", default=detect_device())
parser.add_argument("--rerun", action=argparse.BooleanOptionalAction, default=True)
parser.add_argument("--smoke", action="store_true")
args = parser.parse_args()
"""

RUNS = {
    "default": "--seed 0",
    "four": "--seed 0 --chunk_size 4 --lr 0.001",  # the defaults, written out
    "k1": "--seed 0 --chunk_size 1 --loss mse",
    "seed-1": "--seed 1",
    "seed-2": "--seed 2",
    "mse": "--seed 0 --loss mse",
    "mse-seed-1": "--seed 1 --loss mse",
    "mse-seed-2": "--seed 2 --loss mse",
    "mse-k1-seed-2": "--seed 2 --loss mse --chunk_size 1",
    "cpu": "--seed 0 --device cpu",
    "no-rerun": "--seed 0 --no-rerun",
    "also": "--seed 0 --also 1 2",
}


def make_book(root, prose: str, runs=RUNS):
    """A repo of two chapters: `ch` (train.py's runs, PROSE) and `other` (another
    script's run `base`); returns `ch`, the chapters and the chapter's text lines."""
    (root / "curriculum").mkdir(parents=True, exist_ok=True)
    (root / "curriculum" / "train.py").write_text(TRAIN)
    (root / "curriculum" / "other.py").write_text(TRAIN.replace("4)", "8)"))
    (root / "chapters").mkdir(exist_ok=True)
    declared = "".join(
        f'    {name}: {{script: curriculum/train.py, flags: "{flags}"}}\n'
        for name, flags in runs.items()
    )
    (root / "chapters" / "ch.md").write_text(
        CHAPTER_HEAD
        + f"zero2robot:\n  slug: ch\n  runs:\n{declared}---\n\n# Ch\n\n"
        + prose
    )
    (root / "chapters" / "other.md").write_text(
        CHAPTER_HEAD
        + "zero2robot:\n  slug: other\n  runs:\n"
        + '    base: {script: curriculum/other.py, flags: "--seed 0 --loss mse"}\n'
        + "---\n\n# Other\n"
    )
    chapters = load_chapters(root)
    return next(c for c in chapters if c.slug == "ch"), chapters


def refusals(root, prose: str) -> list[str]:
    chapter, chapters = make_book(root, prose)
    failures, _ = check.check_comparisons(root, chapter, chapters)
    return failures


def line_of(root, text: str) -> int:
    lines = (root / "chapters" / "ch.md").read_text().splitlines()
    return next(i for i, line in enumerate(lines, start=1) if text in line)


def test_a_confounded_comparison_is_refused_in_one_line_naming_runs_and_flags(
    tmp_path,
):
    failures = refusals(tmp_path, "K = 1: {result}`k1/episodes:paired(default)`.\n")
    assert len(failures) == 1 and "\n" not in failures[0]
    line = line_of(tmp_path, "paired(default)")
    assert failures[0].startswith(f"chapters/ch.md:{line}: k1/episodes:paired(default)")
    assert "k1 (train.py --seed 0 --chunk_size 1 --loss mse)" in failures[0]
    assert "default (train.py --seed 0)" in failures[0]
    assert "chunk_size (1 vs 4 (default)), loss (mse vs l1 (default))" in failures[0]
    assert "fix: paired(default; differs: chunk_size loss)" in failures[0]


def test_the_same_comparison_with_its_confounds_declared_passes(tmp_path):
    prose = "K = 1: {result}`k1/episodes:paired(default; differs: chunk_size loss)`.\n"
    assert refusals(tmp_path, prose) == []
    # one of the two is not enough
    only = refusals(tmp_path, prose.replace("chunk_size loss", "loss"))
    assert len(only) == 1 and "chunk_size (1 vs 4 (default))" in only[0]
    assert "loss (" not in only[0].partition("which it does not declare")[0]


def test_a_declared_factor_the_runs_do_not_differ_in_is_refused(tmp_path):
    failures = refusals(
        tmp_path, "{result}`mse/episodes:paired(default; differs: loss lr)`\n"
    )
    assert len(failures) == 1
    assert "it declares lr, which mse (train.py --seed 0 --loss mse)" in failures[0]
    nothing = refusals(tmp_path, "{result}`four/episodes:paired(default; differs: lr)`")
    assert len(nothing) == 1 and "(they differ in nothing)" in nothing[0]
    assert "fix: remove the declaration" in nothing[0]


@pytest.mark.parametrize(
    "role, problem",
    [
        ("nope/episodes:paired(default)", "'nope' is not a run ch declares"),
        ("k1/episodes:paired(nope; differs: loss)", "'nope' is not a run ch declares"),
        ("k1/episodes:paired(gone/base)", "no chapter has slug 'gone'"),
        ("k1/episodes:paired(other/nope)", "'nope' is not a run other declares"),
    ],
)
def test_a_comparison_naming_a_run_no_chapter_declares_is_refused(
    tmp_path, role, problem
):
    failures = refusals(tmp_path, f"{{result}}`{role}`\n")
    assert len(failures) == 1 and problem in failures[0]


def test_flags_compare_against_the_scripts_argparse_defaults(tmp_path):
    # --chunk_size 4 and --lr 0.001 are the defaults (4 and 1e-3): nothing differs
    assert refusals(tmp_path, "{result}`four/episodes:paired(default)`\n") == []
    for run, shown in [
        ("no-rerun", "rerun (False vs True (default))"),
        ("also", "also (1 2 vs none (default))"),
        # detect_device() is not a literal: given on one side only, it counts
        ("cpu", "device (cpu vs its default (not read))"),
    ]:
        failures = refusals(tmp_path, f"{{result}}`{run}/episodes:paired(default)`\n")
        assert len(failures) == 1 and shown in failures[0], run
    assert comparisons.given_flags("--lr=2e-3 --smoke", {}) == {
        "lr": 0.002,
        "smoke": True,
    }


def test_two_seeds_of_one_configuration_differ_in_seed(tmp_path):
    failures = refusals(tmp_path, "{result}`default/episodes:paired(seed-1)`\n")
    assert len(failures) == 1 and "seed (0 vs 1)" in failures[0]
    prose = "{result}`default/episodes:paired(seed-1; differs: seed)`\n"
    assert refusals(tmp_path, prose) == []


def test_seed_groups_pair_the_ith_runs_and_their_seeds_must_match(tmp_path):
    arms = "default+seed-1+seed-2/episodes:paired(mse+mse-seed-1+mse-seed-2{})"
    declared = "{result}`" + arms.format("; differs: loss") + "`\n"
    assert refusals(tmp_path, declared) == []
    undeclared = refusals(tmp_path, "{result}`" + arms.format("") + "`\n")
    assert len(undeclared) == 1 and "loss (l1 (default) vs mse)" in undeclared[0]
    # B's runs in another order: pair 0 now differs in --seed too
    swapped = declared.replace("mse+mse-seed-1", "mse-seed-1+mse")
    failures = refusals(tmp_path, swapped)
    assert len(failures) == 1
    assert (
        "differ in different factors" in failures[0] and "seed (0 vs 1)" in failures[0]
    )
    # an arm that is not one configuration over seeds
    mixed = declared.replace(
        "mse+mse-seed-1+mse-seed-2", "mse+mse-seed-1+mse-k1-seed-2"
    )
    failures = refusals(tmp_path, mixed)
    assert len(failures) == 1
    assert "mse-k1-seed-2 and mse must differ in --seed alone" in failures[0]


def test_different_scripts_are_different_methods(tmp_path):
    failures = refusals(tmp_path, "{result}`mse/episodes:paired(other/base)`\n")
    assert len(failures) == 1 and "script (train.py vs other.py)" in failures[0]
    # chunk_size's defaults differ (4 and 8), but it is written in neither command
    assert "chunk_size" not in failures[0]
    prose = "{result}`mse/episodes:paired(other/base; differs: script)`\n"
    assert refusals(tmp_path, prose) == []
    # a flag written in both commands still counts
    failures = refusals(
        tmp_path, "{result}`k1/episodes:paired(other/base; differs: script)`\n"
    )
    assert len(failures) == 0
    failures = refusals(
        tmp_path, "{result}`seed-1/episodes:paired(other/base; differs: script)`\n"
    )
    assert len(failures) == 1 and "seed (1 vs 0)" in failures[0]


def test_two_evaluations_of_one_run_differ_in_evaluation(tmp_path):
    failures = refusals(tmp_path, "{result}`default@n1/episodes:paired(default)`\n")
    assert len(failures) == 1
    assert "evaluation (@n1 vs the run's own)" in failures[0]
    prose = "{result}`default@n1/episodes:paired(default; differs: evaluation)`\n"
    assert refusals(tmp_path, prose) == []


CLAIM = """:::{{claim}}
:holds: paired_low({{k1/episodes}}, {{default/episodes}}) > 0 and mcnemar_p({{k1/episodes}}, {{default/episodes}}) < 0.01 and paired_low({{default/shoved.episodes}}, {{default/episodes}}) > 0
{differs}K = 1 is better.
:::
"""


def test_a_claim_declares_each_pair_it_compares(tmp_path):
    failures = refusals(tmp_path, CLAIM.format(differs=""))
    # one line for the pair, however many functions read it; two keys of one run
    # differ in nothing
    assert len(failures) == 1
    assert failures[0].startswith("chapters/ch.md:")
    assert "claim: k1 vs default: k1 (train.py --seed 0 --chunk_size 1" in failures[0]
    assert "fix: :differs: k1 vs default: chunk_size loss" in failures[0]
    declared = ":differs: default vs k1: loss chunk_size\n"  # either order
    assert refusals(tmp_path, CLAIM.format(differs=declared)) == []
    for differs, problem in [
        (declared + "", None),
        (":differs: k1 vs default: loss\n", "chunk_size (1 vs 4 (default))"),
        (
            ":differs: k1 vs default: chunk_size loss; mse vs default: loss\n",
            "declares mse vs default, which its condition does not compare",
        ),
    ]:
        failures = refusals(tmp_path, CLAIM.format(differs=differs))
        if problem is None:
            assert failures == []
        else:
            assert len(failures) == 1 and problem in failures[0], differs
    # an entry that does not read, and so the pair it meant is undeclared
    failures = refusals(tmp_path, CLAIM.format(differs=":differs: k1 default loss\n"))
    assert "entry 'k1 default loss' is not `A vs B: FACTOR ...`" in failures[0]
    assert len(failures) == 2 and "which it does not declare" in failures[1]


def test_the_page_shows_the_declared_factors_beside_the_number(tmp_path):
    for run, solved in {"k1": [1, 1, 0, 1], "default": [1, 0, 0, 1]}.items():
        folder = tmp_path / "results" / "ch" / run
        folder.mkdir(parents=True)
        episodes = [{"seed": i, "success": bool(s)} for i, s in enumerate(solved)]
        (folder / "metrics.json").write_text(json.dumps({"episodes": episodes}))
    bare, _ = results.resolve(tmp_path, "ch", "k1/episodes:paired(default)")
    text, _ = results.resolve(
        tmp_path, "ch", "k1/episodes:paired(default; differs: chunk_size, loss)"
    )
    assert bare.endswith(")") and text == bare[:-1] + "; differs: chunk_size, loss)"
    ref = results.Ref.parse("k1/episodes:paired(default; differs: loss)")
    assert (ref.run, ref.key, ref.fmt) == ("k1", "episodes", "paired(default)")


def test_a_run_compared_with_its_own_episodes_is_noted_another_key_is_not(tmp_path):
    chapter, chapters = make_book(
        tmp_path,
        "{result}`default/episodes:paired(default)`\n\n"
        "{result}`default/shoved.episodes:paired(default)`\n",
    )
    failures, notes = check.check_comparisons(tmp_path, chapter, chapters)
    # the second is shoved minus as is: two keys of one run, nothing to declare
    assert failures == [] and len(notes) == 1 and "with the same key" in notes[0]
    assert "default/episodes:paired(default)" in notes[0]


def test_check_refuses_a_confounded_comparison(repo):
    chapter = repo / "chapters" / "demo.md"
    text = chapter.read_text().replace(
        '    default: {script: hello.py, flags: "--seed 0"}\n',
        '    default: {script: hello.py, flags: "--seed 0"}\n'
        '    seed-1: {script: hello.py, flags: "--seed 1"}\n',
    )
    chapter.write_text(text + "\nSeeds: {result}`default/episodes:paired(seed-1)`.\n")
    failures, _ = check.check(repo)
    line = len(text.splitlines()) + 2
    assert [f for f in failures if "differ in seed" in f] == [
        f"chapters/demo.md:{line}: default/episodes:paired(seed-1): default (hello.py"
        " --seed 0) vs seed-1 (hello.py --seed 1) differ in seed (0 vs 1), which it"
        " does not declare; fix: paired(seed-1; differs: seed), or compare runs that"
        " differ in the one factor the sentence names"
    ]
