"""The built site as a reader meets it, in headless Chromium at 390 and 1280 px.

web/test/front_door.mjs drives every page of the real book (built once per session with
`tools book`'s command line, served on 127.0.0.1) and reports; each test asserts one
promise of it:
- light first: the chapter page transfers <= 1.5 MB before the reader interacts (theme
  included, its 1.49 MB icon-font script not: book/_ext/page_weight.py), the poster is
  painted while the live playground is still hidden and none of it fetched, and the live
  playground (the wasm builds and the policy) loads only on Start, then draws its first
  frame. How long each took is not asserted here (a machine's load would make that a
  coin toss): benchmarks/bench_playground.py prints the poster's and the first frame's
  times against their targets;
- phones: at 390 px every plot and the poster fit the column with no text under 9 px,
  wide code blocks and tables scroll in their own box, and nothing widens the page;
- every page: one search control, a favicon, no response >= 400, no console error;
- the learner's gate: a solution folded after a predict box opens only after the commit.
web/test/page_fit.mjs then opens the chapter page at both widths in light and dark:
every text meets WCAG contrast (the code panels' names, the playground's and Colab's
captions included), predict options are labels at least 24 px tall, no blank band
crosses the top. The figures go to _build/test-artifacts/front-door.json and
page-fit.json.
"""

import gzip
import json
import shutil
import subprocess
from pathlib import Path
from urllib.parse import urlparse

import pytest
import yaml
from helpers import REPO_ROOT, page_fit

pytestmark = pytest.mark.slow  # headless Chromium over every page of a built site

ARTIFACTS = REPO_ROOT / "_build" / "test-artifacts"
CHAPTER = "chapters/phase1_imitation/ch1.1_bc.html"
TOC = yaml.safe_load((REPO_ROOT / "book" / "_toc.yml").read_text(encoding="utf-8"))
# Every page of the toc (a new chapter is checked as soon as it is listed), the redirect
# and search.
PAGES = [
    "index.html",
    f"{TOC['root']}.html",
    *(
        f"{c['file']}.html"
        for part in TOC["parts"]
        for c in part["chapters"]
        if c["file"] != CHAPTER[:-5]
    ),
    "search.html",
]
BEFORE_INTERACTION_MB = 1.5
MIN_TEXT_PX = 9
# what only Start may fetch: the physics, the policy runtime and the policy
LIVE_FILES = (".wasm", ".onnx")


def front_door(site_url: str) -> dict:
    node = shutil.which("node")
    assert node and shutil.which("chromium"), "the browser tests need node and chromium"
    run = subprocess.run(
        [
            node,
            str(REPO_ROOT / "web" / "test" / "front_door.mjs"),
            site_url,
            CHAPTER,
            *PAGES,
        ],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout)


def weight(responses: list[dict], site: Path) -> tuple[int, int]:
    """(bytes as the local server sent them, the same files gzipped as a compressing
    host would)."""
    raw = sum(r["bytes"] for r in responses)
    zipped = 0
    for response in responses:
        path = site / urlparse(response["url"]).path.lstrip("/")
        body = path.read_bytes() if path.is_file() else b"x" * response["bytes"]
        zipped += len(gzip.compress(body, compresslevel=6))
    return raw, zipped


@pytest.fixture(scope="module")
def report(site_url, built_site):
    data = front_door(site_url)
    raw, zipped = weight(data["chapter"]["before"], built_site)
    data["weight"] = {"raw_mb": raw / 1e6, "gzip_mb": zipped / 1e6}
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "front-door.json").write_text(json.dumps(data, indent=1) + "\n")
    return data


def views(report):
    return [
        (path, width, view)
        for path, widths in report["pages"].items()
        for width, view in widths.items()
    ]


def test_the_chapter_page_weighs_at_most_1_5_mb_before_the_reader_interacts(report):
    assert report["weight"]["raw_mb"] <= BEFORE_INTERACTION_MB, report["weight"]
    fetched = [r["url"] for r in report["chapter"]["before"]]
    assert not [u for u in fetched if u.endswith(LIVE_FILES)], fetched
    assert not [u for u in fetched if "fontawesome.js" in u], fetched


def test_the_poster_is_painted_before_the_live_table_and_the_table_waits_for_start(
    report,
):
    chapter = report["chapter"]
    poster = chapter["poster"]
    # at the poster's first paint: the live table hidden, none of it fetched (Start is
    # shown by the page's script, which may run after that first paint)
    assert poster["liveHidden"], poster
    assert not [u for u in poster["fetched"] if u.endswith(LIVE_FILES)], poster
    # and still so once the page has loaded and gone quiet, until the reader presses
    assert chapter["timing"]["liveHidden"] and chapter["timing"]["starterVisible"]


def test_start_loads_the_wasm_and_the_policy_with_progress_then_draws_a_first_frame(
    report,
):
    chapter = report["chapter"]
    loaded = [r["url"].rsplit("/", 1)[-1] for r in chapter["afterStart"]]
    assert {"mujoco.wasm", "ort-wasm-simd-threaded.wasm", "policy.onnx"} <= set(
        loaded
    ), loaded
    assert (
        loaded.count("mujoco.wasm") == 1
        and loaded.count("ort-wasm-simd-threaded.wasm") == 1
    )
    assert chapter["progressCount"] >= 2 and " MB" in chapter["progress"][-1], chapter[
        "progress"
    ]
    # a frame was drawn, after the press (how soon: benchmarks/bench_playground.py)
    assert chapter["live"].get("firstFrameAfterStartMs", -1) >= 0, chapter["live"]


def test_every_page_has_one_search_control_and_a_favicon(report):
    for path, width, view in views(report):
        assert len(view["searches"]) == 1, (path, width, view["searches"])
        assert view["favicon"], (path, width)


def test_no_page_has_a_failed_request_or_a_console_error(report):
    for path, width, view in views(report):
        assert view["bad"] == [] and view["failed"] == [], (
            path,
            width,
            view["bad"],
            view["failed"],
        )
        assert view["errors"] == [], (path, width, view["errors"])
        assert view["offHost"] == [], (path, width)


def test_no_command_block_overflows_its_box_at_1280_px(report):
    for path, widths in report["pages"].items():
        wide = [
            p["text"] for p in widths["1280"]["pres"] if p["overflows"] or p["outside"]
        ]
        assert wide == [], (path, wide)


def test_on_a_phone_wide_blocks_and_tables_scroll_in_their_own_box(report):
    for path, widths in report["pages"].items():
        phone = widths["390"]
        assert phone["pageScrollWidth"] <= phone["viewport"], (path, phone["wide"])
        for block in phone["pres"] + phone["tables"]:
            assert not block["outside"], (path, block)
            assert not block["overflows"] or block["scrolls"], (path, block)


def test_on_a_phone_plot_and_poster_text_is_at_least_9_px(report):
    phone = report["pages"][CHAPTER]["390"]
    assert phone["plotText"] is not None and phone["posterText"] is not None
    assert phone["plotText"] >= MIN_TEXT_PX, phone["plotText"]
    assert phone["posterText"] >= MIN_TEXT_PX, phone["posterText"]


def test_a_solution_after_a_predict_box_opens_only_after_the_commit(report):
    gated = [g for g in report["gate"] if g["folds"]]
    assert len(gated) >= 2, report["gate"]  # exercises 3 and 4
    for gate in gated:
        assert (
            gate["before"] == [False] * gate["folds"] and gate["locks"] == gate["folds"]
        ), gate
        assert gate["after"] == [True] * gate["folds"] and gate["revealOpen"], gate


@pytest.fixture(scope="module")
def fit(site_url):
    data = page_fit(site_url, CHAPTER)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "page-fit.json").write_text(json.dumps(data, indent=1) + "\n")
    return data["pages"][CHAPTER]


def test_the_chapter_page_fits_a_phone_figures_included(fit):
    for name, view in fit.items():
        assert view["pageScrollWidth"] <= view["viewport"], (name, view["outside"])
        assert view["outside"] == [], (name, view["outside"])
        assert len([f for f in view["figures"] if f["what"] == "plot"]) >= 2, name
        for figure in view["figures"]:
            assert figure["fits"], (name, figure)
            assert (figure["minTextPx"] or MIN_TEXT_PX) >= MIN_TEXT_PX, (name, figure)
        for block in view["code"]:
            assert block["renderedLines"] == block["lines"], (name, block)
            assert not block["overflows"] or block["scrolls"], (name, block)


def test_every_text_of_the_chapter_page_meets_wcag_contrast_in_light_and_dark(fit):
    for name, view in fit.items():
        assert view["theme"] == name.split("-")[1], (name, view["theme"])
        assert view["contrast"]["low"] == [], (name, view["contrast"]["low"])


def test_the_chapter_page_predict_options_are_labels_tall_enough_to_tap(fit):
    for name, view in fit.items():
        assert view["options"], name
        for option in view["options"]:
            assert option["labelled"] and option["targetHeight"] >= 24, (name, option)
        assert view["taps"] is None or all(view["taps"]), (name, view["taps"])


def test_no_blank_band_crosses_the_top_of_the_chapter_page_at_1280_px(fit):
    for scheme in ("light", "dark"):
        view = fit[f"1280-{scheme}"]
        assert view["header"] == 0 and view["firstContentTop"] < 32, view
