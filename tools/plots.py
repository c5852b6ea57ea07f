"""Plots drawn from results at build time: matplotlib, SVG text, the same bytes every
build.

Each function takes plain data (the book's `{plot}` directive reads it from results/)
and returns an SVG document as a string. Nothing here knows about Sphinx or files.
"""

import io
import json
import re
from pathlib import Path

from tools.fingerprint import bytes_fingerprint, semantic_fingerprint
from tools.rates import wilson_interval

COLORS = ["#0969da", "#cf222e", "#1a7f37", "#8250df"]
FIGSIZE = (4.8, 2.8)  # inches; matplotlib's 72 pt = 96 CSS px per inch
STYLE = {
    # 12 px at the SVG's own size, no text smaller. The page scales the figure to its
    # column (book/_static/zero2robot.css): a 390 px phone's 358 px shows it at 0.78, so
    # its smallest text at 9.3 px; a laptop's at up to 36rem (15 px text).
    "font.size": 9,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "svg.hashsalt": "zero2robot",  # fixed ids: the same data gives the same SVG
    "svg.fonttype": "none",  # text stays text: searchable, and small
}


def _figure(stale: bool):
    # loads only when a figure is drawn: the checker compares seals instead
    import matplotlib
    from matplotlib.figure import Figure

    with matplotlib.rc_context(STYLE):
        # 4.8 in = 461 px: narrow enough that a phone's column keeps text over 9 px
        figure = Figure(figsize=FIGSIZE, layout="constrained")
        axes = figure.add_subplot()
    if stale:
        figure.text(
            0.99,
            0.99,
            "stale: results older than the code",
            ha="right",
            va="top",
            color="#9a6700",
            fontsize=9,
        )
    return figure, axes


def _svg(figure) -> str:
    import matplotlib

    buffer = io.StringIO()
    with matplotlib.rc_context(STYLE):
        figure.savefig(buffer, format="svg", metadata={"Date": None, "Creator": None})
    return buffer.getvalue()


def loss_curves(
    series: list[tuple[str, list[float], list[float]]], stale: bool = False
) -> str:
    """Train (solid) and validation (dashed) loss by epoch, one colour per (label,
    train, val)."""
    figure, axes = _figure(stale)
    for color, (label, train, val) in zip(COLORS, series, strict=False):
        epochs = range(1, len(train) + 1)
        axes.plot(epochs, train, color=color, linewidth=1.2, label=f"{label}, train")
        axes.plot(
            epochs,
            val,
            color=color,
            linewidth=1.2,
            linestyle="--",
            label=f"{label}, val",
        )
    axes.set_yscale("log")
    axes.set_xlabel("epoch")
    axes.set_ylabel("MSE loss (log scale)")
    axes.legend(frameon=False, fontsize=9)
    return _svg(figure)


def success_by_distance(
    series: list[tuple[str, list[dict]]], bin_edges: list[float], stale: bool = False
) -> str:
    """Success rate per start-distance bin with 95 % Wilson intervals, one colour per
    series.

    Each series is (label, episodes), each episode a dict with `start_distance` and
    `success`.
    """
    figure, axes = _figure(stale)
    bins = list(zip(bin_edges[:-1], bin_edges[1:], strict=True))
    width = 0.8 / max(1, len(series))
    for i, (color, (label, episodes)) in enumerate(zip(COLORS, series, strict=False)):
        for b, (low, high) in enumerate(bins):
            outcomes = [
                e["success"] for e in episodes if low <= e["start_distance"] < high
            ]
            if not outcomes:
                continue
            rate = sum(outcomes) / len(outcomes)
            ci_low, ci_high = wilson_interval(sum(outcomes), len(outcomes))
            x = b - 0.4 + width * (i + 0.5)
            axes.bar(
                x,
                rate,
                width=width * 0.9,
                color=color,
                alpha=0.75,
                label=label if b == 0 else None,
            )
            axes.errorbar(
                x,
                rate,
                yerr=[[rate - ci_low], [ci_high - rate]],
                color="#24292f",
                capsize=2,
                linewidth=0.8,
            )
            axes.text(
                x,
                min(ci_high + 0.02, 0.95),
                str(len(outcomes)),
                ha="center",
                fontsize=9,
                color="#57606a",
            )
    axes.set_xticks(range(len(bins)), [f"{low:.2f}–{high:.2f}" for low, high in bins])
    axes.set_xlabel(  # two lines: one would overrun the 4.8 in figure
        "block's start distance from the target (m);\nthe number above a bar counts its"
        " episodes"
    )
    axes.set_ylabel("success rate")
    axes.set_ylim(0, 1)
    axes.legend(frameon=False, fontsize=9)
    return _svg(figure)


def success_by_shove(
    series: list[tuple[str, list[float], list[int], list[int]]], stale: bool = False
) -> str:
    """Success rate against shove size, with 95 % Wilson intervals.

    Each series is (label, deltas in metres, successes, episodes), one point per delta.
    """
    figure, axes = _figure(stale)
    for color, (label, deltas, successes, episodes) in zip(
        COLORS, series, strict=False
    ):
        rates = [k / n for k, n in zip(successes, episodes, strict=True)]
        bounds = [
            wilson_interval(k, n) for k, n in zip(successes, episodes, strict=True)
        ]
        lower = [r - low for r, (low, _) in zip(rates, bounds, strict=True)]
        upper = [high - r for r, (_, high) in zip(rates, bounds, strict=True)]
        _interval_line(axes, deltas, rates, lower, upper, color, label)
    axes.set_xlabel("shove at control step 25 (m)")
    axes.set_ylabel("success rate")
    axes.set_ylim(0, 1)
    axes.legend(frameon=False, fontsize=9)
    return _svg(figure)


def _interval_line(axes, x, y, below, above, color, label) -> None:
    """One series: points joined by a line, each with its interval (BELOW and ABOVE
    are distances from the point)."""
    axes.errorbar(
        x,
        y,
        yerr=[below, above],
        color=color,
        marker="o",
        markersize=3,
        capsize=2,
        linewidth=1.2,
        label=label,
    )


def learning_curve(
    series: list[tuple[str, list[tuple[float, float]]]],
    x_label: str,
    stale: bool = False,
) -> str:
    """Success rate against a training budget, one colour per series: each run a dot,
    each budget's mean over its runs (its training seeds) a line, with the 95 % t
    interval over those seeds (tools/paired.py, over seeds) where there are 3 or more.

    Each series is (label, [(budget, success rate) per run]).
    """
    from tools.paired import MIN_SEEDS, seed_interval

    figure, axes = _figure(stale)
    for color, (label, points) in zip(COLORS, series, strict=False):
        budgets = sorted({x for x, _ in points})
        means, lows, highs = [], [], []
        for budget in budgets:
            rates = [rate for x, rate in points if x == budget]
            if len(rates) >= MIN_SEEDS:
                mean, low, high = seed_interval(rates)
            else:
                mean = low = high = sum(rates) / len(rates)
            means.append(mean)
            lows.append(mean - low)
            highs.append(high - mean)
        axes.scatter(
            [x for x, _ in points],
            [rate for _, rate in points],
            s=9,
            color=color,
            alpha=0.45,
            linewidths=0,
        )
        _interval_line(axes, budgets, means, lows, highs, color, label)
    axes.set_xscale("log")
    ticks = sorted({x for _, points in series for x, _ in points})
    axes.set_xticks(ticks, [f"{x:g}" for x in ticks])
    axes.minorticks_off()
    axes.set_xlabel(x_label)
    axes.set_ylabel("success rate")
    axes.set_ylim(0, 1)
    axes.legend(frameon=False, fontsize=9)
    return _svg(figure)


def from_results(
    root, slug: str | None, plan, stale_cache: dict | None = None, draw: bool = True
) -> tuple[str, bool]:
    """(SVG, is any of its runs stale) for a `{plot}` directive's plan
    (directives.PlotPlan).

    The SVG ends with its seal (`seal_of` reads it back): the fingerprint of everything
    it is drawn from (kind, data, labels, bins, stale mark, this module's code,
    matplotlib's version) and of the drawn text itself. draw=False returns the inputs'
    fingerprint alone, without drawing: how the checker compares a committed figure with
    its data in milliseconds instead of laying out text with matplotlib.

    Raises results.MissingResult naming the first value that does not resolve or does
    not have the shape the plot needs.
    """
    from tools import results

    try:
        kind, series, extra, stale = _inputs(root, slug, plan, stale_cache)
        inputs = _inputs_fingerprint(kind, series, extra, stale)
        if not draw:
            return inputs, stale
        svg = DRAW[kind](series, *extra, stale=stale)
    except (KeyError, TypeError, ValueError) as error:
        raise results.MissingResult(
            f"{plan.kind} over {' '.join(plan.runs)}: results of the wrong shape "
            f"({type(error).__name__}: {error})"
        ) from None
    return (
        svg + SEAL.format(inputs=inputs, drawn=bytes_fingerprint(svg.encode())),
        stale,
    )


def inline(svg: str, alt: str) -> str:
    """The SVG as the page inlines it: no XML prolog or doctype, `alt` as its accessible
    name."""
    import html

    svg = svg[svg.index("<svg") :]
    return svg.replace(
        "<svg ", f'<svg role="img" aria-label="{html.escape(alt, quote=True)}" ', 1
    )


SEAL = "<!-- z2r-plot inputs={inputs} drawn={drawn} -->\n"
_SEAL = re.compile(
    r"<!-- z2r-plot inputs=(sha256:[0-9a-f]{64}) drawn=(sha256:[0-9a-f]{64}) -->\n$"
)
# An inline SVG as `inline` writes it, with the seal after it when it has one.
_SHOWN = re.compile(r'<svg role="img".*?</svg>\n?(?:<!-- z2r-plot [^>]*-->\n?)?', re.S)


def sealed_svgs(html: str) -> list[str]:
    """Every plot on a built page, in page order: each inline SVG that carries a seal
    (the playground's poster is an SVG but no plot)."""
    return [svg for svg in _SHOWN.findall(html) if "<!-- z2r-plot " in svg]


def seal_of(svg: str) -> str | None:
    """The inputs fingerprint of an SVG from_results drew, or None if it has no seal or
    its text was changed after drawing (its `drawn` fingerprint no longer matches)."""
    match = _SEAL.search(svg)
    if not match or bytes_fingerprint(svg[: match.start()].encode()) != match[2]:
        return None
    return match[1]


def _inputs_fingerprint(kind: str, series, extra, stale: bool) -> str:
    # no matplotlib import: its version is metadata
    from importlib.metadata import version

    code = semantic_fingerprint(Path(__file__).read_text(encoding="utf-8"))
    data = [kind, series, extra, stale, code, version("matplotlib")]
    return bytes_fingerprint(json.dumps(data, sort_keys=True, allow_nan=True).encode())


def _inputs(root, slug: str | None, plan, stale_cache: dict | None):
    """(kind, series, extra arguments, stale): what the figure is drawn from."""
    from tools import provenance, results

    def get(run: str, key: str):
        return results.lookup(root, slug, results.Ref.parse(f"{run}/{key}"))

    # a run may be SLUG/RUN
    refs = [results.Ref.parse(f"{run}/metrics") for run in plan.runs]
    stale = any(
        [provenance.stale(root, ref.slug or slug, ref.run, stale_cache) for ref in refs]
    )
    pairs = list(zip(plan.labels, plan.runs, strict=False))
    if plan.kind == "loss-curves":
        series = [
            (label, get(run, "loss_curve.train"), get(run, "loss_curve.val"))
            for label, run in pairs
        ]
        return plan.kind, series, (), stale
    if plan.kind == "success-by-distance":
        series = [(label, get(run, "episodes")) for label, run in pairs]
        return plan.kind, series, (plan.bins,), stale
    if plan.kind == "learning-curve":
        x_key = plan.options.get("x") or "epochs"
        series = [
            (
                label,
                [
                    (get(run, x_key), get(run, "successes") / get(run, "eval_episodes"))
                    for run in group
                ],
            )
            for label, group in zip(plan.labels, plan.groups, strict=True)
        ]
        x_label = plan.options.get("xlabel") or x_key
        return plan.kind, series, (x_label,), stale
    run = plan.runs[0]  # success-by-shove: one run, one series per key under it
    deltas = get(run, plan.options.get("x") or "deltas")
    trials = get(run, plan.options.get("trials") or "eval_episodes")
    series = [
        (label, deltas, get(run, f"{key}.successes"), [trials] * len(deltas))
        for label, key in zip(plan.labels, plan.options["series"].split(), strict=True)
    ]
    return plan.kind, series, (), stale


DRAW = {
    "loss-curves": loss_curves,
    "success-by-distance": success_by_distance,
    "success-by-shove": success_by_shove,
    "learning-curve": learning_curve,
}


SVG_IMAGE = re.compile(r"data:image/svg\+xml;base64,([A-Za-z0-9+/=]+)")


def unsealed(text: str) -> str:
    """A notebook's text with every plot image whose seal holds (plots.seal_of) replaced
    by that seal, as plan(draw=False) writes it: the figure is then compared by what it
    was drawn from. Any other image (one edited after drawing, or a bare seal) is
    marked, so it never equals a planned one.
    """
    import base64

    def replace(match):
        try:
            svg = base64.b64decode(match[1], validate=True).decode("utf-8")
        except ValueError:  # binascii.Error and UnicodeDecodeError are ValueErrors
            svg = ""
        seal = seal_of(svg)
        if seal is None:
            return match[0] + "#not-a-drawn-plot"
        return "data:image/svg+xml;base64," + base64.b64encode(seal.encode()).decode()

    return SVG_IMAGE.sub(replace, text)
