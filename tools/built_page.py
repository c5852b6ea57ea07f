"""The checker's reader of built pages: what a page built by `make book` shows, read
back from its HTML and compared with what the build would render now (region panels,
colophon, every value from results/). Used by `check --html`; never builds, never
writes.
"""

from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path

from tools import directives, results
from tools import page_contract as page
from tools.chapter import Chapter
from tools.errors import UserError, read_text
from tools.fingerprint import fingerprint, short

BUILD = "make book"


def page_path(html_dir: Path, chapter: Chapter) -> Path:
    return html_dir / (chapter.rel.removesuffix(".md") + ".html")


def check_page(
    root: Path, chapter: Chapter, html_dir: Path, stale_cache: dict | None = None
) -> list[str]:
    """2. rendered page <-> source: code read back from the HTML hashes to what the
    panel and source say."""
    if not chapter.regions and not _shows_results(chapter):
        return []
    page = page_path(html_dir, chapter)
    fix = f"fix: `{BUILD}`"
    if not page.is_file():
        return [f"{page}: page of {chapter.rel} not built; {fix}"]
    try:
        html_text = read_text(page, str(page))
        panels, colophon = read_page(html_text)
    except UserError as error:  # bytes that are not UTF-8: one line, not a traceback
        return [f"{error}; {fix}"]
    from tools import page_prose, site_files

    failures, seen = (
        check_page_values(root, chapter, page, html_text, stale_cache),
        set(),
    )
    failures += page_prose.check_prose(chapter, page, html_text)
    failures += page_prose.check_tables(chapter, page, html_text)
    failures += page_prose.check_plots(root, chapter, page, html_text, stale_cache)
    failures += site_files.check_playgrounds(root, chapter, html_dir, page, html_text)
    for panel in panels:
        digest = fingerprint(panel.code)
        source = chapter.regions.get(panel.region)
        if source is None:
            failures.append(
                f"{page}: panel {panel.region!r} is not a region of {chapter.rel};"
                f" {fix}"
            )
            continue
        seen.add(panel.region)
        if panel.shown != short(digest):
            failures.append(
                f"{page}: {panel.region}: panel code hashes to {short(digest)} but the"
                f" panel shows {panel.shown}; {fix}"
            )
        if digest != source.digest:
            failures.append(
                f"{page}: {panel.region}: page code {short(digest)} != source"
                f" {short(source.digest)} ({chapter.rel}:{source.fence_line}); {fix}"
            )
    for region_id, region in chapter.regions.items():
        if region_id not in seen:
            failures.append(
                f"{page}: {region_id} ({chapter.rel}:{region.fence_line}) is not shown"
                f" on the page; {fix}"
            )
    listed = dict(colophon)
    if colophon and len(listed) != len(colophon):
        failures.append(f"{page}: the colophon lists a region twice; {fix}")
    for region_id, region in chapter.regions.items():
        if region_id not in listed:
            failures.append(
                f"{page}: colophon does not list {region_id}; add ```{{colophon}}``` to"
                f" {chapter.rel} and `{BUILD}`"
            )
        elif listed[region_id] != short(region.digest):
            failures.append(
                f"{page}: colophon {region_id}: shows {listed[region_id]} != source "
                f"{short(region.digest)}; {fix}"
            )
    for region_id in set(listed) - set(chapter.regions):
        failures.append(
            f"{page}: colophon lists {region_id}, which is not a region of"
            f" {chapter.rel}; {fix}"
        )
    return failures


def _shows_results(chapter: Chapter) -> bool:
    try:
        return any(directives.result_references("".join(chapter.lines), chapter.rel))
    except UserError:
        return True  # let the page check report it


def check_page_values(
    root: Path,
    chapter: Chapter,
    page: Path,
    html_text: str,
    stale_cache: dict | None = None,
) -> list[str]:
    """2b. rendered page <-> results: every value the page shows from results/ ({result}
    roles and results-table cells, in page order, with their stale marks; predict
    answers) is what the references render to now. A value edited in the HTML, or a page
    built from other results, fails.
    """
    fix = f"fix: `{BUILD}`"
    text = "".join(chapter.lines)
    try:
        found, _ = directives.blocks(text)
        # chapter line -> RUN/KEY of a top-level predict's `:answer-from:`
        answers_from = {}
        literal = {}  # chapter line -> a top-level predict's `:answer:`
        tiers = expected_wallclock(root, chapter, found)
        for block in found:
            if block.name == "predict":
                parsed = _read(block, chapter)
                if "answer-from" in parsed.options:
                    answers_from[block.line] = parsed.options["answer-from"]
                elif "answer" in parsed.options:
                    literal[block.line] = parsed.options["answer"]
        references = sorted(
            directives.result_references(text, chapter.rel), key=lambda ref: ref[0]
        )
    except UserError as error:
        return [str(error)]
    expected, answers, cache = (
        [],
        {**literal},
        {} if stale_cache is None else stale_cache,
    )
    for line, ref_text in references:
        try:
            value, stale = results.resolve(root, chapter.slug, ref_text, cache)
        except results.MissingResult:
            return []  # check_references reports it
        if answers_from.get(line) == ref_text:
            answers[line] = value
        else:
            expected.append((line, ref_text.strip(), value, stale))
    shown, shown_answers, shown_tiers = read_values(html_text)
    failures = []
    if tiers is not None and shown_tiers != tiers:
        failures.append(
            f"{page}: the wall-clock tiers show {shown_tiers} but results/wallclock.csv"
            f" renders {tiers}; {fix}"
        )
    for (line, ref_text, value, stale), (page_value, page_stale) in zip(
        expected, shown, strict=False
    ):
        if page_value != value or page_stale != stale:
            failures.append(
                f"{page}: {ref_text} ({chapter.rel}:{line}) shows"
                f" {_shown(page_value, page_stale)} but renders to"
                f" {_shown(value, stale)} now; {fix}"
            )
    if len(shown) != len(expected):
        failures.append(
            f"{page}: shows {len(shown)} value(s) from results/ but {chapter.rel}"
            f" references {len(expected)}; {fix}"
        )
    wanted = [answers[line] for line in sorted(answers)]
    if shown_answers != wanted:
        failures.append(
            f"{page}: predict answers shown {shown_answers} != {wanted} from"
            f" {chapter.rel}; {fix}"
        )
    return failures


def expected_wallclock(root: Path, chapter: Chapter, found) -> list[str] | None:
    """Each top-level wallclock directive's tier lines as the page renders them ("t4:
    ~3.1 min (measured on MACHINE)"), in page order; None when results/wallclock.csv
    does not read (reported elsewhere).
    """
    from tools import book_config

    try:
        rows = results.read_wallclock(root)
        default_tiers = list(book_config.read(root)["zero2robot_tiers"])
    except UserError:
        return None
    lines = []
    for block in found:
        if block.name == "wallclock":
            parsed = _read(block, chapter)
            run, tiers = directives.wallclock_plan(parsed.options, default_tiers)
            lines += [
                f"{tier}:"
                f" {results.wallclock_entry(rows, chapter.slug or '', run, tier)[0]}"
                for tier in tiers
            ]
    return lines


def _shown(value: str, stale: bool) -> str:
    return repr(value) + (" (marked stale)" if stale else "")


class _ValueReader(HTMLParser):
    """The values a page renders from results/: `z2r-result` spans (a `z2r-stale` span
    after one marks it stale) and each predict box's `data-answer`."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.values: list[list] = []  # [text, stale]
        self.answers: list[str] = []
        self.tiers: list[str] = []  # each wall-clock tier's text
        self._depth = 0  # > 0 while inside a z2r-result span
        self._tier_depth = 0  # > 0 while inside a z2r-wallclock-tier item

    def handle_starttag(self, tag, attrs):
        attributes = dict(attrs)
        classes = set((attributes.get("class") or "").split())
        if self._depth:
            self._depth += tag not in _PageReader.VOID
        elif page.RESULT in classes:
            self.values.append(["", False])
            self._depth = 1
        elif page.STALE in classes and self.values:
            self.values[-1][1] = True
        if page.PREDICT_REVEAL in classes:
            self.answers.append(attributes.get(page.ANSWER) or "")
        if self._tier_depth:
            self._tier_depth += tag not in _PageReader.VOID
        elif page.WALLCLOCK_TIER in classes:
            self.tiers.append("")
            self._tier_depth = 1

    def handle_endtag(self, tag):
        if self._depth and tag not in _PageReader.VOID:
            self._depth -= 1
        if self._tier_depth and tag not in _PageReader.VOID:
            self._tier_depth -= 1

    def handle_data(self, data):
        if self._depth:
            self.values[-1][0] += data
        if self._tier_depth:
            self.tiers[-1] += data


def read_values(html: str) -> tuple[list[tuple[str, bool]], list[str], list[str]]:
    """([(value text, marked stale)] in page order, [predict answers], [wall-clock tier
    lines]) of a page."""
    reader = _ValueReader()
    reader.feed(html)
    reader.close()
    return (
        [tuple(value) for value in reader.values],
        reader.answers,
        [" ".join(t.split()) for t in reader.tiers],
    )


@dataclass
class Panel:
    region: str  # header text, e.g. "bc.py#setup"
    shown: str  # fingerprint text, e.g. "sha256:16c89e5949…"
    code: str  # the <pre> text, unescaped


class _PageReader(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.panels: list[Panel] = []
        self.colophon: list[tuple[str, str]] = []
        self._stack: list[tuple[str, set]] = []  # open elements: (tag, classes)
        self._panel: dict | None = None
        self._in_colophon = False
        self._entry: dict | None = None
        self._field: str | None = None  # which text we are collecting

    VOID = {
        "br",
        "img",
        "input",
        "meta",
        "link",
        "hr",
        "wbr",
        "source",
        "col",
        "area",
        "base",
        "embed",
        "param",
        "track",
    }

    def handle_starttag(self, tag, attrs):
        classes = set((dict(attrs).get("class") or "").split())
        if tag in self.VOID:
            return
        self._stack.append((tag, classes))
        if self._field:
            # inside a field being collected: nested markup (highlight spans) adds only
            # text
            return
        if page.REGION in classes:
            self._panel = {
                "region": "",
                "shown": "",
                "code": "",
                "depth": len(self._stack),
            }
        elif page.COLOPHON in classes:
            self._in_colophon = True
            self._colophon_depth = len(self._stack)
        elif page.COLOPHON_ENTRY in classes and self._in_colophon:
            self._entry = {"region": "", "shown": ""}
        elif page.REGION_NAME in classes:
            self._field = "region"
        elif page.FINGERPRINT in classes:
            self._field = "shown"
        elif tag == "pre" and self._panel is not None:
            self._field = "code"
        self._field_depth = len(self._stack)

    def handle_endtag(self, tag):
        if not self._stack or tag in self.VOID:
            return
        depth = len(self._stack)
        self._stack.pop()
        if self._field and depth == self._field_depth:
            self._field = None
        if self._panel is not None and depth == self._panel["depth"]:
            self.panels.append(
                Panel(
                    self._panel["region"].strip(),
                    self._panel["shown"].strip(),
                    self._panel["code"],
                )
            )
            self._panel = None
        if self._entry is not None and tag == "li":
            self.colophon.append(
                (self._entry["region"].strip(), self._entry["shown"].strip())
            )
            self._entry = None
        if self._in_colophon and depth == self._colophon_depth:
            self._in_colophon = False

    def handle_data(self, data):
        if not self._field:
            return
        target = self._entry if self._entry is not None else self._panel
        if target is not None and self._field in target:
            target[self._field] += data


def read_page(html: str) -> tuple[list[Panel], list[tuple[str, str]]]:
    """(region panels, colophon entries as (region id, fingerprint text)) of one
    page."""
    reader = _PageReader()
    reader.feed(html)
    reader.close()
    return reader.panels, reader.colophon


def _read(block, chapter):
    """A directive block of the chapter, parsed as the extension parses it."""
    parsed, _ = directives.read(
        block.name, block.argument, block.token.content, chapter.rel, block.line, True
    )
    return parsed
