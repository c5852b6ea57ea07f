"""Claims: a sentence of the chapter bound to a condition over the committed results.

A chapter writes a qualitative claim as a claim block: the sentence, plus a condition
such as ``{break-narrow/lost.far} > {break-narrow/lost.near}``. Each ``{RUN/KEY}`` is a
result reference (resolved like a ``{result}`` role); the rest is a small
arithmetic-and-comparison language, evaluated here without ``eval``: numbers, ``+ - *
/``, comparisons, ``and``/``or``/``not``, and the functions below. The book marks the
sentence as checked; the checker fails when the condition is false, naming the sentence
and the values it saw.

Hand-written because the language is tiny and must never run arbitrary code; Python's
own ``ast`` parses it.
"""

import ast
import functools
import math
import operator
import re
from collections.abc import Callable
from dataclasses import dataclass

from tools import paired
from tools.rates import wilson_interval

REF_IN_CONDITION = re.compile(r"\{([^{}]+)\}")


def _overlap(k1, n1, k2, n2) -> bool:
    low1, high1 = wilson_interval(k1, n1)
    low2, high2 = wilson_interval(k2, n2)
    return low1 <= high2 and low2 <= high1


FUNCTIONS: dict[str, Callable] = {
    "abs": abs,
    "min": min,
    "max": max,
    "wilson_low": lambda k, n: wilson_interval(k, n)[0],
    "wilson_high": lambda k, n: wilson_interval(k, n)[1],
    # (k1, n1, k2, n2): do the two 95 % Wilson intervals overlap?
    "intervals_overlap": _overlap,
}
# Functions over two runs' per-start episode lists, {RUN/episodes}: tools/paired.py's.
# Over training seeds: two {RUN+RUN+RUN/episodes} groups, one run per seed (paired.py).
PAIRED_FUNCTIONS = tuple(paired.CLAIM_FUNCTIONS) + tuple(paired.SEED_FUNCTIONS)
_RUN_FUNCTIONS = paired.CLAIM_FUNCTIONS | paired.SEED_FUNCTIONS
_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
}
_COMPARE = {
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
}


class ClaimError(ValueError):
    """A condition that cannot be read or evaluated; the message says which part."""


def references(condition: str) -> list[str]:
    """The ``RUN/KEY`` references a condition reads, in order of first appearance."""
    return list(
        dict.fromkeys(ref.strip() for ref in REF_IN_CONDITION.findall(condition))
    )


def evaluate(
    condition: str, resolve: Callable[[str], object]
) -> tuple[bool, dict[str, object]]:
    """(does the condition hold, the value of each reference) with ``resolve(ref) ->
    value``."""
    refs = references(condition)
    values = {ref: resolve(ref) for ref in refs}
    names = {f"_ref{i}": values[ref] for i, ref in enumerate(refs)}
    expression = REF_IN_CONDITION.sub(
        lambda m: f"_ref{refs.index(m[1].strip())}", condition
    )
    try:
        tree = _parse(expression.strip())
    except SyntaxError as error:
        raise ClaimError(
            f"condition {condition!r} is not an expression ({error.msg})"
        ) from None
    try:
        result = _eval(tree.body, names, condition)
    except ClaimError:
        raise
    except (ZeroDivisionError, OverflowError, ValueError, TypeError) as error:
        # a committed 0 divided by, wilson_low(k, 0), min(): one line, with the values
        # read
        shown = ", ".join(f"{ref} = {value!r}" for ref, value in values.items())
        what = "divides by zero" if isinstance(error, ZeroDivisionError) else str(error)
        raise ClaimError(
            f"condition {condition!r} cannot be evaluated: {what} ({shown})"
        ) from None
    if not isinstance(result, bool):
        raise ClaimError(f"condition {condition!r} gives {result!r}, not true or false")
    return result, values


@functools.lru_cache(maxsize=256)
def _parse(expression: str) -> ast.Expression:
    # depends_on evaluates one condition many times
    return ast.parse(expression, mode="eval")


def _eval(node: ast.AST, names: dict, condition: str, episodes: bool = False):
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        return node.value
    if isinstance(node, ast.Name) and node.id in names:
        value = names[node.id]
        if episodes and isinstance(value, list):  # an argument of a paired function
            return value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ClaimError(
                f"condition {condition!r}: a reference holds {value!r}, not a number"
            )
        return value
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        return _BINARY[type(node.op)](
            _eval(node.left, names, condition), _eval(node.right, names, condition)
        )
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return -_eval(node.operand, names, condition)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
        return not _eval(node.operand, names, condition)
    if isinstance(node, ast.BoolOp):
        values = [_eval(v, names, condition) for v in node.values]
        return all(values) if isinstance(node.op, ast.And) else any(values)
    if isinstance(node, ast.Compare) and all(type(op) in _COMPARE for op in node.ops):
        left = _eval(node.left, names, condition)
        for op, right_node in zip(node.ops, node.comparators, strict=True):
            right = _eval(right_node, names, condition)
            if not _COMPARE[type(op)](left, right):
                return False
            left = right
        return True
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in PAIRED_FUNCTIONS
        and len(node.args) == 2
        and not node.keywords
    ):
        runs = [_eval(a, names, condition, episodes=True) for a in node.args]
        if not all(isinstance(run, list) for run in runs):
            raise ClaimError(
                f"condition {condition!r}: {node.func.id}() takes two runs'"
                " {RUN/episodes} lists"
            )
        try:
            return _RUN_FUNCTIONS[node.func.id](*runs)
        except paired.PairingError as error:
            raise ClaimError(
                f"condition {condition!r}: {node.func.id}(): {error}"
            ) from None
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in FUNCTIONS
        and not node.keywords
    ):
        return FUNCTIONS[node.func.id](*(_eval(a, names, condition) for a in node.args))
    raise ClaimError(
        f"condition {condition!r}: {ast.unparse(node)!r} is not allowed "
        "(numbers, {RUN/KEY}, + - * /, comparisons, and/or/not, "
        f"{', '.join([*FUNCTIONS, *PAIRED_FUNCTIONS])})"
    )


# What depends_on tries for a value v: v moved by v times each relative step and by each
# absolute step, both ways, plus 0 and -v. Two steps a decade, from 1e-6 to 1e3
# (relative) and from 1e-9 to 1e12 (absolute).
_RELATIVE_STEPS = tuple(m * 10.0**e for e in range(-6, 4) for m in (1, 3))
_ABSOLUTE_STEPS = tuple(m * 10.0**e for e in range(-9, 13) for m in (1, 3))
# What a result can be (tools/results.py's `kind`): a count is a whole number >= 0, a
# rate (a success rate, a share, a coverage) lies in [0, 1]; any other number is real.
COUNT, RATE = "count", "rate"


@dataclass(frozen=True)
class Tie:
    """Three references a run's metrics bind together (tools/results.py's `ties`): a
    success count out of its trials, 0 <= successes <= trials, and the rate they make
    (None when the condition does not read it), successes / trials."""

    successes: str
    trials: str
    rate: str | None = None


def _candidates(value, kind: str | None) -> list:
    """The other values depends_on tries for a result holding VALUE, of its KIND."""
    steps = [abs(value) * s for s in _RELATIVE_STEPS if value] + list(_ABSOLUTE_STEPS)
    moved = [0, -value] + [value + d for d in steps] + [value - d for d in steps]
    if kind == COUNT:
        whole = {round(m) for m in moved if m >= 0 and math.isfinite(m)}
        return sorted(whole - {value})
    if kind == RATE:
        return [0.0, 1.0] + [m for m in moved if 0 <= m <= 1 and m != value]
    return moved


def _possible(values: dict, ties: tuple) -> dict | None:
    """VALUES with every tied rate made successes / trials, or None when a tie does not
    hold (more successes than trials, no trials)."""
    for tie in ties:
        successes, trials = values[tie.successes], values[tie.trials]
        if not (0 <= successes <= trials and trials > 0):
            return None
        if tie.rate is not None:
            values = {**values, tie.rate: successes / trials}
    return values


def depends_on(
    condition: str,
    values: dict[str, object],
    kinds: dict[str, str] | None = None,
    ties: tuple = (),
) -> list[str]:
    """The references whose value can change the condition's outcome, in order.

    A condition *depends* on a reference when some other possible value of that one
    result, every other reference held at its committed value, gives the opposite
    outcome. The values tried are listed above (_RELATIVE_STEPS, _ABSOLUTE_STEPS), kept
    to what a result of the reference's kind can be (KINDS: a count is a whole number
    >= 0, a rate lies in [0, 1]) and to what its run's other metrics allow (TIES: a
    count of successes lies between 0 and its trials, and the rate they give moves
    with them); one the condition cannot be evaluated at (a Wilson interval of more
    successes than trials) is skipped. A claim that depends on no reference cannot
    fail: `1 < 2`, `{a} == {a}`, `... or 1`, a bound far outside any value, a bound of
    the result's own kind (`{a/successes} >= 0`, `{a/success_rate} <= 1`), or one the
    metrics keep themselves (`wilson_low({a/successes}, {a/eval_episodes}) <=
    {a/success_rate}`).
    """
    kinds = kinds or {}
    # the committed values as the ties make them (a rate written to 6 decimals)
    values = _possible(values, ties) or values
    holds, _ = evaluate(condition, values.__getitem__)
    derived = {tie.rate for tie in ties if tie.rate is not None}
    found = []
    for ref, value in values.items():
        if ref in derived:
            continue  # it moves with its counts
        if isinstance(value, list):  # a run's episodes (paired functions): every start
            # solved, or none, are the two ends any other list of outcomes lies between
            candidates = [_all_solved(value, solved) for solved in (True, False)]
            if value and all(isinstance(run, list) for run in value):
                # a group of runs (functions over seeds): each run moved alone, then
                # all together (an interval over seeds can span zero whatever one
                # seed does, and still move when every seed does)
                candidates = [
                    [*value[:i], _all_solved(run, solved), *value[i + 1 :]]
                    for i, run in enumerate(value)
                    for solved in (True, False)
                ] + [
                    [_all_solved(run, solved) for run in value]
                    for solved in (True, False)
                ]
        elif isinstance(value, bool) or not isinstance(value, int | float):
            continue  # evaluate refuses it anyway
        else:
            # a tied count's other end too: as many successes as trials, or as few
            # trials as successes
            ends = [values[t.trials] for t in ties if t.successes == ref] + [
                values[t.successes] for t in ties if t.trials == ref
            ]
            candidates = _candidates(value, kinds.get(ref)) + [
                end for end in ends if end != value
            ]
        for moved in candidates:
            trial = _possible({**values, ref: moved}, ties)
            if trial is None:
                continue
            try:
                if evaluate(condition, trial.__getitem__)[0] != holds:
                    found.append(ref)
                    break
            except (ArithmeticError, ValueError):
                continue
    return found


def _all_solved(episodes: list, solved: bool) -> list:
    return [{**e, "success": solved} if isinstance(e, dict) else e for e in episodes]
