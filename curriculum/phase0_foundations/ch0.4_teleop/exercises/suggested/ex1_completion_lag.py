# Generated from chapters/phase0_foundations/ch0.4_teleop.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase0_foundations/ch0.4_teleop/exercises/suggested/ex1_completion_lag.py`.
# %% habits.py#setup sha256:84043b6313
"""Chapter 0.4, teleoperation: what a demonstrator's habits cost the policy that copies
them.

A simulated operator (chapter 1.1's scripted expert, sending its commands through one
declared human habit) records --demos demonstrations as a LeRobot dataset; chapter 1.1's
bc.py, unchanged, trains on them; the trained policy is graded on the book's fixed
held-out starts, with the book's success and gym-pusht's score side by side.

    python curriculum/phase0_foundations/ch0.4_teleop/habits.py \
        --habit pause --strength 8
    python curriculum/phase0_foundations/ch0.4_teleop/habits.py --smoke  # tiny, for CI
"""

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

import curriculum
from curriculum.common import demos as demo_data
from curriculum.common.device import tune_cpu
from curriculum.common.envs.pusht import PushTBatch, PushTEnv, ScriptedExpert, gen_demos
from curriculum.common.episode_measures import (
    gym_pusht_summary,
    hesitation,
    max_coverage,
    stall_split,
)
from curriculum.common.evaluation import (
    EVAL_STARTS,
    episode_records,
    held_out_seeds,
    stall_share,
    summary,
)
from curriculum.common.flags import positive, seed
from curriculum.common.outputs import StagedOutput
from curriculum.common.seeding import set_seed

# Each habit and the strengths it takes: what --strength means for it.
HABITS = {
    "none": "no habit: the expert's own commands",
    "pause": "hold still for STRENGTH control steps each time a push is about to begin",
    "noise": "add Gaussian noise of standard deviation STRENGTH to every command",
    "lag": "a heavy hand: send STRENGTH x the last command + (1 - STRENGTH) x the new",
    "hold": "update the command only every STRENGTH steps "
            "(recording at 10/STRENGTH Hz)",
}
BC_PY = Path(curriculum.__file__).parent / "phase1_imitation" / "ch1.1_bc" / "bc.py"

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--habit", choices=tuple(HABITS), default="none",
                    help="; ".join(f"{name}: {what}" for name, what in HABITS.items()))
parser.add_argument("--strength", type=float, default=0.0, help="see --habit")
parser.add_argument("--demos", type=positive(int, most=2000), default=200,
                    help="successful demonstrations to record, an afternoon's session")
parser.add_argument("--demo_seed", type=seed, default=0,
                    help="demo i starts from reset seed DEMO_SEED + i; "
                    "the habit's draws")
parser.add_argument("--seed", type=seed, default=0, help="bc.py's training seed")
parser.add_argument("--epochs", type=positive(int), default=600,
                    help="bc.py's --epochs")
parser.add_argument("--eval_episodes", type=positive(int, most=EVAL_STARTS),
                    default=EVAL_STARTS, help="how many of the fixed held-out starts")
parser.add_argument("--out", type=Path, default=Path("outputs/ch0.4-teleop"),
                    help="this run's folder: new, empty or an earlier run's")
parser.add_argument("--smoke", action="store_true",
                    help="4 demos, 2 epochs, 5 starts: for CI")
args = parser.parse_args()
# What each habit's strength may be: a count of steps, or a fraction.
LIMITS = {"pause": (1, 50), "noise": (1e-3, 1.0), "lag": (1e-3, 0.99), "hold": (2, 10)}
if args.habit == "none" and args.strength != 0:
    parser.error(f"--strength means nothing for --habit none, got {args.strength}")
if args.habit in LIMITS:
    low, high = LIMITS[args.habit]
    if not low <= args.strength <= high:  # `not <=` also refuses NaN
        parser.error(f"--strength for --habit {args.habit} must be in [{low}, {high}], "
                     f"got {args.strength}")
    if args.habit in ("pause", "hold") and args.strength != int(args.strength):
        parser.error(f"--strength for --habit {args.habit} counts steps: a whole "
                     f"number, got {args.strength}")
if args.smoke:
    args.demos, args.epochs, args.eval_episodes = 4, 2, 5
rng = set_seed(args.demo_seed)  # the habit's draws: the same demos for every --seed
out = StagedOutput(args.out, kind="ch0.4-habits-run", program="habits.py")


# %% ex1.py#operator sha256:85f586b853
class Operator:
    """The scripted expert with one human habit between its decision and the pusher.

    act(obs) -> the command actually sent, float32[2] in [-1, 1]; as habits.py's.
    """

    def __init__(self, habit: str, strength: float, rng: np.random.Generator):
        self.habit, self.strength, self.rng = habit, strength, rng
        self.expert = ScriptedExpert()

    def reset(self):
        self.expert.reset()
        self.sent = np.zeros(2)
        self.steps, self.pause_left, self.was_pushing = 0, 0, False

    def act(self, obs):
        wanted = self.expert.act(obs).astype(np.float64)
        if self.habit == "pause":  # a push begins: wait STRENGTH steps before it
            if self.expert.pushing and not self.was_pushing:
                self.pause_left = int(self.strength)
            self.was_pushing = self.expert.pushing
            sent = np.zeros(2) if self.pause_left > 0 else wanted
            self.pause_left = max(self.pause_left - 1, 0)
        elif self.habit == "noise":
            sent = wanted + self.rng.normal(0.0, self.strength, size=2)
        elif self.habit == "lag":
            # ---- YOUR CODE: part last command (self.sent), part the new one --------
            raise NotImplementedError("ex1: write the lag habit; see the exercise card")
        elif self.habit == "hold":  # a slower recorder: every STRENGTH-th decision
            sent = wanted if self.steps % int(self.strength) == 0 else self.sent
        else:
            sent = wanted
        self.sent, self.steps = np.clip(sent, -1.0, 1.0), self.steps + 1
        return self.sent.astype(np.float32)


# %% habits.py#record sha256:fab4dfab57
def record(operator, episodes: int, first_seed: int, root: Path) -> dict:
    """Record `episodes` successful demonstrations into a LeRobot dataset at `root`.

    Episode k starts from reset seed first_seed + k; an episode the operator fails is
    dropped, as a demonstrator would drop it, and the next seed is tried. Returns what
    the session was like: episodes tried and kept, frames, and the operator's own
    stall share (the share of steps in which the pusher barely moves).
    """
    import datasets  # heavy imports after the argument checks
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    datasets.disable_progress_bars()
    dataset = LeRobotDataset.create(
        repo_id=demo_data.REPO_ID, fps=PushTEnv.CONTROL_HZ, root=root,
        features=gen_demos.features(False, 96), use_videos=False)
    env, tried, stalls, frames = PushTEnv(), 0, [], 0
    try:
        while len(stalls) < episodes:
            if tried == 3 * episodes:  # a habit the expert cannot solve through
                sys.exit(f"error: --habit {operator.habit} --strength "
                         f"{operator.strength} solved {len(stalls)} of {tried} "
                         f"episodes; nothing written to {args.out}")
            steps, success = gen_demos.rollout(env, operator, first_seed + tried, False)
            tried += 1
            if not success:
                continue
            for step in steps:
                dataset.add_frame({**step, "task": gen_demos.TASK})
            dataset.save_episode()
            pusher = np.stack([step["observation.state"] for step in steps])[:, None]
            stalls.append(float(stall_share(pusher, [len(steps) - 1])[0]))
            frames += len(steps)
    finally:
        dataset.finalize()  # flush lerobot's writers before the folder moves
        env.close()
    return {"demos": episodes, "tried": tried, "frames": frames,
            "mean_stall_share": round(float(np.mean(stalls)), 6)}


# %% habits.py#train sha256:bb8ff4824c
def train(data: Path, folder: Path) -> dict:
    """Chapter 1.1's bc.py on `data`, exactly as a reader would run it, its run moved
    to `folder`; returns its metrics. bc.py stages its own output, and refuses a folder
    inside another staged one, so it trains into a temporary folder first."""
    with tempfile.TemporaryDirectory(prefix="habits-bc-") as scratch:
        run = Path(scratch) / "bc"
        command = [sys.executable, str(BC_PY), "--data", str(data), "--out", str(run),
                   "--seed", str(args.seed), "--epochs", str(args.epochs),
                   "--eval_episodes", str(args.eval_episodes), "--device", "cpu",
                   "--no-rerun"]  # cpu: repeatable bit for bit
        if subprocess.run(command).returncode != 0:  # bc.py's output is the progress
            sys.exit(f"error: bc.py failed on {data}; its output is above")
        shutil.move(run, folder)
    return json.loads((folder / "metrics.json").read_text(encoding="utf-8"))


# %% habits.py#grade sha256:87d90e76f9
def grade(policy, seeds) -> list:
    """bc.py's rollout again, keeping what its records leave out: each episode's best
    coverage (gym-pusht's score and success) and how it hesitated besides stalling."""
    envs = PushTBatch()
    obs = envs.reset(seeds)
    start_distance = PushTEnv.block_target_distance(obs)
    returns, done = np.zeros(len(seeds)), np.zeros(len(seeds), dtype=bool)
    pusher, block, coverage = [obs[:, :2]], [obs[:, 2:4]], []
    while not done.all():
        with torch.no_grad():
            action = policy(torch.from_numpy(obs)).numpy()
        obs, reward, done, info = envs.step(action)
        returns += reward
        pusher.append(obs[:, :2])
        block.append(obs[:, 2:4])
        coverage.append(info["coverage"])
    pusher, block = np.stack(pusher), np.stack(block)
    records = episode_records(seeds, start_distance, pusher, returns, info, envs.steps)
    best = max_coverage(np.stack(coverage), envs.steps)
    moves = hesitation(pusher, block, envs.steps)
    for n, record in enumerate(records):
        record["max_coverage"] = round(float(best[n]), 6)
        record["no_progress_share"] = round(float(moves["no_progress_share"][n]), 6)
    return records


# %% habits.py#main sha256:346ad4cf78
session = record(Operator(args.habit, args.strength, rng), args.demos, args.demo_seed,
                 out.path / "demos")
print(f"demos: {session['demos']} kept of {session['tried']} tried, "
      f"{session['frames']} frames, operator stall share {session['mean_stall_share']}")
bc = train(out.path / "demos", out.path / "bc")
tune_cpu("cpu")  # as bc.py graded it: one thread, denormals flushed
policy = torch.export.load(out.path / "bc" / "bc_policy.pt2").module()
episodes = grade(policy, held_out_seeds(args.eval_episodes))
# The same network on the same starts must solve the same starts as in bc.py's own run.
mismatch = [b["seed"] for e, b in zip(episodes, bc["episodes"], strict=True)
            if {key: e[key] for key in b} != b]
if mismatch:
    sys.exit(f"error: the exported policy's rollouts disagree with bc.py's at starts "
             f"{mismatch[:5]}; nothing saved")
best = np.array([e["max_coverage"] for e in episodes])
metrics = {name: getattr(args, name) for name in
           ("habit", "strength", "demos", "demo_seed", "seed", "epochs",
            "eval_episodes", "smoke")} | {
    "session": session, "final_val_loss": bc["final_val_loss"],
    "episodes": episodes, "stall_split": stall_split(episodes),
    "mean_no_progress_share": round(float(np.mean(
        [e["no_progress_share"] for e in episodes])), 6),
} | summary(episodes) | gym_pusht_summary(best)
(out.path / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True)
                                       + "\n", encoding="utf-8")
out.commit()  # --out now holds this run: demos, bc.py's run and metrics.json
print(f"{metrics['successes']}/{args.eval_episodes} starts solved (gym-pusht: "
      f"{metrics['gym_pusht_successes']} reached 95 % coverage, score "
      f"{metrics['gym_pusht_score']:.3f}): {args.out}")
