"""The one region parser: a MyST chapter -> its declared files and its named code regions.

Syntax: tools/README.md. Fences are found with markdown-it-py (the parser myst-parser and
jupytext use), so nesting and fence lengths follow CommonMark exactly; the option block of a
`{code-cell}` is YAML, parsed the way jupytext parses it.
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from tools.errors import UserError, UserErrors, read_text
from tools.fences import MARKDOWN, check_fences
from tools.fingerprint import fingerprint, normalize

REGION_ID = re.compile(r"^(?P<file>[A-Za-z0-9_.\-]+)#(?P<name>[A-Za-z0-9_\-]+)$")
SHORT_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")  # the FILE part of a region id
SLUG = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._\-]*$")  # it names a folder and a file: no slashes
# Line ends exactly as markdown-it counts them (\r\n, \r or \n). str.splitlines() would also
# split at form feeds and U+2028, and every line number after one would be off.
_LINE = re.compile(r"[^\r\n]*(?:\r\n|\r|\n)|[^\r\n]+\Z")


@dataclass
class Region:
    file: str  # short file name, e.g. "bc.py"
    name: str  # e.g. "setup"
    text: str  # normalized body
    lead: str | None
    fence_line: int  # 1-based line of the opening fence
    body_start: int  # 0-based index of the first body line (after options)
    body_end: int  # 0-based index of the closing fence line (exclusive end of body)

    @property
    def id(self) -> str:
        return f"{self.file}#{self.name}"

    @property
    def digest(self) -> str:
        return fingerprint(self.text)


@dataclass
class FileDecl:
    name: str  # short name, e.g. "ex1.py"
    path: str  # repo-relative POSIX path
    line: int  # front-matter line of the declaration
    base: str | None = None  # `from:` for a derived file
    order: list[str] | None = None  # `regions:` entries as written
    order_lines: list[int] = field(default_factory=list)


@dataclass
class Chapter:
    path: Path  # absolute
    rel: str  # repo-relative POSIX path
    slug: str | None
    files: dict[str, FileDecl]
    regions: dict[str, Region]  # by id, in chapter order
    runs: dict
    lines: list[str]  # the source, split with line ends kept

    @property
    def root(self) -> Path:
        """The repo the chapter is in (its path minus its repo-relative path)."""
        return self.path.parents[len(Path(self.rel).parts) - 1]

    def regions_of(self, file: str) -> list[Region]:
        return [r for r in self.regions.values() if r.file == file]

    def file_plan(self, file: str) -> list[Region]:
        """The regions a tangled file is made of, in file order (noweb-style reuse resolved)."""
        return _resolve_plan(self, self.files[file])


def find_chapters(root: Path) -> list[Path]:
    return sorted(
        p for p in (root / "chapters").rglob("*.md") if p.is_file()
    )  # a folder named x.md is no chapter


def parse_chapter(path: Path, root: Path, text: str | None = None) -> Chapter:
    """Parse one chapter (from disk, or `text` for it). Raises UserError (`file:LINE: message`)."""
    if not path.resolve().is_relative_to(
        root.resolve()
    ):  # a link out of the repo: its files name no repo path
        raise UserError(
            _unresolved_rel(path, root),
            None,
            "is a link to a file outside the repo; a chapter must live in the repo (copy it in)",
        )
    path = path.resolve()
    rel = _rel(path, root)
    if text is None:
        text = read_text(path, rel)
    lines = split_lines(text)
    tokens = MARKDOWN.parse(text)

    front = {}
    front_nodes = None
    for token in tokens:
        if token.type == "front_matter":
            try:
                front = yaml.safe_load(token.content) or {}
                front_nodes = yaml.compose(token.content)
            except yaml.YAMLError as error:
                mark = getattr(error, "problem_mark", None)
                raise UserError(
                    rel, (mark.line + 2) if mark else 1, f"front matter is not valid YAML: {error}"
                ) from None
            if not isinstance(front, dict):
                raise UserError(rel, 1, "front matter must be a mapping")
            break
    _check_notebook_keys(front, front_nodes, rel)
    meta = front.get("zero2robot") or {}
    if not isinstance(meta, dict):
        raise UserError(
            rel, _key_line(front_nodes, ["zero2robot"]), "`zero2robot` must be a mapping"
        )
    files = _parse_files(meta.get("files") or {}, front_nodes, rel, root)

    regions: dict[str, Region] = {}
    for token in tokens:
        if token.type in ("fence", "colon_fence"):
            _check_terminated(token, lines, rel)
    check_fences(text, rel, tokens=tokens)
    for token in tokens:
        if token.type not in ("fence", "colon_fence"):
            continue
        is_code_cell = token.info.strip().split(" ")[0] == "{code-cell}"
        if token.type == "colon_fence" or token.level > 0:
            if re.search(
                r"^\s*(`{3,}|~{3,})\{code-cell\}[^\n]*\n(\s*:[^\n]*\n)*\s*:region:",
                token.content,
                re.M,
            ) or (is_code_cell and ":region:" in token.content):
                raise UserError(
                    rel,
                    token.map[0] + 1,
                    "a region cell must sit at the top level of the page "
                    "(not inside a list, quote or directive)",
                )
            continue
        if not is_code_cell:
            continue
        region = _parse_region_cell(token, lines, rel, files)
        if region is None:
            continue
        if region.id in regions:
            first = regions[region.id].fence_line
            raise UserError(
                rel,
                region.fence_line,
                f"duplicate region {region.id} (first defined at line {first})",
            )
        regions[region.id] = region

    runs = _parse_runs(meta.get("runs") or {}, front_nodes, rel, files, root)
    slug = meta.get("slug")
    if slug is not None and not (isinstance(slug, str) and SLUG.match(slug)):
        raise UserError(
            rel,
            _key_line(front_nodes, ["zero2robot", "slug"]),
            f"slug {slug!r} must be a name made "
            "of letters, digits, '.', '_' and '-' (it names results/<slug>/ and notebooks/<slug>.ipynb)",
        )
    chapter = Chapter(path, rel, slug, files, regions, runs, lines)
    for decl in files.values():
        _resolve_plan(chapter, decl)  # validates every reference now, before anything is written
    return chapter


def _check_notebook_keys(front: dict, nodes, rel: str) -> None:
    """The front matter's notebook keys, as jupytext, myst-nb and nbformat need them."""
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


def split_lines(text: str) -> list[str]:
    """The text's lines with their line ends kept, numbered the way the markdown parser numbers them."""
    return _LINE.findall(text)


def _unresolved_rel(path: Path, root: Path) -> str:
    try:
        return path.absolute().relative_to(root.absolute()).as_posix()
    except ValueError:
        return str(path)


def _rel(path: Path, root: Path) -> str:
    try:
        return path.resolve().relative_to(root.resolve()).as_posix()
    except ValueError:
        return str(path)


def _check_terminated(token, lines: list[str], rel: str) -> None:
    close = token.map[1] - 1
    marker = token.markup
    closing = lines[close].strip() if close > token.map[0] and close < len(lines) else ""
    if not (closing and set(closing) == {marker[0]} and len(closing) >= len(marker)):
        raise UserError(
            rel, token.map[0] + 1, f"unterminated fence: `{marker}` opened here is never closed"
        )


def _parse_region_cell(
    token, lines: list[str], rel: str, files: dict[str, FileDecl]
) -> Region | None:
    start = token.map[0] + 1  # first line inside the fence
    end = token.map[1] - 1  # the closing fence line
    options, body_start = _cell_options(lines, start, end, rel)
    if "region" not in options:
        return None
    region_id = options["region"]
    match = REGION_ID.match(str(region_id))
    if not match:
        raise UserError(
            rel,
            token.map[0] + 1,
            f"bad region id {region_id!r}: expected FILE#NAME, e.g. bc.py#setup",
        )
    if match["file"] not in files:
        declared = ", ".join(files) or "none"
        raise UserError(
            rel,
            token.map[0] + 1,
            f"region {region_id} belongs to undeclared file {match['file']!r} "
            f"(declared in front matter zero2robot.files: {declared})",
        )
    lead = options.get("lead")
    if lead is not None and not isinstance(lead, str):
        raise UserError(
            rel,
            token.map[0] + 1,
            f"region {region_id}: `:lead:` must be a sentence (quote it if it contains ': ')",
        )
    _refuse_fence_lines(lines, body_start, end, rel, region_id, token.markup)
    text = normalize("".join(lines[body_start:end]))
    if not text:
        raise UserError(rel, token.map[0] + 1, f"region {region_id} is empty")
    return Region(match["file"], match["name"], text, lead, token.map[0] + 1, body_start, end)


def _refuse_fence_lines(
    lines: list[str], start: int, end: int, rel: str, region_id: str, marker: str
) -> None:
    """A region never holds a line that could be its own fence (MARKER's character, at least as many):
    one there means its closing fence went missing (deleted, or indented with a tab so it no longer
    closes), and the prose and fences after it became code. A longer fence may hold a shorter one."""
    fence_line = re.compile(rf"^[ \t]*{re.escape(marker[0])}{{{len(marker)},}}")
    for index in range(start, end):
        if fence_line.match(lines[index]):
            raise UserError(
                rel,
                index + 1,
                f"region {region_id} contains a fence line ({lines[index].strip()!r}): "
                "is the fence that should close it above missing, or indented? (code that needs such "
                "a line cannot be a region)",
            )


def _cell_options(lines: list[str], start: int, end: int, rel: str) -> tuple[dict, int]:
    """The cell's option block (`:key: value` lines or a `---` YAML block) and where the body starts."""
    index = start
    if index < end and lines[index].strip() == "---":
        close = next((i for i in range(index + 1, end) if lines[i].strip().startswith("---")), None)
        if close is None:
            raise UserError(rel, index + 1, "cell options block opened with `---` is never closed")
        block, index = "".join(lines[index + 1 : close]), close + 1
    else:
        option_lines = []
        while index < end and lines[index].lstrip().startswith(":"):
            option_lines.append(lines[index].lstrip()[1:])
            index += 1
        block = "".join(option_lines)
    try:
        options = yaml.safe_load(block) or {} if block.strip() else {}
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        line = start + 1 + (mark.line if mark else 0)
        problem = getattr(error, "problem", None) or "invalid YAML"
        raise UserError(
            rel,
            line,
            f"cell options are YAML and this is not ({problem}); quote a value that contains ': '",
        ) from None
    if not isinstance(options, dict):
        raise UserError(rel, start + 1, "cell options must be `:key: value` lines")
    return options, index


def _key_line(nodes, keys: list) -> int:
    """1-based chapter line of a front-matter key (the front matter's YAML starts on line 2)."""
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


def _parse_files(raw, nodes, rel: str, root: Path) -> dict[str, FileDecl]:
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
        if not isinstance(spec, dict) or not isinstance(spec.get("path"), str):
            raise UserError(rel, line, f"file {name}: give a repo path, or a mapping with `path:`")
        unknown = set(spec) - {"path", "from", "regions"}
        if unknown:
            raise UserError(
                rel, line, f"file {name}: unknown key(s) {', '.join(sorted(map(str, unknown)))}"
            )
        if not (isinstance(name, str) and SHORT_NAME.match(name)):
            raise UserError(
                rel, line, f"file name {name!r}: use letters, digits, '.', '_' and '-' (e.g. bc.py)"
            )
        path = spec["path"]
        if "\0" in path or not path.strip():
            raise UserError(rel, line, f"file {name}: {path!r} is not a usable path")
        target = (root / path).resolve()
        if Path(path).is_absolute() or not target.is_relative_to(root.resolve()):
            raise UserError(rel, line, f"file {name}: target path {path} is outside the repo")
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
        if spec.get("from") is not None and not isinstance(spec["from"], str):
            raise UserError(
                rel, line, f"file {name}: `from:` must name one declared file, e.g. `from: bc.py`"
            )
        if target.is_relative_to((root / "chapters").resolve()):
            raise UserError(
                rel, line, f"file {name}: target path {path} is inside chapters/ (the sources)"
            )
        posix = target.relative_to(root.resolve()).as_posix()
        if posix in seen_paths:
            raise UserError(
                rel, line, f"file {name}: path {path} is already the target of {seen_paths[posix]}"
            )
        seen_paths[posix] = name
        order = spec.get("regions")
        if order is not None and not (
            isinstance(order, list) and all(isinstance(o, str) for o in order)
        ):
            raise UserError(rel, line, f"file {name}: `regions` must be a list of region names")
        files[name] = FileDecl(
            name, posix, line, spec.get("from"), order, _value_lines(nodes, where + ["regions"])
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


def _parse_runs(raw, nodes, rel: str, files: dict[str, FileDecl], root: Path) -> dict:
    """`runs: {NAME: {script: FILE, flags: "...", keep: [FILE, ...], uses: [FILE, ...], cpus: N}}`.

    script: a short name declared under `files`, or the repo path of a Python file (a module the
    chapter does not tangle, e.g. curriculum/common/envs/pusht/evaluate_expert.py); flags: one
    string; keep: the run's own output files to commit next to metrics.json; uses: scripts the
    run starts as subprocesses (short names or repo paths), recorded and checked like the script;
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
        if not (isinstance(name, str) and SLUG.match(name)):
            raise UserError(
                rel,
                line,
                f"run name {name!r}: use letters, digits, '.', '_' and '-' (it names a folder)",
            )
        if not isinstance(spec, dict) or set(spec) - {"script", "flags", "keep", "uses", "cpus"}:
            raise UserError(
                rel,
                line,
                f'run {name}: give {{script: FILE, flags: "..."}} '
                "(and optionally keep: [FILE, ...], uses: [FILE, ...], cpus: N)",
            )
        _run_file(spec.get("script"), files, root, rel, line, f"run {name}: script")
        uses = spec.get("uses", [])
        if not (isinstance(uses, list) and uses):
            if "uses" in spec:
                raise UserError(
                    rel, line, f"run {name}: `uses` must be a list of files, e.g. [bc.py]"
                )
        for item in uses:
            _run_file(item, files, root, rel, line, f"run {name}: uses entry")
        if not isinstance(spec.get("flags", ""), str):
            raise UserError(rel, line, f'run {name}: `flags` must be one string, e.g. "--seed 0"')
        cpus = spec.get("cpus", 1)
        if isinstance(cpus, bool) or not isinstance(cpus, int) or cpus < 1:
            raise UserError(
                rel, line, f"run {name}: `cpus` must be a whole number >= 1, not {cpus!r}"
            )
        _check_keep(
            spec.get("keep", []), _key_line(nodes, ["zero2robot", "runs", name, "keep"]), rel, name
        )
    return raw


def _run_file(ref, files: dict[str, FileDecl], root: Path, rel: str, line: int, what: str) -> str:
    """The repo path a run's `script`/`uses` entry names: a declared short name, or a repo .py path."""
    if isinstance(ref, str) and ref in files:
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
        f"{what} {ref!r} is not a file declared under zero2robot.files, nor a "
        "repo path of a Python file (e.g. curriculum/common/envs/pusht/evaluate_expert.py)",
    )


def run_script(chapter: "Chapter", name: str) -> str:
    """Repo path of run NAME's script (validated when the chapter was parsed)."""
    return _run_file(chapter.runs[name]["script"], chapter.files, chapter.root, chapter.rel, 0, "")


def run_uses(chapter: "Chapter", name: str) -> list[str]:
    """Repo paths of the scripts run NAME starts as subprocesses (its `uses:`)."""
    return [
        _run_file(u, chapter.files, chapter.root, chapter.rel, 0, "")
        for u in chapter.runs[name].get("uses", [])
    ]


def _check_keep(keep, line: int, rel: str, run: str) -> None:
    """`keep:` lists files the run writes under its --out, as relative paths that stay inside it."""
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
                f"run {run}: keep entry {item!r} must be a plain relative path inside the "
                "run's --out (no '..', no leading '/')",
            )
        if item in ("metrics.json", "provenance.json"):
            raise UserError(
                rel, line, f"run {run}: keep entry {item!r} is always written; leave it out"
            )
    if len(set(keep)) != len(keep):
        raise UserError(rel, line, f"run {run}: `keep` lists a file twice")


def _resolve_plan(chapter: Chapter, decl: FileDecl) -> list[Region]:
    own = {r.name: r for r in chapter.regions_of(decl.name)}
    rel = chapter.rel
    if decl.base is None:
        if not own:
            raise UserError(rel, decl.line, f"file {decl.name} is declared but has no regions")
        return list(own.values())
    base = {r.name: r for r in chapter.regions_of(decl.base)}
    if decl.order is None:
        for region in own.values():
            if region.name not in base:
                raise UserError(
                    rel,
                    region.fence_line,
                    f"{region.id} replaces no region of {decl.base}; to add it, "
                    f"list {decl.name}'s order under `regions:` in the front matter",
                )
        return [own.get(name, region) for name, region in base.items()]
    plan, used = [], set()
    for i, entry in enumerate(decl.order):
        line = decl.order_lines[i] if i < len(decl.order_lines) else decl.line
        match = REGION_ID.match(entry)
        if match:
            if entry not in chapter.regions:
                raise UserError(rel, line, f"file {decl.name}: reference to missing region {entry}")
            region = chapter.regions[entry]
        elif entry in own:
            region = own[entry]
        elif entry in base:
            region = base[entry]
        else:
            raise UserError(
                rel,
                line,
                f"file {decl.name}: reference to missing region {entry} "
                f"(neither {decl.name}#{entry} nor {decl.base}#{entry} exists)",
            )
        if region.id in used:
            raise UserError(rel, line, f"file {decl.name}: region {region.id} listed twice")
        used.add(region.id)
        plan.append(region)
    for region in own.values():
        if region.id not in used:
            raise UserError(
                rel, region.fence_line, f"{region.id} is not in {decl.name}'s `regions:` list"
            )
    return plan


def load_chapters(root: Path) -> list[Chapter]:
    """Parse every chapter; report the errors of all chapters at once."""
    chapters, errors = [], []
    for path in find_chapters(root):
        try:
            chapters.append(parse_chapter(path, root))
        except UserError as error:
            errors.append(error)
    if errors:
        raise UserErrors(errors)
    return chapters
