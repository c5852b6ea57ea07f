"""A chapter's front matter: the notebook keys, and the `zero2robot` declarations (slug,
files, runs) with the line of each key, for `file:LINE` errors.

tools/chapter.py parses the page and calls these; the syntax is tools/README.md's "Front
matter".
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from tools.errors import UserError

SHORT_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")  # the FILE part of a region id
# it names a folder and a file: no slashes
SLUG = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._\-]*$")


@dataclass
class FileDecl:
    name: str  # short name, e.g. "ex1.py"
    # repo-relative POSIX path; None for a view (`from:` and no `path:`): a file shown
    # and fingerprinted on the page, never written (a solution a line away from its
    # exercise)
    path: str | None
    line: int  # front-matter line of the declaration
    base: str | None = None  # `from:` for a derived file
    order: list[str] | None = None  # `regions:` entries as written
    order_lines: list[int] = field(default_factory=list)


def read_front_matter(tokens, rel: str) -> tuple[dict, object]:
    """(the front matter as a dict, its YAML nodes for line numbers); ({}, None) without
    one."""
    for token in tokens:
        if token.type != "front_matter":
            continue
        try:
            front = yaml.safe_load(token.content) or {}
            nodes = yaml.compose(token.content)
        except yaml.YAMLError as error:
            mark = getattr(error, "problem_mark", None)
            raise UserError(
                rel,
                (mark.line + 2) if mark else 1,
                f"front matter is not valid YAML: {error}",
            ) from None
        if not isinstance(front, dict):
            raise UserError(rel, 1, "front matter must be a mapping")
        return front, nodes
    return {}, None


def zero2robot_meta(front: dict, nodes, rel: str, chapter: bool = False) -> dict:
    """The `zero2robot` mapping (empty when absent), after the notebook keys are
    checked (a CHAPTER must have its kernelspec; a book page need not)."""
    _check_notebook_keys(front, nodes, rel, chapter)
    meta = front.get("zero2robot") or {}
    if not isinstance(meta, dict):
        raise UserError(
            rel, _key_line(nodes, ["zero2robot"]), "`zero2robot` must be a mapping"
        )
    return meta


def parse_slug(meta: dict, nodes, rel: str) -> str | None:
    """`slug`: the chapter's name in results/<slug>/ and notebooks/<slug>.ipynb."""
    slug = meta.get("slug")
    if slug is not None:
        line = _key_line(nodes, ["zero2robot", "slug"])
        why = "it names results/<slug>/ and notebooks/<slug>.ipynb"
        _check_name(slug, SLUG, rel, line, "slug", why)
    return slug


def _check_name(name, pattern, rel: str, line: int, what: str, why: str) -> None:
    """Refuse a declared name (slug, file or run) that is not a string ``pattern``
    matches, with why the name is held to it."""
    if not (isinstance(name, str) and pattern.match(name)):
        raise UserError(
            rel, line, f"{what} {name!r}: use letters, digits, '.', '_' and '-' ({why})"
        )


def slug_line(nodes) -> int:
    """The line of `zero2robot.slug` (1 without one)."""
    return _key_line(nodes, ["zero2robot", "slug"])


def _check_notebook_keys(front: dict, nodes, rel: str, chapter: bool) -> None:
    """The front matter's notebook keys, as jupytext, myst-nb and nbformat need them."""
    if chapter and "kernelspec" not in front:
        # without it myst-nb reads the page as plain Markdown, whose code cells are no
        # cells (no region panels), and jupytext writes a notebook with no kernel
        raise UserError(
            rel,
            1,
            "the front matter has no `kernelspec`, so the chapter is no notebook; add"
            " kernelspec: {name: python3, display_name: Python 3, language: python}",
        )
    for key in ("jupytext", "kernelspec"):
        if key in front and not isinstance(front[key], dict):
            raise UserError(rel, _key_line(nodes, [key]), f"`{key}` must be a mapping")
    kernelspec = front.get("kernelspec")
    if kernelspec is not None and not all(
        isinstance(kernelspec.get(k), str) for k in ("name", "display_name")
    ):
        raise UserError(
            rel,
            _key_line(nodes, ["kernelspec"]),
            "`kernelspec` needs `name` and `display_name` (e.g. python3 and Python 3)",
        )


def _key_line(nodes, keys: list) -> int:
    """1-based chapter line of a front-matter key (the front matter's YAML starts on
    line 2)."""
    node, line = nodes, 1
    for key in keys:
        if not isinstance(node, yaml.MappingNode):
            break
        for key_node, value_node in node.value:
            if key_node.value == key:
                node, line = value_node, key_node.start_mark.line + 2
                break
        else:
            break
    return line


def _value_lines(nodes, keys: list) -> list[int]:
    """Lines of the items of a front-matter sequence."""
    node = nodes
    for key in keys:
        if not isinstance(node, yaml.MappingNode):
            return []
        node = next((v for k, v in node.value if k.value == key), None)
    return (
        [item.start_mark.line + 2 for item in node.value]
        if isinstance(node, yaml.SequenceNode)
        else []
    )


def parse_files(raw, nodes, rel: str, root: Path) -> dict[str, FileDecl]:
    if not isinstance(raw, dict):
        raise UserError(
            rel,
            _key_line(nodes, ["zero2robot", "files"]),
            "`files` must map short names to repo paths",
        )
    files: dict[str, FileDecl] = {}
    seen_paths: dict[str, str] = {}
    for name, spec in raw.items():
        where = ["zero2robot", "files", name]
        line = _key_line(nodes, where)
        if isinstance(spec, str):
            spec = {"path": spec}
        is_view = isinstance(spec, dict) and "path" not in spec and "from" in spec
        if not isinstance(spec, dict) or not (
            is_view or isinstance(spec.get("path"), str)
        ):
            raise UserError(
                rel,
                line,
                f"file {name}: give a repo path, or a mapping with `path:` (or, for a "
                "view shown only on the page, `from:` without `path:`)",
            )
        unknown = set(spec) - {"path", "from", "regions"}
        if unknown:
            raise UserError(
                rel,
                line,
                f"file {name}: unknown key(s) {', '.join(sorted(map(str, unknown)))}",
            )
        _check_name(name, SHORT_NAME, rel, line, "file name", "e.g. bc.py")
        if spec.get("from") is not None and not isinstance(spec["from"], str):
            raise UserError(
                rel,
                line,
                f"file {name}: `from:` must name one declared file, e.g. `from: bc.py`",
            )
        order = spec.get("regions")
        if order is not None and not (
            isinstance(order, list) and all(isinstance(o, str) for o in order)
        ):
            raise UserError(
                rel, line, f"file {name}: `regions` must be a list of region names"
            )
        if is_view:
            files[name] = FileDecl(
                name,
                None,
                line,
                spec["from"],
                order,
                _value_lines(nodes, where + ["regions"]),
            )
            continue
        path = spec["path"]
        if "\0" in path or not path.strip():
            raise UserError(rel, line, f"file {name}: {path!r} is not a usable path")
        target = (root / path).resolve()
        if Path(path).is_absolute() or not target.is_relative_to(root.resolve()):
            raise UserError(
                rel, line, f"file {name}: target path {path} is outside the repo"
            )
        if (
            target == root.resolve()
            or target.is_dir()
            or ".git" in target.relative_to(root.resolve()).parts
        ):
            raise UserError(
                rel,
                line,
                f"file {name}: target path {path} must name a file of the repo "
                "(not a folder, not inside .git)",
            )
        if target.is_relative_to((root / "chapters").resolve()):
            raise UserError(
                rel,
                line,
                f"file {name}: target path {path} is inside chapters/ (the sources)",
            )
        posix = target.relative_to(root.resolve()).as_posix()
        if posix in seen_paths:
            raise UserError(
                rel,
                line,
                f"file {name}: path {path} is already the target of"
                f" {seen_paths[posix]}",
            )
        seen_paths[posix] = name
        files[name] = FileDecl(
            name,
            posix,
            line,
            spec.get("from"),
            order,
            _value_lines(nodes, where + ["regions"]),
        )
    for decl in files.values():
        if decl.base is not None:
            if decl.base not in files:
                raise UserError(
                    rel,
                    decl.line,
                    f"file {decl.name}: `from: {decl.base}` names an undeclared file",
                )
            if files[decl.base].base is not None:
                raise UserError(
                    rel,
                    decl.line,
                    f"file {decl.name}: `from: {decl.base}` must name a plain file, "
                    "not another derived one",
                )
        elif decl.order is not None:
            raise UserError(
                rel,
                decl.line,
                f"file {decl.name}: `regions` is only for derived files (with `from:`)",
            )
    return files


def parse_runs(raw, nodes, rel: str, files: dict[str, FileDecl], root: Path) -> dict:
    """`runs: {NAME: {script: FILE, flags: "...", keep: [FILE, ...], uses: [FILE, ...],
    cpus: N}}`.

    script: a short name declared under `files`, or the repo path of a Python file (a
    module the chapter does not tangle, e.g.
    curriculum/common/envs/pusht/evaluate_expert.py); flags: one string; keep: the run's
    own output files to commit next to metrics.json; uses: scripts the run starts as
    subprocesses (short names or repo paths), recorded and checked like the script;
    cpus: the CPUs the run asks a cluster for (`tools results --cluster`; default 1).
    """
    if not isinstance(raw, dict):
        raise UserError(
            rel,
            _key_line(nodes, ["zero2robot", "runs"]),
            '`runs` must map run names to {script: FILE, flags: "..."}',
        )
    for name, spec in raw.items():
        line = _key_line(nodes, ["zero2robot", "runs", name])
        _check_name(name, SLUG, rel, line, "run name", "it names a folder")
        if not isinstance(spec, dict) or set(spec) - {
            "script",
            "flags",
            "keep",
            "uses",
            "cpus",
        }:
            raise UserError(
                rel,
                line,
                f'run {name}: give {{script: FILE, flags: "..."}} '
                "(and optionally keep: [FILE, ...], uses: [FILE, ...], cpus: N)",
            )
        run_file(spec.get("script"), files, root, rel, line, f"run {name}: script")
        uses = spec.get("uses", [])
        if not (isinstance(uses, list) and uses):
            if "uses" in spec:
                raise UserError(
                    rel,
                    line,
                    f"run {name}: `uses` must be a list of files, e.g. [bc.py]",
                )
        for item in uses:
            run_file(item, files, root, rel, line, f"run {name}: uses entry")
        if not isinstance(spec.get("flags", ""), str):
            raise UserError(
                rel, line, f'run {name}: `flags` must be one string, e.g. "--seed 0"'
            )
        cpus = spec.get("cpus", 1)
        if isinstance(cpus, bool) or not isinstance(cpus, int) or cpus < 1:
            raise UserError(
                rel,
                line,
                f"run {name}: `cpus` must be a whole number >= 1, not {cpus!r}",
            )
        _check_keep(
            spec.get("keep", []),
            _key_line(nodes, ["zero2robot", "runs", name, "keep"]),
            rel,
            name,
        )
    return raw


def run_file(
    ref, files: dict[str, FileDecl], root: Path, rel: str, line: int, what: str
) -> str:
    """The repo path a run's `script`/`uses` entry names: a declared short name, or a
    repo .py path."""
    if isinstance(ref, str) and ref in files:
        if files[ref].path is None:
            raise UserError(
                rel,
                line,
                f"{what} {ref!r} is a view shown on the page, not a file to run",
            )
        return files[ref].path
    if (
        isinstance(ref, str)
        and ref.endswith(".py")
        and "/" in ref
        and "\\" not in ref
        and "\0" not in ref
        and not ref.startswith("/")
        and not any(part in ("", ".", "..") for part in ref.split("/"))
    ):
        return ref  # whether it exists is for the runner and the checker to say
    raise UserError(
        rel,
        line,
        f"{what} {ref!r} is not a file declared under zero2robot.files, nor a repo path"
        " of a Python file (e.g. curriculum/common/envs/pusht/evaluate_expert.py)",
    )


def _check_keep(keep, line: int, rel: str, run: str) -> None:
    """`keep:` lists files the run writes under its --out, as relative paths that stay
    inside it."""
    if not (isinstance(keep, list) and all(isinstance(k, str) for k in keep)):
        raise UserError(
            rel,
            line,
            f"run {run}: `keep` must be a list of file names under the run's --out, "
            "e.g. [loss.svg]",
        )
    for item in keep:
        parts = item.split("/")
        if (
            not item
            or item.startswith("/")
            or "\\" in item
            or "\0" in item
            or any(part in ("", ".", "..") for part in parts)
        ):
            raise UserError(
                rel,
                line,
                f"run {run}: keep entry {item!r} must be a plain relative path inside"
                " the run's --out (no '..', no leading '/')",
            )
        if item in ("metrics.json", "provenance.json"):
            raise UserError(
                rel,
                line,
                f"run {run}: keep entry {item!r} is always written; leave it out",
            )
    if len(set(keep)) != len(keep):
        raise UserError(rel, line, f"run {run}: `keep` lists a file twice")
