"""Per-step cost against its floor, for both chapters' default configurations (issue
33): printed figures and ratios, never assertions.

    python benchmarks/bench_floors.py            # minutes
    python benchmarks/bench_floors.py --tiny     # the same code path in seconds

For chapter 1.1 (bc.py: 10 -> 512 -> 512 -> 2 MLP, batch 128, MSE, fused Adam, cosine)
and chapter 1.2 (chunking.py: the same MLP with a K * 2 head, K = 4, l1 over the chunk,
through curriculum/common/training.py's fit), in one process:

- training step: the chapter's own setup, data, model and train regions, run in process
  on --epochs of demos (benchmarks/chapter_code.py execs them with the script's
  argv), its ms/step as the chapter computes it; beside the floor: the 8 matmuls of
  the same step alone (3 forward, 2 + 2 + 1 backward, same shapes and layouts, into
  preallocated outputs) on the same one thread, as many times as the run took steps.
  Target <= 1.3x. (No dataset was given: 100 fresh demos; a step's cost does not
  depend on how many frames it draws from.)
- evaluation: the chapter's own rollout() and policy call (bc.py's act, chunking.py's
  plan, the committed default weights from results/ loaded into the chapter's class)
  over PushTBatch on the 500 held-out starts, per env-step; beside the floor:
  mujoco.rollout (a Rollout(nthread=2) pool, PushTBatch's two threads) stepping the
  same episodes from the same mj_getState(mjSTATE_FULLPHYSICS) starts with the same
  actions, 50 substeps a control step, only the rows still running, one call a control
  step (the policy must see each step's observation). Target <= 1.5x.

Where the gap may be (a reading of the two steps, not something this benchmark
measures; profile before acting on it):
- training: the step is the matmuls plus a few dozen small ops, each paying torch's
  dispatch (autograd nodes, the scaling and clamp in forward, mse_loss, fused Adam's
  one kernel, zero_grad, the scheduler's Python). The per-op overhead, not the
  arithmetic, would be the gap; the levers are fewer ops (the scaling folded into the
  first layer while training), torch.compile of the step, or a larger batch per step.
- evaluation: mujoco's physics is the same in both; the rest is Python per control step
  (PushTBatch's per-episode loop over 500 MjData and its ThreadPoolExecutor hand-off,
  the qpos gather, the vectorized coverage) and the policy call on 500 rows. The
  levers are a batched qpos read and stepping with mujoco.rollout itself (which changes
  trajectories: PushTBatch's docstring says why it does not).

Each arm alternates with its floor --rounds times and the best of each is kept: other
work on the machine skews all of it (the machine and load average are printed), and a
floor measured minutes apart from its arm would compare two different machines.
"""

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from chapter_code import (
    BC_PY,
    CHUNKING_PY,
    REPO_ROOT,
    floor_line,
    machine_line,
    run_regions,
)

TRAIN_TARGET, EVAL_TARGET = 1.3, 1.5
# --tiny's figures come from a smoke run (a few steps, 10 starts): said on each line
TINY_NOTE = "; --tiny: a smoke run's figures, not the default configuration's"
POLICIES = {
    BC_PY: REPO_ROOT / "results" / "ch1.1-bc" / "default" / "bc_policy.onnx",
    CHUNKING_PY: REPO_ROOT
    / "results"
    / "ch1.2-chunking"
    / "default"
    / "chunk_policy.onnx",
}


def chapter(script: Path, argv: list[str]) -> dict:
    """The chapter's setup, data, model and train regions run in process, as
    `python SCRIPT ARGV` runs them up to its evaluation; its namespace."""
    saved = sys.argv
    sys.argv = [str(script), *argv]
    try:
        namespace = run_regions(script, ["setup", "data", "model", "train"])
    finally:
        sys.argv = saved
    namespace["out"].__exit__(None, None, None)  # staging dropped, handlers restored
    return namespace


def gemm_floor_ms(batch: int, hidden: int, obs_dim: int, out_dim: int, steps: int):
    """ms of the 8 matmuls of one training step of obs -> hidden -> hidden -> out at
    `batch`, alone, in nn.Linear's layouts (x @ W.T forward; g @ W and g.T @ x back),
    averaged over `steps` steps on the threads torch has now."""
    import torch

    torch.manual_seed(0)
    x = torch.randn(batch, obs_dim)
    w1, w2 = torch.randn(hidden, obs_dim), torch.randn(hidden, hidden)
    w3 = torch.randn(out_dim, hidden)
    h1, h2 = torch.randn(batch, hidden), torch.randn(batch, hidden)
    g3 = torch.randn(batch, out_dim)  # the loss's gradient at the output
    # (left, right, out): forward, then layer 3, 2 and 1 backward (no grad of the input)
    products = [
        (x, w1.T, torch.empty(batch, hidden)),
        (h1, w2.T, torch.empty(batch, hidden)),
        (h2, w3.T, torch.empty(batch, out_dim)),
        (g3.T, h2, torch.empty(out_dim, hidden)),
        (g3, w3, torch.empty(batch, hidden)),
        (h1.T, h2, torch.empty(hidden, hidden)),
        (h2, w2, torch.empty(batch, hidden)),
        (h1.T, x, torch.empty(hidden, obs_dim)),
    ]
    for _ in range(20):  # warm up
        for left, right, out in products:
            torch.mm(left, right, out=out)
    started = time.perf_counter()
    for _ in range(steps):
        for left, right, out in products:
            torch.mm(left, right, out=out)
    return 1e3 * (time.perf_counter() - started) / steps


def committed_policy(namespace: dict, script: Path) -> None:
    """Load the chapter's committed default weights (kept in results/ as ONNX, whose
    initializers carry the state dict's names) into the policy it built."""
    import onnx
    import torch
    from onnx import numpy_helper

    found = {
        i.name: torch.from_numpy(numpy_helper.to_array(i).copy())
        for i in onnx.load(POLICIES[script]).graph.initializer
    }
    policy = namespace["policy"]
    policy.load_state_dict({name: found[name] for name in policy.state_dict()})
    policy.eval()


def rollout_floor_s(seeds, episodes, actions, threads: int) -> float:
    """Seconds for mujoco.rollout to step the same episodes: from each start's
    mjSTATE_FULLPHYSICS state, with the actions they took, one call per control step
    over the rows still running, 50 substeps each."""
    import mujoco
    from mujoco import rollout as mj_rollout

    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    states = []
    for seed in seeds:
        env.reset(seed=seed)
        state = np.empty(mujoco.mj_stateSize(env.model, spec))
        mujoco.mj_getState(env.model, env.data, state, spec)
        states.append(state)
    states = np.array(states)
    steps = np.array([e["steps"] for e in episodes])
    # PushTBatch's control rule; one row per running episode, tiled over the substeps
    controls = np.clip(np.asarray(actions, np.float64), -1, 1) * PushTEnv.MAX_SPEED
    plan = []
    for t in range(int(steps.max())):
        rows = np.flatnonzero(steps > t)
        plan.append((rows, np.ascontiguousarray(controls[t, rows][:, None, :])))
    datas = [mujoco.MjData(env.model) for _ in range(threads)]
    with mj_rollout.Rollout(nthread=threads) as pool:
        started = time.perf_counter()
        for rows, control in plan:
            out, _ = pool.rollout(
                env.model, datas, states[rows], control, nstep=env.substeps
            )
            states[rows] = out[:, -1]
        return time.perf_counter() - started


def measure(
    script: Path, argv: list[str], eval_starts: int, rounds: int, tiny: bool = False
) -> None:
    """Both figures of one chapter: its training step and its evaluation, each beside
    its floor, measured in ROUNDS that alternate the two arms (so a change in the
    machine's load hits both), the best round of each arm kept."""
    import torch

    from curriculum.common.envs.pusht import PushTBatch
    from curriculum.common.evaluation import held_out_seeds

    name = script.name
    step_ms, floor_ms = [], []
    for _ in range(rounds):
        namespace = chapter(script, argv)
        args = namespace["args"]
        if script == BC_PY:
            steps, seconds = namespace["step"], namespace["train_seconds"]
            out_dim = 2
        else:
            fitted = namespace["fitted"]
            steps, seconds = fitted["steps"], fitted["seconds"]
            out_dim = namespace["K"] * 2
        step_ms.append(1e3 * seconds / steps)
        floor_ms.append(
            gemm_floor_ms(args.batch_size, args.hidden_dim, 10, out_dim, steps)
        )
    threads = torch.get_num_threads()  # the chapter's own (tune_cpu: one)
    print(
        floor_line(
            f"{name} train step (batch {args.batch_size}, hidden {args.hidden_dim},"
            f" out {out_dim}, {threads} thread{'s' * (threads > 1)}, {steps} steps)",
            min(step_ms),
            min(floor_ms),
            TRAIN_TARGET,
            "ms",
            f"floor: its 8 GEMMs alone; best of {rounds}" + TINY_NOTE * tiny,
        ),
        flush=True,
    )

    committed_policy(namespace, script)
    seeds = held_out_seeds(eval_starts)
    if script == BC_PY:
        run_regions(script, ["rollout", "eval"], namespace, only={"rollout", "act"})
        rollout = namespace["rollout"]

        def play():
            return rollout(namespace["act"], PushTBatch(), seeds)
    else:
        run_regions(
            script,
            ["ensemble", "rollout", "eval"],
            namespace,
            only={"ensembled", "rollout", "plan"},
        )
        rollout = namespace["rollout"]

        def play():  # evaluate()'s call, as the default run makes it
            return rollout(
                namespace["plan"], PushTBatch(), seeds, args.n_action_steps, None
            )

    eval_s, floor_s = [], []
    for _ in range(rounds):
        started = time.perf_counter()
        episodes, trace = play()
        eval_s.append(time.perf_counter() - started)
        floor_s.append(rollout_floor_s(seeds, episodes, trace["action"], threads=2))
    env_steps = sum(e["steps"] for e in episodes)
    print(
        floor_line(
            f"{name} eval env-step ({eval_starts} starts, {env_steps} env-steps,"
            f" {sum(e['success'] for e in episodes)} solved, PushTBatch 2 threads)",
            1e3 * min(eval_s) / env_steps,
            1e3 * min(floor_s) / env_steps,
            EVAL_TARGET,
            "ms",
            f"floor: mujoco.rollout, nthread=2; best of {rounds}" + TINY_NOTE * tiny,
        ),
        flush=True,
    )


def demos(data: Path, work: Path, episodes: int) -> Path:
    """`data` if it holds a dataset, else `episodes` fresh expert demos in `work`."""
    if (data / "meta" / "info.json").is_file():
        return data
    made = work / "demos"
    command = [sys.executable, "curriculum/common/envs/pusht/gen_demos.py"]
    command += ["--episodes", str(episodes), "--seed", "0", "--out", str(made)]
    subprocess.run([*command, "--no-video"], cwd=REPO_ROOT, check=True, timeout=900)
    return made


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--tiny",
        action="store_true",
        help="seconds: each chapter's --smoke, 10 starts (the ratios mean little)",
    )
    parser.add_argument(
        "--data",
        type=Path,
        default=REPO_ROOT / "outputs" / "pusht-demos",
        help="demos to train on (100 fresh ones in a temp dir if absent)",
    )
    parser.add_argument("--epochs", type=int, default=20, help="of each training")
    parser.add_argument(
        "--rounds", type=int, default=3, help="alternations of each arm and its floor"
    )
    args = parser.parse_args(argv)
    print(machine_line(), flush=True)
    work = Path(tempfile.mkdtemp(prefix="bench-floors-"))
    try:
        if args.tiny:
            common, starts, rounds = ["--smoke"], 10, 1
        else:
            data = demos(args.data, work, episodes=100)
            common = ["--data", str(data), "--epochs", str(args.epochs)]
            starts, rounds = 500, args.rounds
        for script in (BC_PY, CHUNKING_PY):
            out = work / script.stem
            argv = [*common, "--no-rerun", "--device", "cpu", "--out", str(out)]
            measure(script, argv, starts, rounds, tiny=args.tiny)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(machine_line())


if __name__ == "__main__":
    main()
