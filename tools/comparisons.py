"""What the two runs of a paired comparison differ in, declared where it is made.

A paired comparison (tools/paired.py) reads as "the effect of what the runs differ in"
only when their declared commands (zero2robot.runs) differ in the factors the page names
and in nothing else. So each says what they differ in: the `{result}` formats as
`A/episodes:paired(B; differs: chunk_size loss)` (over seeds
`A0+A1+A2/...:paired(B0+B1+B2; differs: loss)`), a claim's paired functions with its
`:differs:` option, one `A vs B: FACTOR ...` entry per pair of runs its condition
compares, `;` between them.
A factor is a flag as argparse names it (`chunk_size`), `script` (different scripts:
different methods) or `evaluation` (RUN@NAME against RUN or RUN@OTHER). `tools check`
refuses an undeclared factor, a declared one the runs do not differ in, and a run no
chapter declares; the page shows the declared factors beside the number (`noted`).

Flags are parsed from each run's `flags:` string and completed with its script's
argparse defaults, read statically (ast: `add_argument` calls; nothing imported), so
`--chunk_size 4` is no --chunk_size where 4 is the default; values compare as numbers
where they read as numbers. A non-literal default (`detect_device()`) is not read: given
on one side only, that flag differs. A flag the parser does not declare, or any flag of
an unreadable script, is compared as written. Across scripts: `script`, plus the flags
written in both commands with different values. Over seeds the i-th runs of the arms
pair up: every pair must differ in the same factors, an arm's runs in --seed alone.
"""

import ast
import re
from dataclasses import dataclass
from pathlib import Path

from tools import claims
from tools.chapter import Chapter, run_script
from tools.script_flags import UNREAD, given_flags, parser_options

SCRIPT, EVALUATION = "script", "evaluation"
# `; differs: F F ...` just inside the closing parenthesis of a paired(...) format
ROLE_DECLARATION = re.compile(
    r"^(?P<bare>.*:paired\([^;()]*?)\s*;\s*differs:(?P<factors>[^;()]*)\)\s*$"
)
CLAIM_ENTRY = re.compile(r"^(?P<a>[^\s:]+)\s+vs\s+(?P<b>[^\s:]+)\s*:(?P<factors>.*)$")


def bare(text: str) -> str:
    """A result reference without its `; differs: ...` declaration (what results.py
    parses)."""
    match = ROLE_DECLARATION.match(text)
    return match["bare"] + ")" if match else text


def declared(text: str) -> list[str] | None:
    """The factors a `{result}` reference declares, in its order; None without a
    declaration."""
    match = ROLE_DECLARATION.match(text)
    return _factors(match["factors"]) if match else None


def noted(ref_text: str, text: str) -> str:
    """A rendered paired comparison with its declared factors inside its last
    parenthesis: `... exact McNemar p = 0.004; differs: chunk_size, loss)`."""
    factors = declared(ref_text)
    if not factors:
        return text
    note = f"differs: {', '.join(factors)}"
    return f"{text[:-1]}; {note})" if text.endswith(")") else f"{text} ({note})"


def _factors(text: str) -> list[str]:
    return list(dict.fromkeys(text.replace(",", " ").split()))


@dataclass(frozen=True)
class Side:  # one run of a comparison
    slug: str | None
    run: str
    evaluation: str | None  # RUN@NAME
    written: str  # as the page writes it

    def key(self) -> tuple:
        return self.slug, self.run, self.evaluation


def _arm(text: str, slug: str | None) -> list[Side]:
    """`[SLUG/]RUN[@NAME][+RUN...]`, no key: one Side per run."""
    own, _, runs = text.rpartition("/")
    return [
        Side(
            own or slug,
            run.partition("@")[0],
            run.partition("@")[2] or None,
            f"{own}/{run}" if own else run,
        )
        for run in runs.split("+")
    ]


@dataclass
class Comparison:
    line: int
    what: str  # the role's text, or `claim: A vs B`
    arms: tuple[list[Side], list[Side]]
    factors: list[str] | None  # declared
    declare: str  # how to declare FACTORS here: a format with one {}
    self_key: bool = False  # the same key on both sides (paired(...) on `episodes`)


def role_comparison(line: int, text: str, slug: str | None) -> Comparison | None:
    """The comparison a `{result}` reference makes, or None for any other format."""
    ref, _, fmt = bare(text.strip()).partition(":")
    inside = re.fullmatch(r"paired\((?P<other>[^()]*)\)", fmt)
    if not inside or "/" not in ref:
        return None
    head = ref.rpartition("/")[0]
    first = _arm(head, slug)
    other = inside["other"]
    if "/" not in other and head.count("/"):  # OTHER in A's slug (results.resolve)
        other = f"{head.partition('/')[0]}/{other}"
    return Comparison(
        line,
        text.strip(),
        (first, _arm(other, slug)),
        declared(text.strip()),
        f"paired({inside['other']}; differs: {{}})",
        # KEY:paired(OTHER) reads OTHER's `episodes`: the same key only for `episodes`
        ref.rpartition("/")[2] == "episodes",
    )


def claim_comparisons(
    line: int, condition: str, differs: str | None, slug: str | None
) -> tuple[list[Comparison], list[str]]:
    """(the comparisons a claim's condition makes, one per pair of arms; problems with
    its `:differs:` option)."""
    refs = claims.references(condition)
    expression = claims.REF_IN_CONDITION.sub(
        lambda m: f"_ref{refs.index(m[1].strip())}", condition
    )
    try:
        tree = ast.parse(expression.strip(), mode="eval")
    except SyntaxError:
        return [], []  # check_claims says so
    pairs = {}
    for node in ast.walk(tree):
        if not (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in claims.PAIRED_FUNCTIONS
            and len(node.args) == 2
            and all(isinstance(a, ast.Name) for a in node.args)
        ):
            continue
        arms = tuple(
            _arm(refs[int(a.id.removeprefix("_ref"))].rpartition("/")[0], slug)
            for a in node.args
        )
        pairs.setdefault(_pair_key(arms), arms)
    declarations, problems = {}, []
    for entry in filter(None, (e.strip() for e in (differs or "").split(";"))):
        match = CLAIM_ENTRY.match(entry)
        if not match or not _factors(match["factors"]):
            problems.append(
                f"claim: :differs: entry {entry!r} is not `A vs B: FACTOR ...`"
                " (entries separated by `;`)"
            )
            continue
        arms = (_arm(match["a"], slug), _arm(match["b"], slug))
        if _pair_key(arms) not in pairs:
            problems.append(
                f"claim: :differs: declares {match['a']} vs {match['b']}, which its"
                " condition does not compare (through a paired function)"
            )
            continue
        declarations[_pair_key(arms)] = _factors(match["factors"])
    found = []
    for key, (a, b) in pairs.items():
        names = [_written(arm) for arm in (a, b)]
        what = f"claim: {names[0]} vs {names[1]}"
        declare = f":differs: {names[0]} vs {names[1]}: {{}}"
        found.append(Comparison(line, what, (a, b), declarations.get(key), declare))
    return found, problems


def _written(arm: list[Side]) -> str:  # [SLUG/]RUN+RUN, as the page writes an arm
    slug = arm[0].written.rpartition("/")[0]
    return (f"{slug}/" if slug else "") + "+".join(
        s.written.split("/")[-1] for s in arm
    )


def _pair_key(arms) -> frozenset:
    return frozenset(tuple(side.key() for side in arm) for arm in arms)


ABSENT = object()  # a flag the script does not declare, not given


@dataclass(frozen=True)
class Command:
    script: str
    flags: str
    given: dict  # dest -> value, the flags written
    defaults: dict  # dest -> default, from the script's parser

    def value(self, dest: str):
        return self.given.get(dest, self.defaults.get(dest, ABSENT))

    def shown(self) -> str:
        return f"{Path(self.script).name} {self.flags}".strip()


def command(root: Path, chapter: Chapter, run: str) -> Command:
    script = run_script(chapter, run)
    try:
        options = parser_options((root / script).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, SyntaxError, ValueError):
        options = {}  # compared as written; check_results reports a missing script
    flags = chapter.runs[run].get("flags", "")
    defaults = {o.dest: o.default for o in options.values()}
    return Command(script, flags, given_flags(flags, options), defaults)


def differences(a: Command, b: Command) -> dict[str, str]:
    """factor -> `A's value vs B's` for every factor the two commands differ in."""
    if a.script != b.script:
        found = {SCRIPT: f"{Path(a.script).name} vs {Path(b.script).name}"}
        dests = [d for d in a.given if d in b.given]
    else:
        found, dests = {}, list(dict.fromkeys([*a.given, *b.given]))
    for dest in dests:
        values = a.value(dest), b.value(dest)
        unread = UNREAD in values and (dest in a.given) != (dest in b.given)
        if unread or values[0] != values[1]:
            found[dest] = " vs ".join(
                _shown(c.value(dest), dest in c.given) for c in (a, b)
            )
    return found


def _shown(value, given: bool) -> str:
    if value is ABSENT:
        return "not given"
    if value is UNREAD:
        return "its default (not read)"
    text = " ".join(map(str, value)) if isinstance(value, tuple) else str(value)
    text = "none" if value is None or value == () else text or "''"
    return text if given else f"{text} (default)"


def _side_differences(a: Side, b: Side, commands: dict) -> dict[str, str]:
    found = differences(commands[a.key()], commands[b.key()])
    if a.evaluation != b.evaluation:
        found[EVALUATION] = " vs ".join(
            f"@{s.evaluation}" if s.evaluation else "the run's own" for s in (a, b)
        )
    return found


def judge(root: Path, chapters: dict, comparison: Comparison) -> list[str]:
    """What is wrong with one comparison (problems without the `file:LINE: ` prefix)."""
    commands, missing = {}, []
    for side in comparison.arms[0] + comparison.arms[1]:
        chapter = chapters.get(side.slug)
        if chapter is None:
            missing.append(f"no chapter has slug {side.slug!r} (for {side.written})")
        elif side.run not in chapter.runs:
            missing.append(
                f"{side.run!r} is not a run {side.slug} declares (zero2robot.runs)"
            )
        else:
            commands[side.key()] = command(root, chapter, side.run)
    if missing:
        return [f"{comparison.what}: {'; '.join(dict.fromkeys(missing))}"]
    a_arm, b_arm = comparison.arms
    if len(a_arm) != len(b_arm):
        return []  # the comparison itself is refused (tools/paired.py)
    problems = []
    for arm in comparison.arms if len(a_arm) > 1 else ():
        for side in arm[1:]:
            inside = _side_differences(arm[0], side, commands)
            if set(inside) != {"seed"}:
                problems.append(
                    f"{side.written} and {arm[0].written} must differ in --seed alone"
                    f" (one configuration over seeds), but differ in"
                    f" {_listed(inside) or 'nothing'}"
                )
    found = [
        _side_differences(a, b, commands) for a, b in zip(a_arm, b_arm, strict=True)
    ]
    if any(set(f) != set(found[0]) for f in found):
        problems.append(
            "its pairs of runs differ in different factors: "
            + "; ".join(
                f"{a.written} vs {b.written} in {_listed(f) or 'nothing'}"
                for (a, b), f in zip(zip(a_arm, b_arm, strict=True), found, strict=True)
            )
        )
    union = {k: v for f in reversed(found) for k, v in f.items()}
    wanted = set(comparison.factors or ())
    undeclared = [k for k in union if k not in wanted]
    extra = [k for k in comparison.factors or () if k not in union]
    runs = " vs ".join(
        f"{_written(arm)} ({commands[arm[0].key()].shown()}"
        + (", ..." if len(arm) > 1 else "")
        + ")"
        for arm in comparison.arms
    )
    if undeclared:
        problems.append(
            f"{runs} differ in {_listed({k: union[k] for k in undeclared})}, which it"
            " does not declare"
        )
    if extra:
        problems.append(
            f"it declares {', '.join(extra)}, which {runs} do not differ in"
            + ("" if union else " (they differ in nothing)")
        )
    if not problems:
        return []
    fix = (
        f"fix: {comparison.declare.format(' '.join(union))}, or compare runs that"
        " differ in the one factor the sentence names"
        if union
        else "fix: remove the declaration"
    )
    return [f"{comparison.what}: {'; '.join(problems)}; {fix}"]


def _listed(found: dict[str, str]) -> str:
    return ", ".join(f"{k} ({v})" for k, v in found.items())


def problems(
    root: Path,
    chapter: Chapter,
    chapters: list[Chapter],
    roles: list[tuple[int, str]],
    claim_blocks: list[tuple[int, dict]],
) -> tuple[list[str], list[str]]:
    """(failures, notes) for every paired comparison of a chapter: its `{result}`
    references (line, text) and its claims (line, options)."""
    by_slug = {c.slug: c for c in chapters if c.slug}
    failures, notes, found = [], [], []
    for line, text in roles:
        comparison = role_comparison(line, text, chapter.slug)
        if comparison is None:
            if "differs:" in text:
                failures.append(
                    f"{chapter.rel}:{line}: {text.strip()}: `; differs: ...` goes"
                    " inside a paired(...) format, e.g. paired(B; differs: loss)"
                )
            continue
        if comparison.self_key and len(_pair_key(comparison.arms)) == 1:
            notes.append(
                f"{chapter.rel}:{line}: {comparison.what} compares a run's key with"
                " the same key of the same run (paired(...) reads OTHER's episodes),"
                " so it shows no difference at all"
            )
        found.append(comparison)
    for line, options in claim_blocks:
        if not options.get("holds"):
            continue  # check_claims says so
        comparisons, wrong = claim_comparisons(
            line, options["holds"], options.get("differs"), chapter.slug
        )
        failures += [f"{chapter.rel}:{line}: {problem}" for problem in wrong]
        found += comparisons
    for comparison in found:
        failures += [
            f"{chapter.rel}:{comparison.line}: {problem}"
            for problem in judge(root, by_slug, comparison)
        ]
    return failures, notes
