"""Write scripted-expert PushT demonstrations as a LeRobot (v3.0) dataset.

    python curriculum/common/envs/pusht/gen_demos.py --episodes 500 --seed 0 --out outputs/pusht-demos --no-video

Episode i starts from reset seed (--seed + i). Each frame follows LeRobot's conventions:
``observation.state`` (float32[2], the pusher's x, y: the robot's own state),
``observation.environment_state`` (float32[8], the block's x, y, sin and cos of yaw,
then the target's four), ``action`` (float32[2]) and, unless --no-video,
``observation.image`` (a 96x96 top-down render, stored as video); the names are in
meta/info.json. Only episodes the expert finished successfully are kept; the number
discarded is printed.

Nothing half-written is ever left at --out: the dataset is written into a hidden staging
sibling and renamed into place only once complete (curriculum/common/outputs.py). An
existing non-empty --out is refused unless --force, and --force replaces only a dataset
this project wrote (one with meta/info.json and outputs.MARKER), and only after the new
one is complete. A full disk, a read-only --out or too little memory is one line, and
leaves no staging folder; a second run into the same --out while one is running is
refused.
"""

import argparse
import sys
import time
from pathlib import Path

from tqdm import tqdm

# demos first: it turns the Hub off before lerobot is imported (demos are local only).
from curriculum.common import demos, outputs
from curriculum.common.envs.pusht.offscreen_gl import NoGLError
from curriculum.common.envs.pusht.pusht_env import PushTEnv
from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert

TASK = "Push the T-shaped block onto the target pose."
KIND = "pusht-demos"  # this project's marker kind for a demo dataset
HOLDS = ("meta/info.json",)  # and what such a dataset always has
# pusht.xml's offscreen framebuffer (<global offwidth>): MuJoCo renders no larger.
MAX_IMAGE_SIZE = 480


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog="gen_demos.py", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--episodes", type=int, required=True, help="number of episodes to roll out"
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="episode i uses reset seed SEED + i"
    )
    add_out_flags(parser)
    parser.add_argument(
        "--no-video",
        dest="video",
        action="store_false",
        help="skip rendering (fast); otherwise add an observation.image video stream",
    )
    parser.add_argument(
        "--image-size",
        type=int,
        default=96,
        help="rendered frame width and height, pixels",
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if not 0 <= args.seed < 2**63 - args.episodes:
        parser.error(f"--seed must be in [0, 2**63 - episodes), got {args.seed}")
    if not 8 <= args.image_size <= MAX_IMAGE_SIZE:
        parser.error(
            f"--image-size must be in [8, {MAX_IMAGE_SIZE}], got {args.image_size}"
        )
    problem = out_problem(args.out, args.force)
    if problem:
        parser.error(problem)
    return args


def add_out_flags(parser) -> None:
    """--out and --force, for every script that writes a demo dataset (this one,
    import_demos); `out_problem` judges what they were given."""
    parser.add_argument(
        "--out", type=Path, required=True, help="dataset folder to create"
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace an existing dataset this project wrote at --out "
        "(only once the new one is complete)",
    )


def out_problem(out: Path, force: bool) -> str | None:
    """Why a demo dataset may not be written to ``out`` (with ``--force`` or not), or
    None; for every script that writes one (this one, import_demos)."""
    problem = outputs.refusal(out, KIND, HOLDS)
    if problem:
        return f"--out {problem}"
    if out.is_dir() and any(out.iterdir()) and not force:
        return f"--out {out} already holds a dataset; pass --force to replace it"
    return None


def rollout(env, expert, seed, video):
    """One expert episode: its frames (obs before each action, the action[, the image])
    and success."""
    obs = env.reset(seed=seed)
    expert.reset()
    frames, done, info = [], False, {}
    while not done:
        action = expert.act(obs)
        state, environment_state = PushTEnv.split_obs(obs)
        frame = {
            "observation.state": state,
            "observation.environment_state": environment_state,
            "action": action,
        }
        if video:
            frame["observation.image"] = env.render()
        frames.append(frame)
        obs, _, done, info = env.step(action)
    return frames, bool(info["success"])


def features(video, image_size):
    spec = {
        key: {"dtype": "float32", "shape": (width,), "names": names}
        for key, (width, names) in demos.FEATURES.items()
    }
    if video:
        spec["observation.image"] = {
            "dtype": "video",
            "shape": (image_size, image_size, 3),
            "names": ["height", "width", "channels"],
        }
    return spec


def write_dataset(args, root):
    """Roll out and write every episode into `root` (which must not exist yet)."""
    import datasets  # heavy imports after the cheap argument checks
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    # one bar of our own instead of a "Map:" bar per episode
    datasets.disable_progress_bars()
    dataset = LeRobotDataset.create(
        repo_id=demos.REPO_ID,
        fps=PushTEnv.CONTROL_HZ,
        root=root,
        features=features(args.video, args.image_size),
        use_videos=args.video,
        video_backend="pyav",
    )
    env, expert = PushTEnv(render_size=args.image_size), ScriptedExpert()
    kept, discarded, num_frames = 0, 0, 0
    try:
        for episode in tqdm(range(args.episodes), desc="expert demos", unit="ep"):
            frames, success = rollout(env, expert, args.seed + episode, args.video)
            if not success:
                discarded += 1
                continue
            for frame in frames:
                dataset.add_frame({**frame, "task": TASK})
            dataset.save_episode()
            kept, num_frames = kept + 1, num_frames + len(frames)
    finally:
        # Flush lerobot's buffered writers now, even on failure: left to the garbage
        # collector, they would write into the staging folder after main() has removed
        # it.
        dataset.finalize()
        env.close()
    return kept, discarded, num_frames


def check_rendering(image_size):
    """Fail before any writing when video is asked for but no GL backend can render."""
    env = PushTEnv(render_size=image_size)
    try:
        env.reset(seed=0)
        env.render()
    except NoGLError as error:
        sys.exit(f"gen_demos: error: {error}; or pass --no-video")
    finally:
        env.close()


def main(argv=None):
    args = parse_args(argv)
    if args.video:
        check_rendering(args.image_size)
    start = time.perf_counter()
    # Ctrl-C, SIGTERM, a full disk: one line, and the staging folder goes (outputs.py);
    # it also removes staging folders of ours that a killed run left here
    nothing = f"nothing written to {args.out}"
    with outputs.StagedOutput(
        args.out, KIND, "gen_demos", untouched=nothing, create=False
    ) as staged:
        # the dataset writer makes the folder itself
        kept, discarded, num_frames = write_dataset(args, staged.path)
        if kept == 0:
            sys.exit(
                f"gen_demos: error: the expert solved none of the {args.episodes} "
                f"episodes; {nothing}"
            )
        staged.commit()
    seconds = time.perf_counter() - start
    print(
        f"wrote {kept} episodes / {num_frames} frames to {args.out} (discarded"
        f" {discarded} unsuccessful) in {seconds:.1f} s, {num_frames / seconds:.0f}"
        " frames/s"
    )
    return 0


def smoke_demos(folder, seed: int) -> Path:
    """6 fresh demos drawn from `seed` in `folder`/smoke-demos: a --smoke run's own
    data, made inside its own output folder so that it depends on nothing outside it."""
    data = Path(folder) / "smoke-demos"
    main(["--episodes", "6", "--seed", str(seed), "--out", str(data), "--no-video"])
    return data


if __name__ == "__main__":
    sys.exit(main())
