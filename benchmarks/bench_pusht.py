"""Benchmarks for the PushT env, its scripted expert and gen_demos: printed figures,
never assertions.

    python benchmarks/bench_pusht.py              # step and expert cost, gen_demos 500 episodes --no-video
    python benchmarks/bench_pusht.py --quick      # step and expert cost only
    python benchmarks/bench_pusht.py --render     # ... plus the cost of one 96x96 frame (needs a GL backend)
    python benchmarks/bench_pusht.py --tiny       # the same, small: 100 steps, gen_demos of 3

Targets (issue 3, on the 2-core CPU machine):
- one control step of the env (50 physics steps + observation + info): well under 1 ms
- gen_demos --episodes 500 --no-video, end to end as a learner runs it: <= 90 s

Other work on the machine skews every figure: the machine and its load average are
printed before and after.
"""

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from chapter_code import REPO_ROOT, machine_line, ratio_line

from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert

STEP_TARGET_MS = 1.0
GEN_DEMOS_TARGET_S = 90.0


def per_call_ms(function, calls):
    started = time.perf_counter()
    for _ in range(calls):
        function()
    return 1000 * (time.perf_counter() - started) / calls


def bench_step(steps=3000):
    env = PushTEnv()
    env.reset(seed=0)
    actions = iter(
        np.random.default_rng(0).uniform(-1, 1, size=(steps, 2)).astype(np.float32)
    )

    def one_step():
        if env.step(next(actions))[2]:
            env.reset(seed=0)

    step_ms = per_call_ms(one_step, steps)
    import mujoco

    physics_ms = per_call_ms(
        lambda: mujoco.mj_step(env.model, env.data, nstep=env.substeps), steps
    )
    print(
        ratio_line(
            "env.step",
            step_ms,
            STEP_TARGET_MS,
            "ms",
            f"of which physics (50 mj_step) {physics_ms:.3f} ms, observation + info"
            f" {step_ms - physics_ms:.3f} ms",
        )
    )


def bench_expert(episodes=20):
    env, expert = PushTEnv(), ScriptedExpert()
    observations = []
    for seed in range(episodes):
        obs, done = env.reset(seed=seed), False
        expert.reset()
        while not done:
            observations.append(obs)
            obs, _, done, _ = env.step(expert.act(obs))
    expert.reset()
    act_ms = per_call_ms(lambda: [expert.act(o) for o in observations], 1) / len(
        observations
    )
    print(
        f"expert.act: {act_ms:.3f} ms/call over {len(observations)} observations of"
        f" {episodes} episodes"
    )


def bench_render(frames=50):
    env = PushTEnv(render_size=96)
    env.reset(seed=0)
    started = time.perf_counter()
    try:
        env.render()
    except Exception as error:  # no display and no MUJOCO_GL backend
        print(
            f"env.render: skipped, no GL backend ({error}); try MUJOCO_GL=osmesa"
            " PYOPENGL_PLATFORM=osmesa"
        )
        return
    first_s = time.perf_counter() - started
    frame_ms = per_call_ms(env.render, frames)
    print(
        f"env.render 96x96: first frame {first_s:.2f} s (GL context), then"
        f" {frame_ms:.1f} ms/frame"
    )


def bench_gen_demos(episodes=500):
    with tempfile.TemporaryDirectory() as scratch:
        cmd = [
            sys.executable,
            "curriculum/common/envs/pusht/gen_demos.py",
            "--episodes",
            str(episodes),
            "--seed",
            "0",
            "--out",
            str(Path(scratch) / "demos"),
            "--no-video",
        ]
        started = time.perf_counter()
        result = subprocess.run(cmd, cwd=REPO_ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - started
    if result.returncode != 0:
        sys.exit(
            f"error: gen_demos failed (exit {result.returncode}):"
            f"\n{result.stderr[-2000:]}"
        )
    summary = re.search(r"wrote .*", result.stdout)
    print(
        ratio_line(
            f"gen_demos --episodes {episodes} --no-video",
            wall,
            GEN_DEMOS_TARGET_S,
            "s",
            "end to end, imports included; the target is for 500 episodes",
        )
    )
    print(f"  its own report: {summary.group(0) if summary else result.stdout.strip()}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--quick", action="store_true", help="skip the 500-episode gen_demos run"
    )
    parser.add_argument(
        "--render", action="store_true", help="also time offscreen rendering"
    )
    parser.add_argument(
        "--tiny", action="store_true", help="100 steps, 2 expert episodes, 3 demos"
    )
    args = parser.parse_args(argv)
    print(machine_line())
    bench_step(100 if args.tiny else 3000)
    bench_expert(2 if args.tiny else 20)
    if args.render:
        bench_render()
    if args.tiny:  # against the 500-episode target: only that the line is printed
        bench_gen_demos(3)
    elif not args.quick:
        bench_gen_demos()
    print(machine_line())


if __name__ == "__main__":
    main()
