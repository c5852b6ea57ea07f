"""A page on a phone and a laptop, in light and dark, in headless Chromium.

The fixture book (built with `tools book`'s command line, a few seconds of work) with
what stretches a page added to its chapter: a plot, a wide table and a long command
(its region panels already hold lines wider than a phone). web/test/page_fit.mjs opens
the chapter at 390 and 1280 px under `prefers-color-scheme: light` and `dark` and
reports; each test asserts one promise of it:
- every figure fits the viewport, its smallest text at least 9 px on screen;
- code (region panels and commands) scrolls sideways and never wraps;
- a table fits or scrolls inside its own box; nothing overflows the page;
- a predict box's option is a <label> around its radio, at least 24 px tall, and a tap
  on its words picks it;
- every visible text node meets WCAG 2's contrast (4.5:1, 3:1 for large text) on its
  background, in both schemes;
- the page sends no icon-font script (the theme's fontawesome.js, 1.49 MB), its icons
  come from the web font, it transfers at most 1.5 MB before the reader interacts, and
  no blank band crosses its top at 1280 px.
The real book's chapter page is held to the same in test_site_in_chromium.py.
"""

import functools
import http.server
import json
import threading

import pytest
from helpers import build, make_site, page_fit

pytestmark = pytest.mark.slow  # headless Chromium over a built site

PAGE = "chapters/demo.html"
MIN_TEXT_PX = 9
MIN_TARGET_PX = 24
BEFORE_INTERACTION_BYTES = 1_500_000
WIDTHS = ("390", "1280")
SCHEMES = ("light", "dark")

STRETCH = """
## What stretches a page

:::{plot} loss-curves
:runs: default
:labels: demo
:alt: Line chart of the demo run's train and validation loss by epoch.
Train and validation loss of the demo run.
:::

| run | seed | epochs | demos | width | success | final loss | wall-clock minutes |
|-----|------|--------|-------|-------|---------|------------|--------------------|
| default | 0 | 300 | 200 | 256 | 0.60 | 0.012345 | 12.5 |

```bash
python -m curriculum.demo.hello --seed 0 --out outputs/ch0-demo/a-rather-long-folder-name --epochs 300
```
"""


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = make_site(tmp_path_factory.mktemp("fit"))
    metrics = root / "results" / "ch0-demo" / "default" / "metrics.json"
    values = json.loads(metrics.read_text())
    values["loss_curve"] = {
        "train": [1.0 / (1 + e) for e in range(30)],
        "val": [1.2 / (1 + e) for e in range(30)],
    }
    metrics.write_text(json.dumps(values, indent=2) + "\n")
    chapter = root / "chapters" / "demo.md"
    text = chapter.read_text()
    chapter.write_text(text.replace("```{colophon}", STRETCH + "\n```{colophon}"))
    done = build(root)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    site = root / "_build" / "html"
    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Quiet, directory=str(site))
    )
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        return page_fit(f"http://127.0.0.1:{server.server_address[1]}", PAGE)
    finally:
        server.shutdown()


def views(report, widths=WIDTHS):
    page = report["pages"][PAGE]
    return [(f"{w}-{s}", page[f"{w}-{s}"]) for w in widths for s in SCHEMES]


def test_each_view_is_in_the_scheme_it_asked_for(report):
    for name, view in views(report):
        assert view["theme"] == name.split("-")[1], (name, view["theme"])


def test_every_figure_fits_the_viewport_and_its_text_stays_at_least_9_px(report):
    for name, view in views(report):
        plots = [f for f in view["figures"] if f["what"] == "plot"]
        assert plots, name
        for figure in view["figures"]:
            assert figure["fits"], (name, figure)
            if figure["minTextPx"] is not None:
                assert figure["minTextPx"] >= MIN_TEXT_PX, (name, figure)


def test_code_scrolls_sideways_in_its_own_box_and_never_wraps(report):
    for name, view in views(report):
        for block in view["code"]:
            assert block["whiteSpace"] == "pre", (name, block)
            assert block["renderedLines"] == block["lines"], (name, block)
            assert not block["outside"], (name, block)
            assert not block["overflows"] or block["scrolls"], (name, block)
    phone = report["pages"][PAGE]["390-light"]["code"]
    # the case is there: a region panel and a command wider than a phone
    assert any(b["overflows"] and b["region"] for b in phone), phone
    assert any(b["overflows"] and not b["region"] for b in phone), phone


def test_tables_fit_or_scroll_in_their_own_box_and_nothing_overflows_the_page(report):
    for name, view in views(report):
        assert view["pageScrollWidth"] <= view["viewport"], (name, view["outside"])
        assert view["outside"] == [], (name, view["outside"])
        assert view["tables"], name
        for table in view["tables"]:
            assert not table["outside"], (name, table)
            assert not table["overflows"] or table["scrolls"], (name, table)


def test_a_predict_option_is_a_label_for_its_radio_tall_enough_to_tap(report):
    for name, view in views(report):
        assert len(view["options"]) == 3, (name, view["options"])
        for option in view["options"]:
            assert option["radio"] and option["labelled"], (name, option)
            assert option["targetHeight"] >= MIN_TARGET_PX, (name, option)
        if view["taps"] is not None:
            assert view["taps"] == [True] * 3, (name, view["taps"])


def test_every_text_meets_wcag_contrast_in_light_and_dark(report):
    for name, view in views(report):
        assert view["contrast"]["checked"] > 50, name
        assert view["contrast"]["low"] == [], (name, view["contrast"]["low"])


def test_the_page_sends_no_icon_font_script_and_its_icons_still_show(report):
    fetched = [r["url"] for r in report["before"]["largest"]]
    assert not [u for u in fetched if "fontawesome.js" in u], fetched
    for name, view in views(report):
        assert view["icons"], name
        assert view["iconFont"], name
        for icon in view["icons"]:
            assert icon["width"] > 0 and icon["glyph"] not in ("none", "normal"), (
                name,
                icon,
            )


def test_the_page_transfers_at_most_1_5_mb_before_the_reader_interacts(report):
    assert report["before"]["bytes"] <= BEFORE_INTERACTION_BYTES, report["before"]


def test_no_blank_band_crosses_the_top_of_the_page_at_1280_px(report):
    for name, view in views(report, ("1280",)):
        assert view["header"] == 0, (name, view["header"])
        assert view["firstContentTop"] < 32, (name, view["firstContentTop"])
