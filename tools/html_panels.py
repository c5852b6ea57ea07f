"""Read region panels and the colophon back out of a built HTML page (stdlib HTMLParser).

The checker trusts only what a reader would see: the panel header's region id and
fingerprint text, and the code text of its <pre>, unescaped.
"""

from dataclasses import dataclass
from html.parser import HTMLParser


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

    VOID = {"br", "img", "input", "meta", "link", "hr", "wbr", "source", "col", "area", "base", "embed", "param", "track"}

    def handle_starttag(self, tag, attrs):
        classes = set((dict(attrs).get("class") or "").split())
        if tag in self.VOID:
            return
        self._stack.append((tag, classes))
        if self._field:
            return  # inside a field being collected: nested markup (highlight spans) adds only text
        if "z2r-region" in classes:
            self._panel = {"region": "", "shown": "", "code": "", "depth": len(self._stack)}
        elif "z2r-colophon" in classes:
            self._in_colophon = True
            self._colophon_depth = len(self._stack)
        elif "z2r-colophon-entry" in classes and self._in_colophon:
            self._entry = {"region": "", "shown": ""}
        elif "z2r-region-name" in classes:
            self._field = "region"
        elif "z2r-fingerprint" in classes:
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
            self.panels.append(Panel(self._panel["region"].strip(), self._panel["shown"].strip(), self._panel["code"]))
            self._panel = None
        if self._entry is not None and tag == "li":
            self.colophon.append((self._entry["region"].strip(), self._entry["shown"].strip()))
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
    """(region panels, colophon entries as (region id, fingerprint text)) of one page."""
    reader = _PageReader()
    reader.feed(html)
    reader.close()
    return reader.panels, reader.colophon
