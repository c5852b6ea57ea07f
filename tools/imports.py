"""Which repo code and data a script uses: its import closure, found by static analysis.

`python -m tools results` records it in provenance.json (`code`, `data_files`); `check`
compares each run's record with the closure of its script now. One walk, used by both.
"""

import ast
import functools
from pathlib import Path

from tools.errors import read_text
from tools.fingerprint import parsed

# the repo's importable package (scripts put the repo root on sys.path)
REPO_PACKAGE = "curriculum"


def local_modules(root: Path, script: str, memo: dict | None = None) -> list[str]:
    """The script and every repo module it imports, directly or not (repo-relative POSIX
    paths, sorted).

    Package `__init__.py` files count: importing `a.b.c` runs `a/__init__.py` and
    `a/b/__init__.py`. A plain `import helper` of a file next to the script counts too
    (the script's folder is sys.path[0]). memo (optional, a dict the caller keeps for
    one look at an unchanging tree, as the checker does for every run) remembers where
    each imported name was found.
    """
    root = root.resolve()
    script_dir = (root / script).parent
    memo = {} if memo is None else memo
    found, todo = set(), [script]
    while todo:
        rel = todo.pop()
        if rel in found:
            continue
        found.add(rel)
        for name in module_facts(read_text(root / rel, rel), rel)[0]:
            if (script_dir, name) not in memo:
                memo[script_dir, name] = [
                    path.relative_to(root).as_posix()
                    for path in module_files(root, script_dir, name)
                ]
            todo += memo[script_dir, name]
    return sorted(found)


def data_files(root: Path, modules: list[str]) -> list[str]:
    """Data files the modules read: a string literal in a module that names a file next
    to it (`Path(__file__).with_name("pusht.xml")`), other than Python and Markdown.
    Over-approximates like the import walk: a named file that is never opened still
    counts."""
    found = set()
    for rel in modules:
        folder = (root / rel).parent
        for name in module_facts(read_text(root / rel, rel), rel)[1]:
            if (
                not name
                or len(name) > 200
                or "\n" in name
                or name.startswith("/")
                or ".." in name.split("/")
                or Path(name).suffix in ("", ".py", ".md")
            ):
                continue
            try:
                path = (folder / name).resolve()
            except (OSError, ValueError):
                continue
            if path.is_file() and path.is_relative_to(root.resolve()):
                found.add(path.relative_to(root.resolve()).as_posix())
    return sorted(found)


def imported_names(tree, package: str) -> list[str]:
    """Dotted names an import statement may load: `from a.b import c` may load a.b and
    a.b.c. TREE is a module's AST, or the list of its nodes (ast.walk's, walked once by
    the caller).
    """
    names = []
    for node in ast.walk(tree) if isinstance(tree, ast.AST) else tree:
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolved against the importing module's package
                parts = package.split(".") if package else []
                parts = (
                    parts[: len(parts) - (node.level - 1)] if node.level > 1 else parts
                )
                base = ".".join(parts + ([node.module] if node.module else []))
            names += [base] + [
                f"{base}.{alias.name}" for alias in node.names if alias.name != "*"
            ]
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            # importlib.import_module("a.b") with a literal name
            names.append(node.args[0].value)
    return [n for n in names if n]


def package_of(rel: str) -> str:
    """The dotted package a repo file belongs to (for its relative imports)."""
    # a/b/c.py and a/b/__init__.py both belong to a.b
    return ".".join(Path(rel).parts[:-1])


def module_files(root: Path, script_dir: Path, name: str) -> list[Path]:
    """The repo files importing `name` runs: each package's __init__.py on the way, then
    the module."""
    parts = name.split(".")
    bases = [root] if parts[0] == REPO_PACKAGE else []
    if (script_dir / f"{parts[0]}.py").is_file() or (script_dir / parts[0]).is_dir():
        bases.insert(0, script_dir)  # sys.path[0] wins over the repo root
    for base in bases:
        files = []
        for depth in range(1, len(parts) + 1):
            stem = base.joinpath(*parts[:depth])
            if (stem / "__init__.py").is_file():
                files.append(stem / "__init__.py")
            elif stem.with_suffix(".py").is_file():
                files.append(stem.with_suffix(".py"))
                break
            # a name defined inside a module (`from a import function`)
            elif not stem.is_dir():
                break
        if files:
            return files
    return []


@functools.lru_cache(maxsize=512)
def module_facts(source: str, rel: str) -> tuple[list[str], list[str]]:
    """(names its imports may load, its string literals) of one module's source;
    remembered per source text, since every run of a chapter walks the same modules.
    Raises SyntaxError.
    """
    try:
        # the same tree the code fingerprint reads
        nodes = list(ast.walk(parsed(source)))
    except SyntaxError:
        ast.parse(source, filename=rel)  # raise it again, naming the file
        raise
    constants = [
        n.value
        for n in nodes
        if isinstance(n, ast.Constant) and isinstance(n.value, str)
    ]
    return imported_names(nodes, package_of(rel)), constants
