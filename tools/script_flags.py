"""What a script's argparse parser declares, read statically: each option's dest, what
it sets alone, whether it takes several values, and its literal default.

Nothing is imported or run: the source is parsed (ast) and its `add_argument` calls
read, and a run's `flags:` string is read against them (`given_flags`).
tools/comparisons.py completes a run's flags with these defaults to say what two runs
differ in; tools/inputs.py reads a run's `--data` and `--policy` to know what it reads.
A non-literal default (`detect_device()`) reads as UNREAD.
"""

import ast
import functools
import math
import shlex
from dataclasses import dataclass

UNREAD = object()  # a default that is not a literal


@dataclass(frozen=True)
class Option:
    dest: str
    sets: object  # what the option alone sets (store_true: True); None: takes values
    many: bool  # nargs +, * or N > 1: always a tuple
    default: object


@functools.lru_cache(maxsize=32)
def parser_options(source: str) -> dict[str, Option]:
    """Option string -> Option for every `add_argument("--name", ...)` call of a
    script's source (positional arguments aside)."""
    found = {}
    for node in ast.walk(ast.parse(source)):
        if not (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "add_argument"
        ):
            continue
        names = [
            a.value
            for a in node.args
            if isinstance(a, ast.Constant) and isinstance(a.value, str)
        ]
        longs = [n for n in names if n.startswith("-")]
        if not longs:
            continue
        keywords = {k.arg: k.value for k in node.keywords if k.arg}
        first = next((n for n in longs if n.startswith("--")), longs[0])
        dest = _literal(keywords.get("dest"))
        if not isinstance(dest, str):
            dest = first.lstrip("-").replace("-", "_")
        action = _action_name(keywords.get("action"))
        nargs = _literal(keywords.get("nargs"))
        many = nargs in ("+", "*") or (isinstance(nargs, int) and nargs > 1)
        default = _default(keywords.get("default"), action)
        sets = {"store_true": True, "store_false": False}.get(action)
        for name in longs:
            found[name] = Option(
                dest, True if action == "BooleanOptionalAction" else sets, many, default
            )
            if action == "BooleanOptionalAction" and name.startswith("--"):
                found[f"--no-{name[2:]}"] = Option(dest, False, many, default)
    return found


def _action_name(node) -> str | None:
    """ "store_true", or the last name of argparse.BooleanOptionalAction."""
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.Attribute):
        return node.attr
    return node.id if isinstance(node, ast.Name) else None


def _literal(node):
    try:
        return ast.literal_eval(node) if node is not None else None
    except ValueError:
        return UNREAD


def _default(node, action):
    if node is None:
        return {"store_true": False, "store_false": True}.get(action)
    if (  # Path("outputs/x")
        isinstance(node, ast.Call)
        and getattr(node.func, "id", None) == "Path"
        and len(node.args) == 1
        and not node.keywords
    ):
        node = node.args[0]
    value = _literal(node)
    if isinstance(value, list | tuple):
        return tuple(value_of(v) for v in value)
    return value_of(value)


def value_of(value):
    """A flag's value as compared: a number where the text reads as one."""
    if not isinstance(value, str):
        return value
    for kind in (int, float):
        try:
            number = kind(value)
        except ValueError:
            continue
        if math.isfinite(number):
            return number
    return value


def _an_option(token: str) -> bool:
    return token.startswith("-") and len(token) > 1 and value_of(token) == token


def given_flags(flags: str, options: dict[str, Option]) -> dict:
    """dest -> value for each flag a `flags:` string gives (later ones win, as in
    argparse)."""
    try:
        tokens = shlex.split(flags)
    except ValueError:
        return {"(flags)": flags}  # compared as written; `tools results` refuses them
    given, index = {}, 0
    while index < len(tokens):
        token, index = tokens[index], index + 1
        if not _an_option(token):
            given["(arguments)"] = (*given.get("(arguments)", ()), token)
            continue
        name, equals, inline = token.partition("=")
        option = options.get(name)
        values = [inline] if equals else []
        if not equals and (option is None or option.sets is None):
            while index < len(tokens) and not _an_option(tokens[index]):
                values.append(tokens[index])
                index += 1
        dest = option.dest if option else name.lstrip("-").replace("-", "_")
        if not values:
            given[dest] = option.sets if option and option.sets is not None else True
        elif len(values) == 1 and not (option and option.many):
            given[dest] = value_of(values[0])
        else:
            given[dest] = tuple(value_of(v) for v in values)
    return given
