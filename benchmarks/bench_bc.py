"""Benchmarks for chapter 1.1's bc.py: printed figures and ratios, never assertions.

    python benchmarks/bench_bc.py                       # smoke, step vs GEMM, rerun overhead, RSS
    python benchmarks/bench_bc.py --full                # ... plus the default run (500 demos, 600 epochs)
    python benchmarks/bench_bc.py --tiny                # the same code path, small: one run an arm

Targets (issue 5, on the 2-core CPU machine):
- `bc.py --smoke`, end to end with imports: <= 30 s
- the default run: <= 10 min; its training step against plain torch GEMMs of the same
  shapes
- rerun logging: < 10 % of training time (same run with and without --rerun)
- peak RSS: <= 2 GB

Every bc.py run is a subprocess started the way a learner starts it; its wall time and
peak RSS come from os.wait4 on that very process. Training time per step is the figure
bc.py itself prints (`train: N steps in S s (M ms/step, T threads)`), read by
chapter_code.train_figures, which fails at once if bc.py stops printing it. Other work
on the machine skews all of it: the script prints the machine and its load average
before and after, so a reader can judge. bench_floors.py sets the step against its
GEMM floor for both chapters, in process.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from chapter_code import REPO_ROOT, machine_line, ratio_line, train_figures

BC = "curriculum/phase1_imitation/ch1.1_bc/bc.py"
GEN_DEMOS = "curriculum/common/envs/pusht/gen_demos.py"


def run_measured(cmd, log: Path, trains: bool = True) -> dict:
    """Run `cmd` from the repo root; its wall time, peak RSS (MB), output and, where it
    `trains`, bc.py's train line (steps, seconds, ms_per_step)."""
    started = time.perf_counter()
    with open(log, "w") as out:
        process = subprocess.Popen(
            [str(c) for c in cmd], cwd=REPO_ROOT, stdout=out, stderr=subprocess.STDOUT
        )
        _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - started
    output = log.read_text()
    if process.returncode != 0:
        sys.exit(
            f"error: {' '.join(map(str, cmd))} failed (exit {process.returncode}); see"
            f" {log}:\n{output[-2000:]}"
        )
    rss_mb = (
        usage.ru_maxrss / 1024 if sys.platform != "darwin" else usage.ru_maxrss / 2**20
    )
    figures = {"wall_s": wall, "rss_mb": rss_mb, "output": output}
    if trains:
        train = train_figures(output)
        # seconds from steps x ms/step: the printed seconds have one decimal, which a
        # short (--tiny) run rounds to 0.0
        figures |= {"steps": train["steps"], "ms_per_step": train["ms_per_step"]}
        figures["train_s"] = train["steps"] * train["ms_per_step"] / 1e3
    return figures


def big_gemm_gflops(threads: int) -> float:
    """Throughput of a 1024^3 float32 GEMM on `threads` threads: the machine's matmul
    ceiling."""
    import torch

    torch.set_num_threads(threads)
    big = torch.randn(1024, 1024), torch.randn(1024, 1024)
    torch.mm(*big)
    started = time.perf_counter()
    for _ in range(10):
        torch.mm(*big)
    return 10 * 2 * 1024**3 / (time.perf_counter() - started) / 1e9


def gemm_figures(
    batch: int, hidden: int, obs_dim: int = 10, act_dim: int = 2, repeats: int = 300
):
    """Time the 8 matmuls of one MLP training step (forward + backward) on one thread,
    as bc.py runs."""
    import torch

    torch.manual_seed(0)
    torch.set_num_threads(1)  # bc.py trains on one CPU thread
    b, h, o, a = batch, hidden, obs_dim, act_dim
    # (m, k, n) of each product in forward and backward of 10 -> h -> h -> 2 at batch b.
    # layer 1: grad weight only
    shapes = [
        (b, o, h),
        (b, h, h),
        (b, h, a),  # forward: x W1^T, h1 W2^T, h2 W3^T
        (b, a, h),
        (a, b, h),  # layer 3: grad input, grad weight
        (b, h, h),
        (h, b, h),  # layer 2: grad input, grad weight
        (h, b, o),
    ]
    pairs = [(torch.randn(m, k), torch.randn(k, n)) for m, k, n in shapes]
    flops = sum(2 * m * k * n for m, k, n in shapes)
    for left, right in pairs * 20:  # warm up
        torch.mm(left, right)
    started = time.perf_counter()
    for _ in range(repeats):
        for left, right in pairs:
            torch.mm(left, right)
    step_gemm_s = (time.perf_counter() - started) / repeats
    return {
        "flops": flops,
        "step_gemm_ms": 1e3 * step_gemm_s,
        "shape_gflops": flops / step_gemm_s / 1e9,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--data",
        type=Path,
        default=Path("outputs/pusht-demos"),
        help="dataset for the rerun-overhead runs (made in a temp dir if absent)",
    )
    parser.add_argument(
        "--overhead_epochs",
        type=int,
        default=30,
        help="epochs of each rerun-overhead run",
    )
    parser.add_argument(
        "--full", action="store_true", help="also time the default run (minutes)"
    )
    parser.add_argument(
        "--tiny",
        action="store_true",
        help="seconds: 6 demos, 2-epoch overhead runs, one of each (ratios are noise)",
    )
    args = parser.parse_args(argv)
    if args.tiny:
        args.overhead_epochs, args.full = 2, False
    repeats, demo_count = (1, 6) if args.tiny else (2, 100)
    work = Path(tempfile.mkdtemp(prefix="bench-bc-"))
    python = sys.executable
    print(machine_line())
    print(f"bench_bc: scratch {work}")

    # 1. --smoke end to end, imports included.
    smoke = run_measured(
        [python, BC, "--smoke", "--out", work / "smoke"], work / "smoke.log"
    )
    print(
        ratio_line(
            "smoke (with rerun) wall",
            smoke["wall_s"],
            30,
            "s",
            f"peak RSS {smoke['rss_mb']:.0f} MB",
        )
    )
    smoke_quiet = run_measured(
        [python, BC, "--smoke", "--no-rerun", "--out", work / "smoke-quiet"],
        work / "smoke2.log",
    )
    print(
        f"smoke (--no-rerun): {smoke_quiet['wall_s']:.1f} s wall, peak RSS"
        f" {smoke_quiet['rss_mb']:.0f} MB"
    )

    # 2. rerun overhead on a real-size dataset: same run with and without the recording,
    #    twice each.
    data = REPO_ROOT / args.data  # an absolute --data stays as it is
    if args.tiny or not (data / "meta" / "info.json").is_file():
        data = work / "demos"
        made = run_measured(
            [
                python,
                GEN_DEMOS,
                "--episodes",
                str(demo_count),
                "--seed",
                "0",
                "--out",
                data,
                "--no-video",
            ],
            work / "demos.log",
            trains=False,
        )
        print(
            f"made {demo_count} demos for the overhead runs in {made['wall_s']:.1f} s"
        )
    common = [
        "--data",
        data,
        "--epochs",
        args.overhead_epochs,
        "--eval_episodes",
        "5",
        "--device",
        "cpu",
    ]
    with_rr, without_rr = [], []
    # interleaved, so drifting machine load hits both arms alike
    for repeat in range(repeats):
        without_rr.append(
            run_measured(
                [python, BC, *common, "--no-rerun", "--out", work / f"quiet{repeat}"],
                work / f"quiet{repeat}.log",
            )
        )
        with_rr.append(
            run_measured(
                [python, BC, *common, "--rerun", "--out", work / f"rr{repeat}"],
                work / f"rr{repeat}.log",
            )
        )

    def best(runs):  # the least-disturbed of the repeats
        return min(r["train_s"] for r in runs)

    overhead = best(with_rr) / best(without_rr) - 1
    print(
        f"rerun overhead: training {best(with_rr):.2f} s with vs {best(without_rr):.2f}"
        f" s without ({with_rr[0]['steps']} steps, best of {repeats} each):"
        f" {100 * overhead:+.1f} % (target < 10 %), with / without ratio"
        f" {best(with_rr) / best(without_rr):.2f}"
    )
    print(
        f"  all runs, train s: with {[round(r['train_s'], 2) for r in with_rr]}, "
        f"without {[round(r['train_s'], 2) for r in without_rr]}"
    )

    # 3. training step vs plain GEMMs of the same shapes (batch 128, hidden 512, bc.py's
    #    defaults).
    step_ms = min(r["ms_per_step"] for r in without_rr)
    gemm = gemm_figures(batch=128, hidden=512, repeats=30 if args.tiny else 300)
    achieved = gemm["flops"] / (step_ms / 1e3) / 1e9
    big_1, big_all = big_gemm_gflops(1), big_gemm_gflops(os.cpu_count())
    print(
        f"train step: {step_ms:.2f} ms (bc.py, --no-rerun, 1 thread) vs"
        f" {gemm['step_gemm_ms']:.2f} ms for its 8 GEMMs alone"
        f" ({gemm['flops'] / 1e6:.0f} MFLOP): GEMMs are"
        f" {100 * gemm['step_gemm_ms'] / step_ms:.0f} % of the step, step / GEMMs ratio"
        f" {step_ms / gemm['step_gemm_ms']:.2f}"
    )
    print(
        f"  step achieves {achieved:.1f} GFLOP/s ="
        f" {100 * achieved / gemm['shape_gflops']:.0f} % of same-shape GEMM throughput"
        f" ({gemm['shape_gflops']:.1f} GFLOP/s), {100 * achieved / big_1:.0f} % of a"
        f" 1024^3 GEMM on 1 thread ({big_1:.1f} GFLOP/s),"
        f" {100 * achieved / big_all:.0f} % of one on {os.cpu_count()} threads"
        f" ({big_all:.1f} GFLOP/s)"
    )

    peak = max(r["rss_mb"] for r in [smoke, smoke_quiet, *with_rr, *without_rr])
    print(ratio_line("peak RSS over all runs above", peak, 2048, "MB"))

    # 4. the default run, as the chapter tells a learner to start it.
    if args.full:
        default = run_measured(
            [python, BC, "--seed", "0", "--out", work / "default"], work / "default.log"
        )
        summary = [
            line
            for line in default["output"].splitlines()
            if line.startswith(("data:", "train:", "eval:"))
        ]
        print(
            ratio_line(
                "default run wall",
                default["wall_s"] / 60,
                10,
                "min",
                f"peak RSS {default['rss_mb']:.0f} MB; " + " | ".join(summary),
            )
        )
    print(machine_line())


if __name__ == "__main__":
    main()
