"""Reading committed run results: values, claims, wall-clock rows.

Layout: results/<slug>/<run>/metrics.json (tools/provenance.py's run_folder), and
results/wallclock.csv. Whether a value's run is stale is tools/provenance.py's `stale`.
"""

import functools
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

from tools import consistency, provenance
from tools.errors import UserError, read_text
from tools.provenance import run_folder
from tools.rates import wilson_interval
from tools.wallclock import (  # noqa: F401  (re-exported: results.read_wallclock)
    WALLCLOCK_COLUMNS,
    read_wallclock,
    wallclock_entry,
)

# [SLUG/]RUN/KEY[:FORMAT]: SLUG names another chapter's (or result set's)
# results/<slug>/. RUN may be RUN+RUN+...: the value is then `mean ± sd (n runs)` over
# those runs. RUN@NAME is another evaluation of RUN's network, kept in its metrics.json
# under also.NAME (chunking.py --also_n_action_steps): its KEY is read there, its
# provenance is RUN's.
REF = re.compile(
    r"^(?:(?P<slug>[A-Za-z0-9_.\-]+)/)?(?P<run>[A-Za-z0-9_.\-+@]+)/(?P<key>[A-Za-z0-9_.\-]+)"
    r"(?::(?P<fmt>[^:]*))?$"
)
# FORMAT `wilson(N_KEY)`: the value is a success count out of the run's N_KEY
# independent trials.
WILSON = re.compile(r"^wilson\((?P<trials>[A-Za-z0-9_.\-]+)\)$")
# FORMAT `paired([SLUG/]OTHER)` on a key of episodes: those against OTHER's `episodes`.
PAIRED = re.compile(
    r"^paired\((?:(?P<slug>[A-Za-z0-9_.\-]+)/)?(?P<run>[A-Za-z0-9_.\-@]+)\)$"
)
# FORMAT `paired(OTHER+OTHER+...)` on a RUN+RUN+... `episodes` key: two arms over
# training seeds, the i-th run of each sharing a --seed (tools/paired.py, over seeds).
SEEDS_PAIRED = re.compile(
    r"^paired\((?:(?P<slug>[A-Za-z0-9_.\-]+)/)?"
    r"(?P<runs>[A-Za-z0-9_.\-@]+(?:\+[A-Za-z0-9_.\-@]+)+)\)$"
)
ALSO = "also"  # the metrics.json key that holds a run's other evaluations (RUN@NAME)


class MissingResult(Exception):
    """A reference that does not resolve; the message says what is missing and how to
    fix it."""


@dataclass
class Ref:
    run: str
    key: str
    fmt: str | None
    slug: str | None = None  # None: the chapter's own results
    evaluation: str | None = None  # RUN@NAME: the key is read under also.NAME

    @classmethod
    def parse(cls, text: str) -> "Ref":
        from tools import comparisons  # a paired(...)'s `; differs: ...` is its own

        match = REF.match(comparisons.bare(text.strip()))
        if not match:
            raise MissingResult(
                f"bad result reference {text!r}: expected [SLUG/]RUN/KEY[:FORMAT]"
            )
        return cls.of(match["run"], match["key"], match["fmt"] or None, match["slug"])

    @classmethod
    def of(cls, run: str, key: str, fmt=None, slug=None) -> "Ref":
        """A reference to KEY of RUN, where RUN may be RUN@NAME (see REF)."""
        if "@" in run and "+" not in run:
            run, evaluation = run.split("@", 1)
            if not run or not evaluation or "@" in evaluation:
                raise MissingResult(f"bad run {run}@{evaluation}: expected RUN@NAME")
            return cls(run, key, fmt, slug, evaluation)
        return cls(run, key, fmt, slug)

    @property
    def path(self) -> str:
        """The key's dotted path inside metrics.json."""
        return f"{ALSO}.{self.evaluation}.{self.key}" if self.evaluation else self.key


# KEY `provenance.FIELD`: a number of the run's provenance.json (wall_time_s: its cost)
PROVENANCE = "provenance."
# KEY `timing.PATH`: a number of the run's timing.json, times its program measured on
# the machine it ran on, kept beside metrics.json (which stays identical from rerun to
# rerun) as a declared `keep:` file, so provenance binds it as it binds metrics.json
TIMING = "timing."


def lookup(root: Path, slug: str | None, ref: Ref):
    if ref.key.startswith(PROVENANCE) and not ref.evaluation and (ref.slug or slug):
        return _provenance_value(root, ref.slug or slug, ref)
    if ref.key.startswith(TIMING) and not ref.evaluation and (ref.slug or slug):
        rel = f"{run_folder(ref.slug or slug, ref.run)}/timing.json"
        if not (root / rel).is_file():
            raise MissingResult(
                f"{rel} is missing (fix: keep it in the run's `keep:` list, then make "
                "results)"
            )
        try:
            value = json.loads(read_text(root / rel, rel))
        except (UserError, ValueError) as error:
            raise MissingResult(f"{rel}: {error}; fix: make results") from None
        return _walk(value, ref.key[len(TIMING) :], rel)
    rel, value = document(root, ref.slug or slug, ref.run)
    return _walk(value, ref.path, rel)


def _walk(value, path: str, rel: str):
    """The number at dotted PATH in a parsed JSON file REL. A key may hold dots itself
    (timing.json's `s10.n4`): the longest key that matches is taken first."""
    parts = path.split(".")
    while parts:
        if (
            isinstance(value, list)
            and parts[0].isdigit()
            and int(parts[0]) < len(value)
        ):
            value, parts = value[int(parts[0])], parts[1:]  # a list entry by its index
            continue
        taken = next(
            (
                n
                for n in range(len(parts), 0, -1)
                if isinstance(value, dict) and ".".join(parts[:n]) in value
            ),
            None,
        )
        if taken is None:
            raise MissingResult(
                f"{rel} has no key {path!r} (fix: correct the key, or make results)"
            )
        value, parts = value[".".join(parts[:taken])], parts[taken:]
    # tools results refuses these
    problem = consistency.number_problem(value)
    if problem:
        raise MissingResult(f"{rel}: {path} is {problem}; fix: make results")
    return value


def _provenance_value(root: Path, slug: str, ref: Ref):
    """A finite number from RUN's provenance.json (see PROVENANCE)."""
    rel, field = run_folder(slug, ref.run), ref.key[len(PROVENANCE) :]
    try:
        value = provenance.read_provenance(root / rel, rel).get(field)
    except UserError as error:
        raise MissingResult(str(error)) from None
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
    ):
        raise MissingResult(f"{rel}/provenance.json has no number {field!r}")
    return value


def document(root: Path, slug: str | None, run: str) -> tuple[str, object]:
    """(repo path, parsed content) of RUN's metrics.json; raises MissingResult."""
    rel, text = document_text(root, slug, run)
    try:
        return rel, _parsed(text)
    except json.JSONDecodeError as error:
        raise MissingResult(
            f"{rel}:{error.lineno}: not valid JSON ({error.msg}); fix: make results"
        ) from None
    except ValueError as error:  # an integer of more than 4300 digits
        raise MissingResult(
            f"{rel}: not readable ({error}); fix: make results"
        ) from None


def document_text(root: Path, slug: str | None, run: str) -> tuple[str, str]:
    """(repo path, text) of RUN's metrics.json; raises MissingResult."""
    if not slug:
        raise MissingResult(
            "the chapter declares no zero2robot.slug, so it has no results/"
        )
    rel = f"{run_folder(slug, run)}/metrics.json"
    path = root / rel
    if not path.is_file():
        raise MissingResult(f"{rel} does not exist (fix: make results)")
    try:
        return rel, read_text(path, rel)
    except UserError as error:
        raise MissingResult(str(error)) from None


def claim_kinds(
    root: Path, slug: str | None, values: dict
) -> tuple[dict[str, str], tuple]:
    """(each reference's kind, the claims.Tie the references of one condition make):
    what depends_on may try for them, as the metrics they come from allow."""
    from tools import claims

    ids, kinds = {}, {}
    for ref_text, value in values.items():
        ref = Ref.parse(ref_text)
        ids[ref.slug or slug, ref.run, ref.path] = ref_text
        kinds[ref_text] = consistency.kind(ref.path, value)
    ties, seen = [], set()
    for ref_slug, run, path in list(ids):
        parent, _, last = path.rpartition(".")
        if last not in ("successes", "success_rate") or (ref_slug, run, parent) in seen:
            continue
        seen.add((ref_slug, run, parent))
        chain = _chain(document(root, ref_slug, run)[1], parent)
        if chain is None:
            continue
        successes = ids.get((ref_slug, run, consistency.join(parent, "successes")))
        trials = ids.get((ref_slug, run, consistency.trials_of(chain)[0]))
        if successes and trials:
            rate = ids.get((ref_slug, run, consistency.join(parent, "success_rate")))
            ties.append(claims.Tie(successes, trials, rate))
    return kinds, tuple(ties)


def _chain(document, key: str) -> list[tuple[str, dict]] | None:
    """The mappings from the document down to the one at dotted KEY, as (key, mapping);
    None if one of them is no mapping."""
    if not isinstance(document, dict):
        return None
    chain, here = [("", document)], ""
    for part in key.split(".") if key else []:
        value = chain[-1][1].get(part)
        if not isinstance(value, dict):
            return None
        here = consistency.join(here, part)
        chain.append((here, value))
    return chain


@functools.lru_cache(maxsize=256)  # the book's runs, with room to grow
def _parsed(text: str):
    """metrics.json parsed once per content (a page reads one run's file for every value
    it shows); keyed by the text itself, so it cannot go stale. Callers only read it."""
    return json.loads(text)


def _stale(root: Path, slug: str | None, run: str, cache: dict | None) -> bool:
    """provenance.stale for RUN, or for RUN@NAME: another evaluation of RUN's network,
    whose provenance is RUN's."""
    return provenance.stale(root, slug, run.split("@", 1)[0], cache)


def resolve(
    root: Path, slug: str | None, ref_text: str, stale_cache: dict | None = None
) -> tuple[str, bool]:
    """(rendered value, whether its run is stale) for a RUN/KEY[:FORMAT] reference;
    raises MissingResult.

    The one way the book extension, the notebooks and the checker turn a reference into
    text. stale_cache (optional, {(slug, run): bool}) saves re-hashing a run's code for
    each of its values.
    """
    ref = Ref.parse(ref_text)
    wilson = WILSON.match(ref.fmt or "")
    over_seeds = SEEDS_PAIRED.match(ref.fmt or "")
    if "+" in ref.run and over_seeds:  # two arms over training seeds, seed by seed
        from tools import comparisons, paired

        arms = [ref.run.split("+"), over_seeds["runs"].split("+")]
        slugs = [ref.slug, over_seeds["slug"] or ref.slug]
        keys = [ref.key, "episodes"]  # each OTHER is paired through its own episodes
        try:
            text = paired.render_seeds(
                *(
                    [lookup(root, slug, Ref.of(run, key, None, s)) for run in runs]
                    for runs, s, key in zip(arms, slugs, keys, strict=True)
                )
            )
        except paired.PairingError as error:
            raise MissingResult(f"{ref_text}: {error}") from None
        text = comparisons.noted(ref_text, text)
        return text, any(
            [
                _stale(root, s or slug, run, stale_cache)
                for runs, s in zip(arms, slugs, strict=True)
                for run in runs
            ]
        )
    if "+" in ref.run:  # a summary over runs
        runs = ref.run.split("+")
        text = across_runs(
            root,
            slug,
            [f"{ref.slug}/{r}" if ref.slug else r for r in runs],
            f"{ref.key}:{ref.fmt}" if ref.fmt else ref.key,
        )
        return text, any(
            [_stale(root, ref.slug or slug, run, stale_cache) for run in runs]
        )
    paired_with = PAIRED.match(ref.fmt or "")
    if paired_with:
        from tools import comparisons, paired

        other = Ref.of(
            paired_with["run"], "episodes", None, paired_with["slug"] or ref.slug
        )
        try:
            text = paired.render(lookup(root, slug, ref), lookup(root, slug, other))
        except paired.PairingError as error:
            raise MissingResult(f"{ref_text}: {error}") from None
        text = comparisons.noted(ref_text, text)
        stale = provenance.stale(root, other.slug or slug, other.run, stale_cache)
        return text, stale or provenance.stale(
            root, ref.slug or slug, ref.run, stale_cache
        )
    if wilson:
        trials = lookup(root, slug, Ref(ref.run, wilson["trials"], None, ref.slug))
        text = render_interval(lookup(root, slug, ref), trials, ref_text)
    else:
        text = render(lookup(root, slug, ref), ref.fmt)
    return text, provenance.stale(root, ref.slug or slug, ref.run, stale_cache)


def render_interval(successes, trials, ref_text: str) -> str:
    """`31/50 = 62% (95% CI 48–74%)`: a success count with its Wilson score interval."""
    if not all(
        isinstance(v, int) and not isinstance(v, bool) for v in (successes, trials)
    ):
        raise MissingResult(
            f"{ref_text}: wilson(...) needs whole counts, got {successes!r} of"
            f" {trials!r}"
        )
    try:
        low, high = wilson_interval(successes, trials)
    except ValueError as error:
        raise MissingResult(f"{ref_text}: {error}") from None
    return (
        f"{successes}/{trials} = {successes / trials:.0%} (95% CI {low:.0%}–{high:.0%})"
    )


# A format spec's width and precision (Python's mini-language), bounded:
# `>99999999999999` would exhaust memory and `.999999999f` take minutes; no page needs
# more than these.
SPEC = re.compile(
    r"^(?:.?[<>=^])?[-+ ]?z?#?0?(?P<width>\d*)[,_]?(?:\.(?P<precision>\d+))?[a-zA-Z%]?$"
)
MAX_WIDTH, MAX_PRECISION = 100, 30


def render(value, fmt: str | None) -> str:
    if fmt:
        spec = SPEC.match(fmt)
        if spec and (
            int(spec["width"] or 0) > MAX_WIDTH
            or int(spec["precision"] or 0) > MAX_PRECISION
        ):
            raise MissingResult(
                f"format {fmt!r}: width and precision are at most {MAX_WIDTH} and"
                f" {MAX_PRECISION}"
            )
        try:
            return format(value, fmt)
        except (ValueError, TypeError, OverflowError) as error:
            raise MissingResult(
                f"cannot format {value!r} with {fmt!r}: {error}"
            ) from None
    return str(value)


def claim_holds(
    root: Path, slug: str | None, condition: str, stale_cache: dict | None = None
) -> tuple[bool, dict, bool]:
    """(does a claim's condition hold, the values it read, is any of their runs stale).

    Raises MissingResult for a reference that does not resolve, claims.ClaimError for a
    condition outside the claim language. With a stale_cache (one check's), each
    condition is judged once: the page, the notebook and the claim check all ask.
    """
    memo = ("claim", slug, condition)
    if stale_cache is not None and memo in stale_cache:
        outcome = stale_cache[memo]
        if isinstance(outcome, Exception):
            raise outcome
    else:
        try:
            outcome = _judged(root, slug, condition)
        except (MissingResult, ValueError) as error:  # ClaimError is a ValueError
            if stale_cache is not None:
                stale_cache[memo] = error
            raise
        if stale_cache is not None:
            stale_cache[memo] = outcome
    holds, values = outcome
    # asked every time, not remembered: a caller may mark a run stale in between
    stale = any(
        _stale(root, Ref.parse(ref_text).slug or slug, run, stale_cache)
        for ref_text in values
        for run in Ref.parse(ref_text).run.split("+")
    )
    return holds, values, stale


def _judged(root: Path, slug: str | None, condition: str) -> tuple:
    """(does CONDITION hold, the values it read), refusing one that cannot fail."""
    from tools import claims

    def value(ref_text: str):
        ref = Ref.parse(ref_text)
        runs = ref.run.split("+")  # RUN+RUN+...: the list of their values, in order
        if len(runs) == 1:
            return lookup(root, slug, ref)
        return [
            lookup(root, slug, Ref.of(run, ref.key, None, ref.slug)) for run in runs
        ]

    holds, values = claims.evaluate(condition, value)
    if not values:
        raise claims.ClaimError(
            f"condition {condition!r} reads no result ({{RUN/KEY}}), so it cannot fail"
        )
    kinds, ties = claim_kinds(root, slug, values)
    if not claims.depends_on(condition, values, kinds, ties):
        raise claims.ClaimError(
            f"condition {condition!r} cannot fail: no other possible value of any"
            " result it reads changes its outcome (a count is a whole number >= 0, a"
            " rate lies in [0, 1] and moves with its counts; tools/README.md, claims)"
        )
    return holds, values


def across_runs(root: Path, slug: str | None, runs: list[str], key_fmt: str) -> str:
    """A results-table summary cell: `mean ± sd (n runs)` of one row over its runs.

    A `wilson(N)` row summarizes the rates; a row of numbers uses the row's own format.
    Only for rows of numbers: anything else is a MissingResult.
    """
    import statistics

    ref = Ref.parse(f"{runs[0]}/{key_fmt}")
    wilson = WILSON.match(ref.fmt or "")
    values = []
    for run in runs:
        run_ref = Ref.parse(f"{run}/{key_fmt}")
        value = lookup(root, slug, run_ref)
        if wilson:
            value = value / lookup(
                root, slug, Ref(run_ref.run, wilson["trials"], None, run_ref.slug)
            )
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise MissingResult(
                f"{run}/{ref.key} is {value!r}: only numbers have a mean"
            )
        values.append(value)
    if len(values) < 2:
        raise MissingResult("a summary over runs needs at least two runs")
    fmt = ".0%" if wilson else ref.fmt
    mean, spread = statistics.mean(values), statistics.stdev(values)
    return f"{render(mean, fmt)} ± {render(spread, fmt)} ({len(values)} runs)"
