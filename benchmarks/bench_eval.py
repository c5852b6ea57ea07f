"""Benchmark of the batched evaluation: printed figures and ratios, never assertions.

    python benchmarks/bench_eval.py
    python benchmarks/bench_eval.py --tiny     # 10 starts: the same code path in seconds

Targets (2-core CPU machine):
- bc.py's evaluation of the default policy on the 500 fixed held-out starts: <= 10 s.
  Measured with bc.py's own rollout() (read from its region in the tangled file) and the
  committed default policy (results/ch1.1-bc/default/bc_policy.onnx, run by onnxruntime
  on the whole batch at once), so the figure is the loop the chapter shows. The region
  runs with bc.py's own imports (benchmarks/chapter_code.py), so a name the chapter
  starts to use reaches it too.
- against the physics floor: the same number of env-steps through `mujoco.rollout` alone
  (a Rollout(nthread=2) pool, states handed over, 50 substeps a control step), which is
  about 0.10 ms an env-step on a quiet machine. The ratio says what the observation,
  coverage, success bookkeeping, the policy and Python cost on top of MuJoCo.
- the old path for comparison: the same policy, one PushTEnv episode after another with
  a batch-1 policy call per step, on the first 50 starts, scaled to 500.

bench_floors.py sets the same evaluation against the same floor for both chapters, with
the torch policy the chapters really call. Other work on the machine skews all of it:
the machine and its load average are printed before and after.
"""

import argparse
import time

import mujoco
import numpy as np
import onnxruntime as ort
from chapter_code import BC_PY, REPO_ROOT, machine_line, ratio_line, run_regions
from mujoco import rollout as mj_rollout

from curriculum.common.envs.pusht import PushTBatch, PushTEnv
from curriculum.common.evaluation import EVAL_STARTS, held_out_seeds

POLICY = REPO_ROOT / "results" / "ch1.1-bc" / "default" / "bc_policy.onnx"
TARGET_S = 10.0
FLOOR_MS = 0.10


def bc_rollout():
    """bc.py's own rollout(), its region run with bc.py's imports."""
    return run_regions(BC_PY, ["rollout"])["rollout"]


def session():
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    return ort.InferenceSession(
        str(POLICY), options, providers=["CPUExecutionProvider"]
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--tiny", action="store_true", help="10 starts, 2 sequential: seconds"
    )
    args = parser.parse_args(argv)
    starts, sequential = (10, 2) if args.tiny else (EVAL_STARTS, 50)
    target_s = TARGET_S * starts / EVAL_STARTS
    print(machine_line())
    policy = session()

    def act(obs):
        return policy.run(["action"], {"obs": obs})[0]

    rollout = bc_rollout()
    started = time.perf_counter()
    episodes, _ = rollout(act, PushTBatch(), held_out_seeds(starts))
    batched_s = time.perf_counter() - started
    env_steps = sum(e["steps"] for e in episodes)
    solved = sum(e["success"] for e in episodes)
    print(
        ratio_line(
            f"batched eval, {starts} starts",
            batched_s,
            target_s,
            "s",
            f"{solved} solved, {env_steps} env-steps,"
            f" {1e3 * batched_s / env_steps:.3f} ms each",
        )
    )

    # The physics floor: the same env-steps, mujoco.rollout alone, 500 states at a time.
    env = PushTEnv()
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    states = []
    for seed in held_out_seeds(starts):
        env.reset(seed=seed)
        state = np.empty(mujoco.mj_stateSize(env.model, spec))
        mujoco.mj_getState(env.model, env.data, state, spec)
        states.append(state)
    states = np.array(states)
    controls = np.random.default_rng(0).uniform(-0.4, 0.4, (starts, 1, env.model.nu))
    controls = np.repeat(controls, env.substeps, axis=1)
    datas = [mujoco.MjData(env.model) for _ in range(2)]
    calls = max(1, round(env_steps / starts))
    with mj_rollout.Rollout(nthread=2) as pool:
        started = time.perf_counter()
        for _ in range(calls):
            out, _ = pool.rollout(env.model, datas, states, controls)
            states = out[:, -1]
        floor_s = time.perf_counter() - started
    floor_ms = 1e3 * floor_s / (calls * starts)
    print(
        f"physics floor (mujoco.rollout, 2 threads): {floor_ms:.3f} ms an env-step "
        f"(quiet-machine figure {FLOOR_MS} ms); batched eval / floor: ratio"
        f" {1e3 * batched_s / env_steps / floor_ms:.2f}"
    )

    # The old path: one episode after another, a batch-1 policy call per step.
    started, steps = time.perf_counter(), 0
    for seed in held_out_seeds(sequential):
        obs, done = env.reset(seed=seed), False
        while not done:
            obs, _, done, _ = env.step(act(obs[None])[0])
            steps += 1
    one_by_one_s = time.perf_counter() - started
    per_step = one_by_one_s / steps
    print(
        f"sequential PushTEnv, {sequential} starts: {one_by_one_s:.2f} s"
        f" ({1e3 * per_step:.3f} ms an env-step); at that rate the {starts} starts above"
        f" would take {per_step * env_steps:.1f} s: sequential / batched ratio"
        f" {per_step * env_steps / batched_s:.2f}"
    )
    print(machine_line())


if __name__ == "__main__":
    main()
