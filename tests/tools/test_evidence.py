"""Evidence on the page: claim blocks, Wilson intervals, other result sets, and plots.

Run against the real chapter and its committed results, and against a copy of the
fixture repo built with jupyter-book for the page side.
"""

import pytest
from helpers import REPO_ROOT, build, make_site, metrics

from tools import check, directives, plots, provenance, results
from tools.chapter import parse_chapter
from tools.claims import references
from tools.rates import wilson_interval

CHAPTER = REPO_ROOT / "chapters" / "phase1_imitation" / "ch1.1_bc.md"
RUNS = REPO_ROOT / "results" / "ch1.1-bc"


def test_a_falsified_claim_fails_the_check_naming_its_sentence_and_values(tmp_path):
    chapter = parse_chapter(CHAPTER, REPO_ROOT)
    line, condition, sentence = next(
        directives.claims("".join(chapter.lines), chapter.rel)
    )
    flipped = condition.replace(">", "<=", 1)
    assert flipped != condition
    chapter.lines = [text.replace(condition, flipped) for text in chapter.lines]
    failures = check.check_claims(REPO_ROOT, chapter)
    assert len(failures) == 1
    assert failures[0].startswith(
        f"{chapter.rel}:{line}: claim does not hold: {sentence!r}"
    )
    # the values it read
    assert all(f"{ref} = " in failures[0] for ref in references(condition))


def test_a_claim_reading_a_missing_key_fails_the_check(tmp_path):
    chapter = parse_chapter(CHAPTER, REPO_ROOT)
    _, condition, _ = next(directives.claims("".join(chapter.lines), chapter.rel))
    chapter.lines = [
        text.replace(condition, "{default/no_such_key} > 0") for text in chapter.lines
    ]
    [failure] = check.check_claims(REPO_ROOT, chapter)
    assert "no key 'no_such_key'" in failure


def test_a_wilson_format_renders_the_count_the_rate_and_its_interval():
    m = metrics(RUNS / "break-full")
    low, high = wilson_interval(m["successes"], m["eval_episodes"])
    text, stale = results.resolve(
        REPO_ROOT, "ch1.1-bc", "break-full/successes:wilson(eval_episodes)"
    )
    assert (
        text == f"{m['successes']}/{m['eval_episodes']} ="
        f" {m['successes'] / m['eval_episodes']:.0%} (95% CI {low:.0%}–{high:.0%})"
    )
    assert stale == provenance.stale(REPO_ROOT, "ch1.1-bc", "break-full")


@pytest.mark.parametrize(
    "ref, message",
    [
        ("break-full/success_rate:wilson(eval_episodes)", "whole counts"),
        ("break-full/successes:wilson(no_such_key)", "no key 'no_such_key'"),
    ],
)
def test_a_wilson_format_on_a_non_count_or_missing_trials_is_refused(ref, message):
    with pytest.raises(results.MissingResult, match=message):
        results.resolve(REPO_ROOT, "ch1.1-bc", ref)


def test_a_reference_can_name_another_result_set_by_its_slug():
    own = results.resolve(REPO_ROOT, "ch1.1-bc", "default/successes")
    assert (
        results.resolve(REPO_ROOT, "some-other-chapter", "ch1.1-bc/default/successes")
        == own
    )
    with pytest.raises(results.MissingResult, match="results/no-such-slug/default"):
        results.resolve(REPO_ROOT, "ch1.1-bc", "no-such-slug/default/successes")


def test_a_plot_from_results_is_the_same_svg_as_drawing_the_data_directly():
    plan = directives.plot_plan(
        ["success-by-distance"],
        {"runs": "break-full break-narrow", "bins": "0 0.1 0.3", "alt": "a"},
    )
    svg, stale = plots.from_results(REPO_ROOT, "ch1.1-bc", plan)
    direct = plots.success_by_distance(
        [
            ("break-full", metrics(RUNS / "break-full")["episodes"]),
            ("break-narrow", metrics(RUNS / "break-narrow")["episodes"]),
        ],
        [0, 0.1, 0.3],
        stale=stale,
    )
    # the drawing, then its seal
    assert svg.startswith(direct) and plots.seal_of(svg) is not None
    assert svg[len(direct) :].startswith("<!-- z2r-plot inputs=")
    assert stale == any(
        provenance.stale(REPO_ROOT, "ch1.1-bc", r)
        for r in ("break-full", "break-narrow")
    )


@pytest.mark.parametrize(
    "arguments, options, message",
    [
        (["pie"], {"runs": "default", "alt": "a"}, "not one of"),
        (["loss-curves"], {"alt": "a"}, "give `:runs:`"),
        (["loss-curves"], {"runs": "a"}, "give `:alt:`"),
        (
            ["loss-curves"],
            {"runs": "a b", "labels": "only one", "alt": "a"},
            "2 series but 1",
        ),
        (
            ["success-by-distance"],
            {"runs": "a", "bins": "0 0.3 0.1", "alt": "a"},
            "increasing",
        ),
        (
            ["success-by-distance"],
            {"runs": "a", "bins": "0 nan 0.3", "alt": "a"},
            "finite",
        ),
        (
            ["success-by-distance"],
            {"runs": "a", "bins": "0 0.1 0.1", "alt": "a"},
            "increasing",
        ),
        (["success-by-distance"], {"runs": "a", "bins": "0 inf", "alt": "a"}, "finite"),
        (
            ["success-by-distance"],
            {"runs": "a", "bins": "0.1", "alt": "a"},
            "two or more",
        ),
        (
            ["success-by-distance"],
            {"runs": "a", "bins": "0 x", "alt": "a"},
            "finite numbers",
        ),
    ],
)
def test_a_plot_directive_used_wrongly_is_refused(arguments, options, message):
    with pytest.raises(directives.DirectiveProblem, match=message):
        directives.plot_plan(arguments, options)


def test_on_the_page_a_claim_is_marked_checked_and_a_false_one_fails_the_build(
    tmp_path,
):
    root = make_site(tmp_path)
    chapter = root / "chapters" / "demo.md"
    text = chapter.read_text()
    claim = (
        ":::{claim}\n:holds: {default/success_rate} > 0.5\nThe demo run solves most"
        " starts.\n:::\n"
    )
    chapter.write_text(text + "\n" + claim)
    done = build(root)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    page = next((root / "_build" / "html").rglob("demo.html")).read_text()
    assert (
        "The demo run solves most starts." in page
        and "✓ checked against the committed runs" in page
    )
    chapter.write_text(text + "\n" + claim.replace("> 0.5", "> 0.9"))
    done = build(root)
    assert done.returncode != 0
    assert (
        "claim does not hold over the committed results: {default/success_rate} > 0.9"
        in done.stdout + done.stderr
    )


def test_a_summary_over_runs_is_the_mean_and_sample_sd_of_their_values():
    import statistics

    runs = ["break-full", "break-narrow"]
    rates = [
        metrics(RUNS / r)["successes"] / metrics(RUNS / r)["eval_episodes"]
        for r in runs
    ]
    text = results.across_runs(
        REPO_ROOT, "ch1.1-bc", runs, "successes:wilson(eval_episodes)"
    )
    assert (
        text == f"{statistics.mean(rates):.0%} ± {statistics.stdev(rates):.0%} (2 runs)"
    )
    losses = [metrics(RUNS / r)["final_val_loss"] for r in runs]
    assert (
        results.across_runs(REPO_ROOT, "ch1.1-bc", runs, "final_val_loss:.4f")
        == f"{statistics.mean(losses):.4f} ± {statistics.stdev(losses):.4f} (2 runs)"
    )


def test_a_summary_of_text_or_of_one_run_is_refused():
    with pytest.raises(results.MissingResult, match="only numbers"):
        results.across_runs(
            REPO_ROOT, "ch1.1-bc", ["break-full", "break-narrow"], "normalize"
        )
    with pytest.raises(results.MissingResult, match="at least two runs"):
        results.across_runs(REPO_ROOT, "ch1.1-bc", ["break-full"], "successes")


def test_a_reference_over_several_runs_renders_their_summary():
    runs = "break-full+break-narrow"
    text, stale = results.resolve(REPO_ROOT, "ch1.1-bc", f"{runs}/final_val_loss:.4f")
    assert text == results.across_runs(
        REPO_ROOT, "ch1.1-bc", runs.split("+"), "final_val_loss:.4f"
    )
    assert text.endswith("(2 runs)")


def test_a_plot_over_results_without_its_data_is_a_missing_result_not_a_traceback():
    no_curve = directives.plot_plan(
        ["loss-curves"], {"runs": "expert-eval", "alt": "a"}
    )
    with pytest.raises(results.MissingResult, match="no key 'loss_curve.train'"):
        plots.from_results(REPO_ROOT, "ch1.1-bc", no_curve)
    wrong_shape = directives.plot_plan(
        ["success-by-shove"],
        {"runs": "default", "series": "near_far.near", "x": "seed", "alt": "a"},
    )
    with pytest.raises(results.MissingResult, match="wrong shape"):
        plots.from_results(REPO_ROOT, "ch1.1-bc", wrong_shape)


def test_a_claim_inside_a_predict_reveal_is_found_by_the_checker():
    text = (
        "::::{predict}\n:answer: A\n- one\n- two\n+++\n:::{claim}\n:holds:"
        " {default/successes} > 0\nThe run solved some starts.\n:::\n::::\n"
    )
    assert [(c, s) for _, c, s in directives.claims(text, "page.md")] == [
        ("{default/successes} > 0", "The run solved some starts.")
    ]
