"""Benchmark of the chapters' playgrounds in headless Chromium: printed figures, never
assertions.

    python benchmarks/bench_playground.py [--loads 3] [--ticks 300]

Builds the real book into a temp dir (`tools book`'s command), serves it on 127.0.0.1
and drives each chapter page with a playground (PAGES) with web/bench/bench.mjs.
Targets, for each page (on this machine, cold cache):
- <= 3.5 MB transferred before the reader interacts, theme included (as the local server
  sends it, uncompressed; the same files gzipped, as a compressing host would send them,
  beside it);
- the poster painted <= 1 s after navigation starts;
- the first frame of the live simulation <= 3 s after the reader presses Start;
- one control tick (policy + 50 physics steps + draw) <= 5 ms at the median;
- the playground's own files (_static/playground), reported in MB, raw and gzipped.

Other work on the machine skews every figure: the load average is printed before and
after.
"""

import argparse
import functools
import gzip
import http.server
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from urllib.parse import urlparse

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

from tools.book_build import book_command  # noqa: E402

PAGES = (  # every chapter page with a playground: each must meet the same targets
    "chapters/phase1_imitation/ch1.1_bc.html",
    "chapters/phase1_imitation/ch1.2_chunking.html",
)
FIRST_FRAME_TARGET_MS = 3000.0
POSTER_TARGET_MS = 1000.0
BEFORE_INTERACTION_TARGET_MB = 3.5
TICK_TARGET_MS = 5.0


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def site_weight(static: Path) -> tuple[float, float]:
    files = [f for f in static.rglob("*") if f.is_file()]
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


def report(result: dict, before_mb: float, before_gzip_mb: float) -> None:
    first = np.array(result["firstFrames"])
    ticks = np.array(result["tickTimes"])
    median_first, median_tick = float(np.median(first)), float(np.median(ticks))
    posters = np.array(result["posters"])
    median_poster = float(np.median(posters))
    print(
        f"transferred before the reader interacts: {before_mb:.2f} MB as served"
        f" ({before_gzip_mb:.2f} MB gzipped);"
        f" {before_mb / BEFORE_INTERACTION_TARGET_MB:.2f}x the"
        f" {BEFORE_INTERACTION_TARGET_MB} MB target"
    )
    print(
        f"poster painted after navigation start: median {median_poster:.0f} ms over"
        f" {len(posters)} cold loads; {median_poster / POSTER_TARGET_MS:.2f}x the"
        f" {POSTER_TARGET_MS / 1000:.0f} s target"
    )
    print(
        f"first live frame after Start: median {median_first:.0f} ms over {len(first)}"
        f" cold loads (each: {', '.join(f'{f:.0f}' for f in first)});"
        f" {median_first / FIRST_FRAME_TARGET_MS:.2f}x the"
        f" {FIRST_FRAME_TARGET_MS / 1000:.0f} s target"
    )
    print(
        f"control tick (policy + 50 physics steps + draw): median {median_tick:.2f} ms,"
        f" p95 {np.percentile(ticks, 95):.2f} ms over {len(ticks)} ticks;"
        f" {median_tick / TICK_TARGET_MS:.2f}x the {TICK_TARGET_MS:.0f} ms target"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--loads", type=int, default=3, help="fresh page loads timed to the first frame"
    )
    parser.add_argument("--ticks", type=int, default=300, help="control ticks timed")
    args = parser.parse_args()
    if shutil.which("node") is None or shutil.which("chromium") is None:
        sys.exit(
            "error: the playground benchmark needs node and chromium (make bench"
            " installs chromium)"
        )
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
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
        html = Path(scratch) / "_build" / "html"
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
            print(f"-- {page}")
            report(result, *transferred(result["before"], html))
    print(
        f"added site weight (_static/playground): {raw_mb:.1f} MB raw, {gzip_mb:.1f} MB"
        " gzipped"
    )
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
