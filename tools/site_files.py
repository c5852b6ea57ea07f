"""The files a built site serves that are derived from the repo, compared with what a
build makes now.

- `_static/<name>` for every file of book/_static/ (the book's own CSS and JS);
- the playground's page code (`_static/playground/*.js|css`, from web/src/), its vendor
  builds (from web/node_modules/) and `pusht.xml` (the very model Python loads);
- per playground, `policy.onnx` (the run's kept file; a teleop playground has none) and
  `config.json`, and the playground's HTML on the page: the poster, its caption and the
  status line with the run's success rate.

- every pre-compressed copy (`X.gz`, `X.br`: book/_ext/precompress.py) unpacks to the
  file `X` beside it, since a host serving them sends the copy in its place.

The playground's HTML and config are recomputed by the extension's own `render`
(book/_ext/playground.py: the poster is a Python rollout of the policy), so nothing here
describes them a second time. Used by `check --html`.
"""

import importlib.util
import json
import sys
from pathlib import Path

from tools import directives
from tools.chapter import Chapter
from tools.errors import UserError

BUILD = "make book"
EXTENSION = Path("book/_ext/playground.py")
PRECOMPRESS = Path("book/_ext/precompress.py")


def _extension(root: Path):
    """The book's playground extension, loaded from ROOT (it imports the repo's
    PushTEnv)."""
    name = "zero2robot_playground_ext"
    if name in sys.modules and Path(sys.modules[name].__file__) == root / EXTENSION:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, root / EXTENSION)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _same_bytes(source: Path, served: Path, html_dir: Path) -> str | None:
    rel = served.relative_to(html_dir).as_posix()
    if not served.is_file():
        return (
            f"{html_dir}/{rel}: not in the built site, but the build copies it; fix:"
            f" `{BUILD}`"
        )
    if not source.is_file() or served.read_bytes() != source.read_bytes():
        return (
            f"{html_dir}/{rel}: differs from {source} it is copied from (edited in the"
            f" site, or built from another version); fix: `{BUILD}`"
        )
    return None


def check_static(root: Path, html_dir: Path) -> list[str]:
    """book/_static/* as the site serves them."""
    folder = root / "book" / "_static"
    found = [
        _same_bytes(path, html_dir / "_static" / path.relative_to(folder), html_dir)
        for path in sorted(folder.rglob("*"))
        if path.is_file()
    ]
    return [problem for problem in found if problem]


def check_copies(root: Path, html_dir: Path) -> list[str]:
    """Each `X.gz` (and `X.br`) that book/_ext/precompress.py writes is X's bytes,
    packed (a copy left from another build, or X edited after it, would be what readers
    get). A repo without that extension ships no copies to check."""
    if not (root / PRECOMPRESS).is_file():
        return []
    spec = importlib.util.spec_from_file_location(
        "zero2robot_precompress_ext", root / PRECOMPRESS
    )
    precompress = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(precompress)
    failures = []
    for suffix in precompress.ENCODINGS:
        for copy in sorted(html_dir.rglob(f"*{suffix}")):
            served = copy.with_name(copy.name[: -len(suffix)])
            if served.suffix.lower() not in precompress.COMPRESSIBLE:
                continue  # a file of its own (the code archive), not a copy
            rel = copy.relative_to(html_dir).as_posix()
            if not served.is_file():
                failures.append(
                    f"{html_dir}/{rel}: a pre-compressed copy of a file the site does"
                    f" not have; fix: `{BUILD}` into a fresh folder"
                )
            elif precompress.unpacked(copy) != served.read_bytes():
                failures.append(
                    f"{html_dir}/{rel}: does not unpack to {served.name} beside it (a"
                    f" host serving copies would send other bytes); fix: `{BUILD}`"
                )
    return failures


def check_playgrounds(
    root: Path, chapter: Chapter, html_dir: Path, page: Path, html: str
):
    """Each playground of the chapter: its HTML on the page, config.json, policy.onnx,
    and the page code, vendor builds and model it loads."""
    found = [
        (block, parsed)
        for block, parsed, _ in directives.walk("".join(chapter.lines), chapter.rel)
        if block.name == "playground"
    ]
    if not found:
        return []
    try:
        extension = _extension(root)
    except Exception as error:  # the build fails on it too; say what, in one line
        return [
            f"{root / EXTENSION}: cannot load it to compare the playground: {error}"
        ]
    failures = []
    # what the build copies into the site (book/_ext/playground_assets.py)
    assets = extension.playground_assets
    out = html_dir / assets.STATIC_DIR
    copies = [(root / assets.WEB / "src" / name, out / name) for name in assets.SOURCES]
    modules = root / assets.WEB / "node_modules"
    copies += [
        (modules / rel, out / "vendor" / name) for name, rel in assets.VENDOR.items()
    ]
    copies.append((Path(extension.pusht_env.XML_PATH), out / "pusht.xml"))
    for block, parsed in found:
        try:
            shown = extension.render(root, chapter, parsed.options, block.line)
        except UserError as error:
            failures.append(str(error))
            continue
        where = f"the playground at {chapter.rel}:{block.line}"
        if shown["html"] not in html:
            failures.append(
                f"{page}: {where} is not what the build renders now (its poster,"
                " caption or status line, with the run's success rate, differ); fix:"
                f" `{BUILD}`"
            )
        if shown["policy"] is not None:  # a teleop playground runs none
            copies.append((Path(shown["policy"]), out / chapter.slug / "policy.onnx"))
        config = out / chapter.slug / "config.json"
        wanted = json.dumps(shown["config"], indent=1)
        if not config.is_file() or config.read_text(encoding="utf-8") != wanted:
            failures.append(
                f"{config}: not the config.json the build writes now for {where}"
                f" (edited, or from other results or another PushTEnv); fix: `{BUILD}`"
            )
    failures += [p for p in (_same_bytes(s, d, html_dir) for s, d in copies) if p]
    return failures
