"""Grade the policy a page runs: an exported ONNX file (what the playground and a
reader's onnxruntime load), or the scripted expert, on the fixed held-out starts.

A program grades its torch network as it trains it; the file it exports is another
implementation of the same function, and in closed loop a difference of about 1e-6 a
call can move an episode's outcome. So the exported file is graded on its own here,
with the rollout that grades every chunk policy of the book (chunks.receding_rollout):
the book's success, gym-pusht's figures (best coverage, success at 0.95, the clipped
score), stalls split by outcome and the hesitation shares (each also for solved and
for failed episodes apart: `by_outcome`), start by start, so a page
can pair it with the torch policy's own episodes. A chunk policy's file says how many
actions of each plan to run (its `zero2robot.n_action_steps`); a one-action policy runs
one. `--expert` grades the scripted expert the same way, one per episode, so the demos'
source has gym-pusht's figures too.

    python curriculum/common/grade_policy.py \
        --policy results/ch1.1-bc/default/bc_policy.onnx --out OUT
    python curriculum/common/grade_policy.py --expert --out OUT
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from curriculum.common import evaluation
from curriculum.common.chunks import graded, receding_rollout
from curriculum.common.envs.pusht import PushTBatch
from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert
from curriculum.common.flags import positive
from curriculum.common.outputs import StagedOutput


def onnx_planner(path: Path):
    """(plan, n_action_steps, what) for an ONNX policy of tensor contract v1 (one
    action) or v2 (a chunk): one onnxruntime thread, as the programs grade on one."""
    import onnxruntime

    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = 1
    session = onnxruntime.InferenceSession(str(path), options)
    meta = session.get_modelmeta().custom_metadata_map
    steps = int(meta.get("zero2robot.n_action_steps", 1))
    name = session.get_inputs()[0].name

    def plan(obs):
        actions = session.run(None, {name: obs.astype(np.float32)})[0]
        return actions if actions.ndim == 3 else actions[:, None]  # (N, K, 2)

    return plan, steps, meta.get("zero2robot.tensor_contract", "?")


def expert_planner(n: int):
    """(plan, 1): one ScriptedExpert per episode, each reset as at a start."""
    experts = [ScriptedExpert() for _ in range(n)]
    for expert in experts:
        expert.reset()

    def plan(obs):
        return np.stack([e.act(o) for e, o in zip(experts, obs, strict=True)])[:, None]

    return plan, 1


def by_outcome(episodes: list) -> dict:
    """For solved and for failed episodes: how many, their means of the per-episode
    no-progress and reversal shares, and the medians of the pusher's path and net
    displacement (m): where a policy dithers or wanders, told apart by how the episode
    ended (None where no episode is in the group). The stall share split the same way
    is graded's `stall_split`."""
    split = {}
    for name, solved in (("solved", True), ("failed", False)):
        group = [e for e in episodes if bool(e["success"]) == solved]
        split[name] = {"episodes": len(group)} | {
            key: (round(float(reduce([e[field] for e in group])), 6) if group else None)
            for key, field, reduce in (
                ("mean_no_progress_share", "no_progress_share", np.mean),
                ("mean_reversal_share", "reversal_share", np.mean),
                ("median_path_m", "pusher_path_m", np.median),
                ("median_net_m", "pusher_net_m", np.median),
            )
        }
    return split


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--policy", type=Path, help="an exported .onnx policy file")
    source.add_argument("--expert", action="store_true", help="the scripted expert")
    parser.add_argument(
        "--eval_episodes",
        type=positive(int, most=evaluation.EVAL_STARTS),
        default=evaluation.EVAL_STARTS,
        help="how many of the fixed held-out starts to roll out (all 500)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("outputs/graded-policy"),
        help="this run's folder (metrics.json): new, empty or an earlier grade's",
    )
    args = parser.parse_args(argv)
    if args.policy is not None and not args.policy.is_file():
        sys.exit(f"error: --policy {args.policy}: no such file")
    out = StagedOutput(args.out, kind="policy-grade", program="grade_policy.py")
    seeds = evaluation.held_out_seeds(args.eval_episodes)
    if args.expert:
        (plan, steps), graded_what = expert_planner(len(seeds)), "scripted expert"
    else:
        try:
            plan, steps, contract = onnx_planner(args.policy)
        except Exception as error:  # onnxruntime's own message names what is wrong
            sys.exit(f"error: --policy {args.policy}: not an ONNX policy ({error})")
        graded_what = f"onnx policy (tensor contract {contract})"
    try:
        episodes, _, plans = receding_rollout(plan, PushTBatch(), seeds, steps)
    except ValueError as error:  # a NaN action names its start; nothing is saved
        sys.exit(f"error: {error}; nothing saved")
    metrics = {
        "graded": graded_what,
        "n_action_steps": steps,
        "eval_episodes": len(seeds),
        "episodes": episodes,
        "by_outcome": by_outcome(episodes),
    } | graded(episodes)
    (out.path / "metrics.json").write_text(
        json.dumps(metrics, indent=2, sort_keys=True) + "\n", encoding="utf-8"
    )
    out.commit()
    print(
        f"{graded_what}: {metrics['successes']}/{len(seeds)} solved, {plans} plans "
        f"(gym-pusht: {metrics['gym_pusht_successes']} reached 95 % coverage, score "
        f"{metrics['gym_pusht_score']:.3f}): {args.out}"
    )


if __name__ == "__main__":
    main()
