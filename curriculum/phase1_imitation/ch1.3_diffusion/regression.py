"""Chapter 1.3's regression arms: chapter 1.1's bc.py or chapter 1.2's chunking.py, run
unchanged, then its exported policy graded again by the rollout that grades the
diffusion policy (chunks.receding_rollout), so every arm of the chapter's comparison
reports the same figures: gym-pusht's score beside the book's success, stalls split by
outcome, hesitation, and which way round the block each episode went.

    python curriculum/phase1_imitation/ch1.3_diffusion/regression.py --program bc \
        --seed 0 --data outputs/pusht-two-mode-demos --out OUT

OUT holds the program's own run (OUT/run, as the program wrote it) and metrics.json:
the program's headline flags and losses, the regraded episodes and chunks.graded's
summary. The regraded episodes must equal the program's own records, key for key, or
nothing is saved: the exported policy is the network the program graded.
"""

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import torch

from curriculum.common import evaluation
from curriculum.common.chunks import graded, receding_rollout
from curriculum.common.device import tune_cpu
from curriculum.common.envs.pusht import PushTBatch
from curriculum.common.flags import seed
from curriculum.common.outputs import StagedOutput

PHASE1 = Path(__file__).resolve().parent.parent
PROGRAMS = {  # name -> (script, its exported torch program)
    "bc": (PHASE1 / "ch1.1_bc" / "bc.py", "bc_policy.pt2"),
    "chunking": (PHASE1 / "ch1.2_chunking" / "chunking.py", "chunk_policy.pt2"),
}
KEPT = (
    "seed",
    "epochs",
    "eval_episodes",
    "smoke",
    "chunk_size",
    "n_action_steps",
    "loss",
    "final_train_loss",
    "final_val_loss",
    "parity_delta",
)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--program", choices=sorted(PROGRAMS), required=True)
    parser.add_argument(
        "--data",
        type=Path,
        default=Path("outputs/pusht-two-mode-demos"),
        help="the demos the program trains on (ignored with --smoke)",
    )
    parser.add_argument("--seed", type=seed, default=0, help="the program's --seed")
    parser.add_argument("--smoke", action="store_true", help="the program's --smoke")
    parser.add_argument(
        "--out",
        type=Path,
        required=True,
        help="this run's folder: new, empty or an earlier run's",
    )
    args = parser.parse_args(argv)
    if not args.smoke and not args.data.is_dir():
        sys.exit(f"error: --data {args.data}: no such folder")
    script, exported = PROGRAMS[args.program]
    out = StagedOutput(args.out, kind="regression-run", program="regression.py")
    with tempfile.TemporaryDirectory(prefix="regression-") as scratch:
        run = Path(scratch) / "run"  # a program refuses a folder inside a staged one
        command = [
            sys.executable,
            str(script),
            "--seed",
            str(args.seed),
            "--out",
            str(run),
            "--device",
            "cpu",
            "--no-rerun",
        ]  # cpu: bit for bit
        command += ["--smoke"] if args.smoke else ["--data", str(args.data)]
        if subprocess.run(command).returncode != 0:  # its own output is the progress
            sys.exit(f"error: {script.name} failed; its output is above; nothing saved")
        shutil.move(run, out.path / "run")
    own = json.loads((out.path / "run" / "metrics.json").read_text(encoding="utf-8"))
    if own.get("ensemble") is not None:
        sys.exit("error: an ensembled chunk policy is not graded here; nothing saved")
    tune_cpu("cpu")  # as the program graded it: one thread, denormals flushed
    policy = torch.export.load(out.path / "run" / exported).module()
    steps = own.get("n_action_steps", 1)  # bc.py: one action a plan

    def plan(obs):
        with torch.no_grad():
            actions = policy(torch.from_numpy(obs)).numpy()
        return actions if actions.ndim == 3 else actions[:, None]  # (N, K, 2)

    seeds = evaluation.held_out_seeds(own["eval_episodes"])
    episodes, _, _ = receding_rollout(plan, PushTBatch(), seeds, steps)
    mismatch = [
        b["seed"]
        for e, b in zip(episodes, own["episodes"], strict=True)
        if {key: e[key] for key in b} != b
    ]
    if mismatch:
        sys.exit(
            f"error: the exported policy's rollouts disagree with {script.name}'s at "
            f"starts {mismatch[:5]}; nothing saved"
        )
    data = "smoke" if args.smoke else args.data.name
    metrics = (
        {"program": args.program, "data": data}
        | {key: own[key] for key in KEPT if key in own}
        | {"n_action_steps": steps, "episodes": episodes}
        | graded(episodes)
    )
    (out.path / "metrics.json").write_text(
        json.dumps(metrics, indent=2, sort_keys=True) + "\n", encoding="utf-8"
    )
    out.commit()
    print(
        f"{metrics['successes']}/{len(seeds)} solved (gym-pusht: "
        f"{metrics['gym_pusht_successes']} reached 95 % coverage, score "
        f"{metrics['gym_pusht_score']:.3f}); sides {metrics['sides']}: {args.out}"
    )


if __name__ == "__main__":
    main()
