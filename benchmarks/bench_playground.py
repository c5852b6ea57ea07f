"""Benchmark of the chapters' playgrounds in headless Chromium: printed figures, never
assertions.

    python benchmarks/bench_playground.py [--loads 3] [--ticks 300] [--site HTML]
    python benchmarks/bench_playground.py --tiny [--site HTML]   # one load, 20 ticks

Builds the real book into a temp dir (`tools book`'s command), or takes one built
already (--site, the html folder), serves it on 127.0.0.1 and drives each chapter page
with a playground (PAGES) with web/bench/bench.mjs. The times here are the ones the
browser tests (tests/book/test_site_in_chromium.py) no longer assert: a test asserts the
order of things (the poster before the live table, the live table only after Start),
this prints how long they took against their targets.
Targets, for each page (on this machine, cold cache):
- <= 3.5 MB transferred before the reader interacts, theme included (as the local server
  sends it, uncompressed; the same files gzipped, as a compressing host would send them,
  beside it);
- the poster painted <= 1 s after navigation starts;
- the first frame of the live simulation <= 3 s after the reader presses Start;
- one control tick (policy + 50 physics steps + draw) <= 5 ms at the median;
- for a denoiser (chapter 1.3), one plan <= 50 ms at the median: the page's batch of
  plans for one observation (sampler.js, one batched call of the exported step per
  Euler step), half the control period, so the tick that plans still keeps the 10 Hz
  loop; a single plan's time beside it (what the program's timing.json times in
  torch, one_plan_ms);
- the playground's own files (_static/playground), reported in MB, raw and gzipped.

Other work on the machine skews every figure: the machine and its load average are
printed before and after.
"""

import argparse
import contextlib
import functools
import gzip
import http.server
import json
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
from chapter_code import REPO_ROOT, machine_line, ratio_line

from tools.book_build import book_command

PAGES = (  # every chapter page with a playground: each must meet the same targets
    "chapters/phase1_imitation/ch1.1_bc.html",
    "chapters/phase1_imitation/ch1.2_chunking.html",
    "chapters/phase1_imitation/ch1.3_diffusion.html",
)
FIRST_FRAME_TARGET_MS = 3000.0
POSTER_TARGET_MS = 1000.0
BEFORE_INTERACTION_TARGET_MB = 3.5
TICK_TARGET_MS = 5.0
PLAN_TARGET_MS = 50.0


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def site_weight(static: Path) -> tuple[float, float]:
    # the build's pre-compressed copies (FILE.gz beside FILE) are not more weight: a
    # host sends one or the other
    files = [
        f
        for f in static.rglob("*")
        if f.is_file()
        and not (f.suffix in {".gz", ".br"} and f.with_name(f.stem).is_file())
    ]
    raw = sum(f.stat().st_size for f in files)
    zipped = sum(len(gzip.compress(f.read_bytes(), compresslevel=6)) for f in files)
    return raw / 1e6, zipped / 1e6


def transferred(responses: list[dict], html: Path) -> tuple[float, float]:
    """MB of RESPONSES as sent, and the same files gzipped (what a compressing host
    sends)."""
    raw = sum(r["bytes"] for r in responses)
    zipped = 0
    for response in responses:
        path = html / urlparse(response["url"]).path.lstrip("/")
        body = path.read_bytes() if path.is_file() else b"\0" * response["bytes"]
        zipped += len(gzip.compress(body, compresslevel=6))
    return raw / 1e6, zipped / 1e6


def browse(url: str, args) -> dict:
    """bench.mjs's measurements of one page: cold loads, posters, first frames,
    ticks."""
    run = subprocess.run(
        ["node", str(REPO_ROOT / "web" / "bench" / "bench.mjs"), url]
        + [str(args.loads), str(args.ticks)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if run.returncode != 0:
        sys.exit(f"error: the browser run of {url} failed:\n{run.stderr[-2000:]}")
    return json.loads(run.stdout)


def report(page: str, result: dict, before_mb: float, before_gzip_mb: float) -> None:
    first = np.array(result["firstFrames"])
    ticks = np.array(result["tickTimes"])
    median_first, median_tick = float(np.median(first)), float(np.median(ticks))
    posters = np.array(result["posters"])
    median_poster = float(np.median(posters))
    name = Path(page).stem
    print(
        ratio_line(
            f"{name} transferred before the reader interacts",
            before_mb,
            BEFORE_INTERACTION_TARGET_MB,
            "MB",
            f"as served ({before_gzip_mb:.2f} MB gzipped)",
        )
    )
    print(
        ratio_line(
            f"{name} poster painted after navigation start, median",
            median_poster,
            POSTER_TARGET_MS,
            "ms",
            f"over {len(posters)} cold loads",
        )
    )
    print(
        ratio_line(
            f"{name} first live frame after Start, median",
            median_first,
            FIRST_FRAME_TARGET_MS,
            "ms",
            f"over {len(first)} cold loads (each: {', '.join(f'{f:.0f}' for f in first)})",
        )
    )
    print(
        ratio_line(
            f"{name} control tick (policy + 50 physics steps + draw), median",
            median_tick,
            TICK_TARGET_MS,
            "ms",
            f"p95 {np.percentile(ticks, 95):.2f} ms over {len(ticks)} ticks",
        )
    )
    plans = result.get("planTimes")
    if plans:
        batched, single = np.array(plans["batched"]), np.array(plans["single"])
        print(
            ratio_line(
                f"{name} one plan ({plans['batch']} samples of K ="
                f" {plans['chunkSize']}, {plans['steps']} Euler steps), median",
                float(np.median(batched)),
                PLAN_TARGET_MS,
                "ms",
                f"p95 {np.percentile(batched, 95):.1f} ms over {len(batched)} plans;"
                f" a single sample {np.median(single):.1f} ms",
            )
        )


@contextlib.contextmanager
def built_site(site: Path | None):
    """The html folder of a site: SITE as given, or the real book built into a temp dir
    with `tools book`'s own command line (removed afterwards)."""
    if site is not None:
        yield site
        return
    with tempfile.TemporaryDirectory() as scratch:
        done = subprocess.run(
            book_command(Path(scratch)),
            cwd=REPO_ROOT,
            capture_output=True,
            text=True,
        )
        if done.returncode != 0:
            sys.exit(
                "error: the book did not"
                f" build:\n{done.stdout[-2000:]}{done.stderr[-2000:]}"
            )
        yield Path(scratch) / "_build" / "html"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--loads", type=int, default=3, help="fresh page loads timed to the first frame"
    )
    parser.add_argument("--ticks", type=int, default=300, help="control ticks timed")
    parser.add_argument(
        "--site", type=Path, help="a built site's html folder (default: build one)"
    )
    parser.add_argument(
        "--tiny", action="store_true", help="one load, 20 ticks: the same code path"
    )
    args = parser.parse_args(argv)
    if args.tiny:
        args.loads, args.ticks = 1, 20
    if shutil.which("node") is None or shutil.which("chromium") is None:
        sys.exit(
            "error: the playground benchmark needs node and chromium (make bench"
            " installs chromium)"
        )
    print(machine_line())
    with built_site(args.site) as html:
        raw_mb, gzip_mb = site_weight(html / "_static" / "playground")
        server = http.server.ThreadingHTTPServer(
            ("127.0.0.1", 0), functools.partial(QuietHandler, directory=str(html))
        )
        threading.Thread(target=server.serve_forever, daemon=True).start()
        try:
            measured = {
                page: browse(
                    f"http://127.0.0.1:{server.server_address[1]}/{page}", args
                )
                for page in PAGES
            }
        finally:
            server.shutdown()
        for page, result in measured.items():
            report(page, result, *transferred(result["before"], html))
    print(
        f"added site weight (_static/playground): {raw_mb:.1f} MB raw, {gzip_mb:.1f} MB"
        " gzipped"
    )
    print(machine_line())


if __name__ == "__main__":
    main()
