"""Reading committed run results: values, provenance freshness, wall-clock rows.

Layout: results/<slug>/<run>/metrics.json and provenance.json; results/wallclock.csv.
provenance.json's "code" maps each repo-relative file that produced the run (the tangled
script and every curriculum/common module it imported) to semantic_fingerprint(file).
"""

import csv
import functools
import io
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

from tools.claims import wilson_interval
from tools.errors import UserError, read_text
from tools.fingerprint import artifact_fingerprint, file_fingerprint, semantic_fingerprint

# [SLUG/]RUN/KEY[:FORMAT]: SLUG names another chapter's (or result set's) results/<slug>/.
# RUN may be RUN+RUN+...: the value is then `mean ± sd (n runs)` over those runs.
REF = re.compile(
    r"^(?:(?P<slug>[A-Za-z0-9_.\-]+)/)?(?P<run>[A-Za-z0-9_.\-+]+)/(?P<key>[A-Za-z0-9_.\-]+)"
    r"(?::(?P<fmt>[^:]*))?$"
)
# FORMAT `wilson(N_KEY)`: the value is a success count out of the run's N_KEY independent trials.
WILSON = re.compile(r"^wilson\((?P<trials>[A-Za-z0-9_.\-]+)\)$")
# FORMAT `paired([SLUG/]OTHER)` on an `episodes` key: this run against OTHER, start by start.
PAIRED = re.compile(r"^paired\((?:(?P<slug>[A-Za-z0-9_.\-]+)/)?(?P<run>[A-Za-z0-9_.\-]+)\)$")
WALLCLOCK_COLUMNS = ["chapter", "run", "tier", "status", "minutes", "machine", "date"]


class MissingResult(Exception):
    """A reference that does not resolve; the message says what is missing and how to fix it."""


@dataclass
class Ref:
    run: str
    key: str
    fmt: str | None
    slug: str | None = None  # None: the chapter's own results

    @classmethod
    def parse(cls, text: str) -> "Ref":
        match = REF.match(text.strip())
        if not match:
            raise MissingResult(f"bad result reference {text!r}: expected [SLUG/]RUN/KEY[:FORMAT]")
        return cls(match["run"], match["key"], match["fmt"] or None, match["slug"])


def metrics_path(root: Path, slug: str, run: str) -> Path:
    return root / "results" / slug / run / "metrics.json"


def lookup(root: Path, slug: str | None, ref: Ref):
    slug = ref.slug or slug
    if not slug:
        raise MissingResult("the chapter declares no zero2robot.slug, so it has no results/")
    path = metrics_path(root, slug, ref.run)
    if not path.is_file():
        raise MissingResult(
            f"results/{slug}/{ref.run}/metrics.json does not exist (fix: make results)"
        )
    rel = f"results/{slug}/{ref.run}/metrics.json"
    try:
        value = _parsed(read_text(path, rel))
    except UserError as error:
        raise MissingResult(str(error)) from None
    except json.JSONDecodeError as error:
        raise MissingResult(
            f"{rel}:{error.lineno}: not valid JSON ({error.msg}); fix: make results"
        ) from None
    for part in ref.key.split("."):
        if not isinstance(value, dict) or part not in value:
            raise MissingResult(
                f"results/{slug}/{ref.run}/metrics.json has no key {ref.key!r} "
                "(fix: correct the key, or make results)"
            )
        value = value[part]
    if isinstance(value, float) and not math.isfinite(value):  # tools results refuses these
        raise MissingResult(f"{rel}: {ref.key} is {value} (not a finite number); fix: make results")
    return value


@functools.lru_cache(maxsize=64)
def _parsed(text: str):
    """metrics.json parsed once per content (a page reads one run's file for every value it
    shows); keyed by the text itself, so it cannot go stale. Callers only read it."""
    return json.loads(text)


STALE_NOTE = (
    "stale: the code changed since this run"  # the page and the notebook mark a stale value so
)


def resolve(
    root: Path, slug: str | None, ref_text: str, stale_cache: dict | None = None
) -> tuple[str, bool]:
    """(rendered value, whether its run is stale) for a RUN/KEY[:FORMAT] reference; raises MissingResult.

    The one way the book extension, the notebooks and the checker turn a reference into text.
    stale_cache (optional, {(slug, run): bool}) saves re-hashing a run's code for each of its values.
    """
    ref = Ref.parse(ref_text)
    wilson = WILSON.match(ref.fmt or "")
    if "+" in ref.run:  # a summary over runs
        runs = ref.run.split("+")
        text = across_runs(
            root,
            slug,
            [f"{ref.slug}/{r}" if ref.slug else r for r in runs],
            f"{ref.key}:{ref.fmt}" if ref.fmt else ref.key,
        )
        return text, any([is_stale(root, ref.slug or slug, run, stale_cache) for run in runs])
    paired_with = PAIRED.match(ref.fmt or "")
    if paired_with:
        from tools import paired

        other = Ref(paired_with["run"], ref.key, None, paired_with["slug"] or ref.slug)
        try:
            text = paired.render(lookup(root, slug, ref), lookup(root, slug, other))
        except paired.PairingError as error:
            raise MissingResult(f"{ref_text}: {error}") from None
        stale = is_stale(root, other.slug or slug, other.run, stale_cache)
        return text, stale or is_stale(root, ref.slug or slug, ref.run, stale_cache)
    if wilson:
        trials = lookup(root, slug, Ref(ref.run, wilson["trials"], None, ref.slug))
        text = render_interval(lookup(root, slug, ref), trials, ref_text)
    else:
        text = render(lookup(root, slug, ref), ref.fmt)
    return text, is_stale(root, ref.slug or slug, ref.run, stale_cache)


def is_stale(root: Path, slug: str | None, run: str, stale_cache: dict | None) -> bool:
    """run_is_stale, remembered in stale_cache ({(slug, run): bool}) when one is given."""
    cache = {} if stale_cache is None else stale_cache
    if (slug, run) not in cache:
        cache[(slug, run)] = run_is_stale(root, slug, run)
    return cache[(slug, run)]


def render_interval(successes, trials, ref_text: str) -> str:
    """`31/50 = 62% (95% CI 48–74%)`: a success count with its Wilson score interval."""
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (successes, trials)):
        raise MissingResult(
            f"{ref_text}: wilson(...) needs whole counts, got {successes!r} of {trials!r}"
        )
    try:
        low, high = wilson_interval(successes, trials)
    except ValueError as error:
        raise MissingResult(f"{ref_text}: {error}") from None
    return f"{successes}/{trials} = {successes / trials:.0%} (95% CI {low:.0%}–{high:.0%})"


# A format spec's width and precision (Python's mini-language), bounded: `>99999999999999`
# would exhaust memory and `.999999999f` take minutes; no page needs more than these.
SPEC = re.compile(
    r"^(?:.?[<>=^])?[-+ ]?z?#?0?(?P<width>\d*)[,_]?(?:\.(?P<precision>\d+))?[a-zA-Z%]?$"
)
MAX_WIDTH, MAX_PRECISION = 100, 30


def render(value, fmt: str | None) -> str:
    if fmt:
        spec = SPEC.match(fmt)
        if spec and (
            int(spec["width"] or 0) > MAX_WIDTH or int(spec["precision"] or 0) > MAX_PRECISION
        ):
            raise MissingResult(
                f"format {fmt!r}: width and precision are at most {MAX_WIDTH} and {MAX_PRECISION}"
            )
        try:
            return format(value, fmt)
        except (ValueError, TypeError, OverflowError) as error:
            raise MissingResult(f"cannot format {value!r} with {fmt!r}: {error}") from None
    return str(value)


def stale_code(root: Path, provenance: dict) -> list[tuple[str, str, str]]:
    """(file, recorded, now) for every recorded file that changed since the run.

    provenance["code"] holds Python files (semantic fingerprints: comments don't count);
    provenance["data_files"] the data files the code reads (text fingerprints).
    """
    stale, root = [], root.resolve()
    for key, fingerprint_of in (
        ("code", lambda p: semantic_fingerprint(p.read_text(encoding="utf-8"))),
        ("data_files", file_fingerprint),
    ):
        recorded_files = provenance.get(key) or {}
        if not isinstance(recorded_files, dict):
            stale.append(
                (
                    "provenance.json",
                    str(recorded_files),
                    f"{key}: a mapping of repo path -> fingerprint",
                )
            )
            continue
        for rel, recorded in recorded_files.items():
            path = (root / str(rel)).resolve()
            if not path.is_relative_to(root):
                stale.append((str(rel), str(recorded), "outside the repo"))
                continue
            try:
                now = fingerprint_of(path) if path.is_file() else "missing"
            except (SyntaxError, ValueError):  # ValueError: undecodable bytes or a NUL byte
                now = "unparseable"
            if now != recorded:
                stale.append((str(rel), str(recorded), now))
    return stale


def artifact_problems(folder: Path, provenance: dict) -> list[str]:
    """What does not match provenance["artifacts"] (file name -> sha256 of its bytes) in a results folder:
    a recorded file changed or missing, or a file in the folder that nothing recorded."""
    artifacts = provenance.get("artifacts")
    if not isinstance(artifacts, dict) or "metrics.json" not in artifacts:
        return [
            "records no artifact fingerprints (artifacts: {FILE: sha256}, metrics.json included)"
        ]
    problems = []
    for name, recorded in sorted(artifacts.items()):
        path = folder / str(name)
        if not path.is_file() or not path.resolve().is_relative_to(folder.resolve()):
            problems.append(f"{name} is recorded but missing")
        elif artifact_fingerprint(path) != recorded:
            problems.append(
                f"{name} is {artifact_fingerprint(path)[:17]}…, not the {str(recorded)[:17]}… the run "
                "wrote (edited after the run?)"
            )
    for name, kind in sorted(folder_entries(folder).items()):
        if kind != "file":
            problems.append(f"{name} is a {kind}: results are plain files inside the repo")
        elif name != "provenance.json" and name not in artifacts:
            problems.append(
                f"{name} is not an artifact of the run (not in provenance.json's artifacts)"
            )
    return problems


def folder_entries(folder: Path) -> dict[str, str]:
    """Everything under FOLDER, without following links: {relative path: "file" | "link" | "special
    file"} (folders themselves are walked, not listed). A link is listed and never entered, so a
    linked folder cannot hide files from the artifact check."""
    import os
    import stat

    found = {}
    for here, subfolders, files in os.walk(folder):
        for name in [*subfolders, *files]:
            path = Path(here) / name
            mode = path.lstat().st_mode
            rel = path.relative_to(folder).as_posix()
            if stat.S_ISLNK(mode):
                found[rel] = "link"
            elif stat.S_ISREG(mode):
                found[rel] = "file"
            elif not stat.S_ISDIR(mode):
                found[rel] = "special file"
    return found


def read_provenance(folder: Path, rel: str) -> dict:
    """A results folder's provenance.json as a dict; raises UserError naming what is wrong."""
    path = folder / "provenance.json"
    if not path.is_file():
        raise UserError(
            f"{rel}/provenance.json", None, "missing, so nothing says what produced these results"
        )
    try:
        provenance = json.loads(read_text(path, f"{rel}/provenance.json"))
    except json.JSONDecodeError as error:
        raise UserError(
            f"{rel}/provenance.json", error.lineno, f"not valid JSON ({error.msg})"
        ) from None
    if not isinstance(provenance, dict):
        raise UserError(f"{rel}/provenance.json", 1, "must be a JSON object")
    return provenance


def provenance_problems(root: Path, folder: Path, provenance: dict) -> list[str]:
    """Every reason the results in FOLDER are not what its provenance says: stale code or data, edited files."""
    return [
        f"stale: {file} recorded {recorded[:22]} but it is now {now[:22]}"
        for file, recorded, now in stale_code(root, provenance)
    ] + artifact_problems(folder, provenance)


def run_is_stale(root: Path, slug: str, run: str) -> bool:
    """True unless the run's provenance.json reads, all the code and data it records is unchanged,
    and its files are the ones the run wrote. `python -m tools check` says why."""
    folder = root / "results" / slug / run
    try:
        provenance = read_provenance(folder, f"results/{slug}/{run}")
    except UserError:
        return True
    return bool(provenance_problems(root, folder, provenance))


def read_wallclock(root: Path) -> list[dict]:
    """Rows of results/wallclock.csv, validated; [] when the file does not exist yet."""
    path = root / "results" / "wallclock.csv"
    rel = "results/wallclock.csv"
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise UserError(rel, None, "must be a plain file (it is a link or a folder)")
    if not path.is_file():
        return []
    with io.StringIO(
        read_text(path, rel), newline=""
    ) as handle:  # bytes that are not UTF-8: one line
        reader = csv.DictReader(handle)
        if reader.fieldnames != WALLCLOCK_COLUMNS:
            raise UserError(rel, 1, f"header must be {','.join(WALLCLOCK_COLUMNS)}")
        rows = []
        for number, row in enumerate(reader, start=2):
            if None in row or None in row.values():
                raise UserError(
                    rel,
                    number,
                    f"a row needs exactly the {len(WALLCLOCK_COLUMNS)} columns "
                    f"{','.join(WALLCLOCK_COLUMNS)}",
                )
            if row["status"] == "measured":
                try:
                    minutes = float(row["minutes"])
                except ValueError:
                    minutes = 0.0
                finite = math.isfinite(minutes) and minutes > 0
                if row["date"] and not _a_past_date(row["date"]):
                    raise UserError(
                        rel,
                        number,
                        f"date {row['date']!r} is not a day in YYYY-MM-DD form, up to today (UTC)",
                    )
                if not finite or not row["machine"] or not row["date"]:
                    raise UserError(
                        rel,
                        number,
                        "a measured row needs minutes > 0, the machine and the date"
                        + (
                            ""
                            if finite
                            else f" (minutes is {row['minutes']!r}, not a finite number > 0)"
                        ),
                    )
            elif row["status"] != "pending":
                raise UserError(
                    rel, number, f"status must be measured or pending, not {row['status']!r}"
                )
            key = (row["chapter"], row["run"], row["tier"])
            first = next(
                (
                    n
                    for n, r in enumerate(rows, start=2)
                    if (r["chapter"], r["run"], r["tier"]) == key
                ),
                None,
            )
            if first is not None:
                raise UserError(
                    rel,
                    number,
                    f"a second row for {'/'.join(key)} (the first is line {first}); keep one",
                )
            rows.append(row)
    return rows


def _a_past_date(text: str) -> bool:
    from datetime import UTC, date, datetime

    if not re.fullmatch(r"\d{4}-\d{2}-\d{2}", text):
        return False
    try:
        return date.fromisoformat(text) <= datetime.now(UTC).date()
    except ValueError:
        return False


def learner_command(script: str, flags: list[str], folder: str) -> str:
    """A run's command as a learner types it from the repo root, as provenance.json records it
    (its --out names the results folder, so it reproduces the folder)."""
    import shlex

    return shlex.join(["python", script, *flags, "--out", folder])


def wallclock_entry(rows: list[dict], slug: str, run: str, tier: str) -> tuple[str, str]:
    """(text, status) for one tier: '~3.1 min (measured)' or 'not yet measured — pending'.

    RUN may be `SLUG/RUN`, a run of another chapter (a page that is no chapter names its slug)."""
    if "/" in run:
        slug, run = run.split("/", 1)
    for row in rows:
        if (row["chapter"], row["run"], row["tier"]) == (slug, run, tier) and row[
            "status"
        ] == "measured":
            return f"~{float(row['minutes']):.1f} min (measured)", "measured"
    return "not yet measured — pending", "pending"


def claim_holds(
    root: Path, slug: str | None, condition: str, stale_cache: dict | None = None
) -> tuple[bool, dict, bool]:
    """(does a claim's condition hold, the values it read, is any of their runs stale).

    Raises MissingResult for a reference that does not resolve, claims.ClaimError for a
    condition outside the claim language.
    """
    from tools import claims

    stale = False

    def value(ref_text: str):
        nonlocal stale
        ref = Ref.parse(ref_text)
        stale = is_stale(root, ref.slug or slug, ref.run, stale_cache) or stale
        return lookup(root, slug, ref)

    holds, values = claims.evaluate(condition, value)
    if not values:
        raise claims.ClaimError(
            f"condition {condition!r} reads no result ({{RUN/KEY}}), so it cannot fail"
        )
    if not claims.depends_on(condition, values):
        raise claims.ClaimError(
            f"condition {condition!r} cannot fail: no other value of any result it reads "
            "changes its outcome (what `depends` means: tools/README.md, claims)"
        )
    return holds, values, stale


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
            raise MissingResult(f"{run}/{ref.key} is {value!r}: only numbers have a mean")
        values.append(value)
    if len(values) < 2:
        raise MissingResult("a summary over runs needs at least two runs")
    fmt = ".0%" if wilson else ref.fmt
    mean, spread = statistics.mean(values), statistics.stdev(values)
    return f"{render(mean, fmt)} ± {render(spread, fmt)} ({len(values)} runs)"
