"""Time the teleop page's control loop in headless Chromium: input-to-actuation latency
and tick jitter.

    python curriculum/phase0_foundations/ch0.4_teleop/measure_loop.py --out outputs/loop

It builds nothing: it serves an already built site (`make book` writes `_build/html`;
`--site` names another) on 127.0.0.1, opens chapter 0.4's page in Debian's chromium
through web/'s playwright-core (web/bench/teleop_loop.mjs), starts the recorder with its
own 10 Hz loop running and sends synthetic key presses and mouse presses at random
moments. The page logs, for each input, the time from the event's time stamp to the
control step that applied it, and the time of every control step; this script turns
them into `--out`/metrics.json: the latency's median and 99th percentile, and the
interval between control steps (mean, standard deviation, 99th percentile, and the 99th
percentile of its distance from the period, 1000 / CONTROL_HZ ms), with how many of
each were measured and the browser's version.

A command is applied at the next control step, so the latency is the wait for that step
(up to one period) plus what the browser adds. A missing chromium, node, web/node_modules
or built page is one line and a non-zero exit.
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from curriculum.common.browser import missing, run_browser, serve

REPO = Path(__file__).resolve().parents[3]
PAGE = "chapters/phase0_foundations/ch0.4_teleop.html"
CONFIG = "_static/playground/ch0.4-teleop/config.json"
SCRIPT = REPO / "web" / "bench" / "teleop_loop.mjs"


def problem(site: Path) -> str | None:
    """Why the measurement cannot run, in one line, or None."""
    lacking = missing(REPO)
    if lacking:
        return lacking
    for rel in (PAGE, CONFIG):
        if not (site / rel).is_file():
            return f"{site / rel} does not exist: build the site first (make book)"
    return None


def summarize(report: dict, period_ms: float) -> dict:
    """metrics.json's figures from the page's logs (milliseconds)."""
    latency = np.asarray(report["latencies_ms"], dtype=np.float64)
    ticks = np.diff(np.asarray(report["tick_times_ms"], dtype=np.float64))
    if len(latency) == 0 or len(ticks) == 0:
        raise ValueError("the page logged no input applied or no control step")
    kinds = np.asarray(report["latency_kinds"])
    by_kind = {
        kind: {
            "samples": int((kinds == kind).sum()),
            "median_ms": round(float(np.median(latency[kinds == kind])), 3),
            "p99_ms": round(float(np.percentile(latency[kinds == kind], 99)), 3),
        }
        for kind in sorted(set(kinds.tolist()))
    }
    return {
        "browser": report["browser"],
        "inputs_sent": report["sent"],
        "latency_by_input": by_kind,
        "latency_samples": int(len(latency)),
        "latency_median_ms": round(float(np.median(latency)), 3),
        "latency_p99_ms": round(float(np.percentile(latency, 99)), 3),
        "latency_max_ms": round(float(latency.max()), 3),
        "ticks_measured": int(len(ticks)),
        "tick_period_ms": period_ms,
        "tick_mean_ms": round(float(ticks.mean()), 3),
        "tick_std_ms": round(float(ticks.std()), 3),
        "tick_p99_ms": round(float(np.percentile(ticks, 99)), 3),
        "tick_deviation_p99_ms": round(
            float(np.percentile(np.abs(ticks - period_ms), 99)), 3
        ),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--out", type=Path, required=True, help="writes OUT/metrics.json"
    )
    parser.add_argument(
        "--site", type=Path, default=REPO / "_build" / "html", help="a built site"
    )
    parser.add_argument(
        "--events", type=int, default=200, help="synthetic inputs to send (even)"
    )
    args = parser.parse_args(argv)
    found = problem(args.site)
    if found:
        print(f"measure_loop: error: {found}", file=sys.stderr)
        return 2
    config = json.loads((args.site / CONFIG).read_text(encoding="utf-8"))
    period_ms = 1000 / config["env"]["control_hz"]
    server, base = serve(args.site)
    try:
        stdout, stderr, code = run_browser(
            ["node", str(SCRIPT), f"{base}/{PAGE}", str(args.events)],
            timeout=120 + 2 * args.events,
            cwd=REPO,
        )
    finally:
        server.shutdown()
    try:
        report = json.loads(stdout)
    except json.JSONDecodeError:
        report = {"error": (stderr.strip().splitlines() or ["no report"])[-1]}
    if code != 0 or report.get("error") or report.get("consoleErrors"):
        why = report.get("error") or report.get("consoleErrors")
        print(f"measure_loop: error: the page run failed: {why}", file=sys.stderr)
        return 1
    metrics = summarize(report, period_ms)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "metrics.json").write_text(
        json.dumps(metrics, indent=2, sort_keys=True) + "\n", encoding="utf-8"
    )
    print(json.dumps(metrics))
    return 0


if __name__ == "__main__":
    sys.exit(main())
