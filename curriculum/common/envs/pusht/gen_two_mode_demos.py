"""Write two-mode expert PushT demos: gen_demos.py's dataset, two demonstrators.

    python curriculum/common/envs/pusht/gen_two_mode_demos.py --episodes 500 --seed 0 \
        --out outputs/pusht-two-mode-demos

Episode i starts from reset seed (--seed + i), as in gen_demos.py, and is played by
`TwoModeExpert` in the mode `draw_modes` gives it: circling the block counter-clockwise
(mode 0, the expert of `make demos`) or clockwise (mode 1) on its detours. ``--modes
ccw`` or ``--modes cw`` plays every episode in one mode instead. The dataset is
gen_demos.py's LeRobot v3.0 layout, features and staging (nothing half-written, --force
replaces only a dataset this project wrote), without video, plus one sidecar file,
``modes.json``: the mode names and, per kept episode (by its ``episode_index``), its
reset seed and mode. Only episodes the expert solved are kept, as in gen_demos.py.
"""

import argparse
import json
import sys
import time
from pathlib import Path

from curriculum.common import demos, outputs
from curriculum.common.envs.pusht import gen_demos
from curriculum.common.envs.pusht.pusht_env import PushTEnv
from curriculum.common.envs.pusht.two_mode_expert import (
    MODES,
    TwoModeExpert,
    draw_modes,
)

MODES_FILE = "modes.json"


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog="gen_two_mode_demos.py", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--episodes", type=int, required=True, help="episodes to play")
    parser.add_argument(
        "--seed", type=int, default=0, help="episode i: reset seed SEED + i; the modes"
    )
    parser.add_argument(
        "--modes",
        choices=("both", *MODES),
        default="both",
        help="both: each episode's mode drawn from --seed; otherwise that one mode",
    )
    gen_demos.add_out_flags(parser)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if not 0 <= args.seed < 2**63 - args.episodes:
        parser.error(f"--seed must be in [0, 2**63 - episodes), got {args.seed}")
    problem = gen_demos.out_problem(args.out, args.force)
    if problem:
        parser.error(problem)
    return args


def episode_modes(args) -> list[int]:
    if args.modes == "both":
        return draw_modes(args.episodes, args.seed).tolist()
    return [MODES.index(args.modes)] * args.episodes


def write_dataset(args, root: Path):
    """Roll out and write every episode into `root` (which must not exist yet); return
    the kept episodes' {seed, mode} records and the number discarded."""
    import datasets
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    datasets.disable_progress_bars()
    dataset = LeRobotDataset.create(
        repo_id=demos.REPO_ID,
        fps=PushTEnv.CONTROL_HZ,
        root=root,
        features=gen_demos.features(False, 0),
        use_videos=False,
        video_backend="pyav",
    )
    env, expert = PushTEnv(), TwoModeExpert()
    kept, discarded = [], 0
    try:
        for episode, mode in enumerate(episode_modes(args)):
            expert.mode = mode  # reset() in rollout keeps it: it clears only the phase
            seed = args.seed + episode
            frames, success = gen_demos.rollout(env, expert, seed, False)
            if not success:
                discarded += 1
                continue
            for frame in frames:
                dataset.add_frame({**frame, "task": gen_demos.TASK})
            dataset.save_episode()
            kept.append({"seed": seed, "mode": mode, "frames": len(frames)})
    finally:
        dataset.finalize()  # flush lerobot's writers before the staging folder goes
        env.close()
    return kept, discarded


def read_modes(root: Path) -> list[int]:
    """Each episode's mode (by episode_index) from a dataset this script wrote, or one
    line saying why there is none."""
    path = Path(root) / MODES_FILE
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
        return [int(e["mode"]) for e in record["episodes"]]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise SystemExit(
            f"error: {path}: no per-episode modes ({type(err).__name__}); write the "
            "demos with gen_two_mode_demos.py"
        ) from None


def main(argv=None):
    args = parse_args(argv)
    start = time.perf_counter()
    nothing = f"nothing written to {args.out}"
    with outputs.StagedOutput(
        args.out, gen_demos.KIND, "gen_two_mode_demos", untouched=nothing, create=False
    ) as staged:
        kept, discarded = write_dataset(args, staged.path)
        if not kept:
            sys.exit(f"gen_two_mode_demos: error: no episode solved; {nothing}")
        record = {"modes": list(MODES), "seed": args.seed, "episodes": kept}
        text = json.dumps(record, indent=1, sort_keys=True) + "\n"
        (staged.path / MODES_FILE).write_text(text, encoding="utf-8")
        staged.commit()
    counts = [sum(e["mode"] == m for e in kept) for m in range(len(MODES))]
    print(
        f"wrote {len(kept)} episodes ({counts[0]} {MODES[0]}, {counts[1]} {MODES[1]}) /"
        f" {sum(e['frames'] for e in kept)} frames to {args.out} (discarded"
        f" {discarded}) in {time.perf_counter() - start:.1f} s"
    )
    return 0


def smoke_demos(folder, seed: int) -> Path:
    """8 fresh two-mode demos drawn from `seed` in `folder`/smoke-demos, as
    gen_demos.smoke_demos makes one-mode ones: a --smoke run's own data."""
    data = Path(folder) / "smoke-demos"
    main(["--episodes", "8", "--seed", str(seed), "--out", str(data)])
    return data


if __name__ == "__main__":
    sys.exit(main())
