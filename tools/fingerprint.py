"""Fingerprints of code: one function, used by every tool and the Sphinx extension.

No Sphinx import here: tangle, stitch and the checker must stay fast and standalone.
"""

import ast
import functools
import hashlib
import json
from pathlib import Path

SHORT_HEX = 10  # digits shown on the page and in tangled-file markers


def normalize(text: str) -> str:
    """LF line ends, trailing whitespace stripped, no leading/trailing blank lines, one
    final newline."""
    lines = [
        line.rstrip()
        for line in text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    ]
    while lines and not lines[0]:
        lines.pop(0)
    while lines and not lines[-1]:
        lines.pop()
    return "\n".join(lines) + "\n" if lines else ""


def fingerprint(text: str) -> str:
    """The full sha256 hex digest of a region's normalized text."""
    return hashlib.sha256(normalize(text).encode("utf-8")).hexdigest()


def short(digest: str) -> str:
    """The form a reader sees: `sha256:` + 10 hex digits + an ellipsis."""
    return f"sha256:{digest[:SHORT_HEX]}…"


def semantic_fingerprint(source: str) -> str:
    """sha256 of a Python module's AST with docstrings (and, by parsing, comments)
    removed.

    Results record this for the code that produced them: editing a comment or a
    docstring leaves a result fresh, changing logic makes it stale. Raises SyntaxError.
    Remembered per source text: every run's provenance records the same modules, and the
    checker reads each of them once per run (a cache keyed by content cannot go stale).
    """
    return _semantic_fingerprint(source)


@functools.lru_cache(maxsize=512)
def _semantic_fingerprint(source: str) -> str:
    tree, stripped = parsed(source), []
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (
            isinstance(
                node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)
            )
            and body
            and isinstance(body[0], ast.Expr)
            and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)
        ):
            stripped.append((node, body))
            node.body = body[1:] or [ast.Pass()]
    try:
        return (
            "ast-sha256:"
            + hashlib.sha256(ast.dump(tree, annotate_fields=False).encode()).hexdigest()
        )
    finally:  # the tree is shared (parsed): put the docstrings back
        for node, body in stripped:
            node.body = body


@functools.lru_cache(maxsize=512)
def parsed(source: str) -> ast.Module:
    """A module's AST, remembered per source text and shared by the code fingerprint and
    the import walk (tools/imports.py), which only read it. Raises SyntaxError."""
    return ast.parse(source)


def code_fingerprints(root: Path, files: list[str]) -> dict[str, str]:
    """What a results runner records in provenance.json["code"] (repo-relative path ->
    fingerprint)."""
    return {
        rel: semantic_fingerprint((root / rel).read_text(encoding="utf-8"))
        for rel in sorted(files)
    }


def file_fingerprint(path: Path) -> str:
    """What provenance records for a data file (e.g. pusht.xml): its normalized text's
    sha256 (line ends and trailing blanks do not count); a file that is not UTF-8 text:
    its bytes' sha256.
    """
    data = path.read_bytes()
    try:
        return "sha256:" + fingerprint(data.decode("utf-8"))
    except UnicodeDecodeError:
        return "sha256:" + hashlib.sha256(data).hexdigest()


def data_fingerprints(root: Path, files: list[str]) -> dict[str, str]:
    """What provenance.json["data_files"] records (repo-relative path ->
    file_fingerprint)."""
    return {rel: file_fingerprint(root / rel) for rel in sorted(files)}


def bytes_fingerprint(data: bytes) -> str:
    """What provenance.json["artifacts"] records for each file of a results folder:
    sha256 of its exact bytes, so any edit (a hand-changed value, even whitespace) is
    caught."""
    return "sha256:" + hashlib.sha256(data).hexdigest()


def artifact_fingerprint(path: Path) -> str:
    return bytes_fingerprint(path.read_bytes())


def dataset_fingerprint(folder: Path) -> str:
    """What provenance.json["inputs"] records for a dataset folder a run reads
    (outputs/pusht-demos): sha256 over each file's path inside the folder and its
    content. A JSON file counts as the data it parses to, keys sorted: LeRobot writes
    meta/stats.json's keys in an order that differs between two identical writes, so
    its bytes do not pin the data. Every other file counts byte for byte. Remembered
    while no file's size or mtime changes."""
    files = sorted(p for p in Path(folder).rglob("*") if p.is_file())
    stats = [p.stat() for p in files]
    signature = tuple(
        (p.relative_to(folder).as_posix(), st.st_size, st.st_mtime_ns)
        for p, st in zip(files, stats, strict=True)
    )
    return _dataset_fingerprint(str(Path(folder).resolve()), signature)


@functools.lru_cache(maxsize=16)
def _dataset_fingerprint(folder: str, signature: tuple) -> str:
    digest = hashlib.sha256()
    for rel, _, _ in signature:
        data = (Path(folder) / rel).read_bytes()
        if rel.endswith(".json"):
            try:
                data = json.dumps(json.loads(data), sort_keys=True).encode()
            except ValueError:  # not JSON after all: its bytes, like any other file
                pass
        digest.update(f"{rel}\0{hashlib.sha256(data).hexdigest()}\0".encode())
    return "dataset-sha256:" + digest.hexdigest()
