"""Chapter 1.4's own-corrections loop (HG-DAgger): the reader's corrections, recorded in
the page, join the demos as a LeRobot (v3.0) dataset that dagger.py retrains on.

    python curriculum/phase1_imitation/ch1.4_dagger/aggregate_corrections.py \\
        --corrections zero2robot-pusht-corrections.json --data outputs/pusht-demos \\
        --out outputs/pusht-demos-corrected
    python curriculum/phase1_imitation/ch1.4_dagger/dagger.py --iterations 1 \\
        --data outputs/pusht-demos-corrected --out outputs/ch1.4-corrected

The dataset is --data's episodes, then one episode per correction segment (what the
reader saw at each step, and what they sent as its label), with gen_demos.py's features,
written by lerobot's own writer as import_demos.py writes a recording. A segment starts
where the reader took the pusher over and ends where they handed it back (or the episode
ended), so it is an episode that starts mid-table; dagger.py splits it by episode like
any other.

The file (the page's "Download corrections"), schema ``SCHEMA``, version ``VERSION``::

    {"schema": "zero2robot/pusht-corrections", "version": 1,
     "model_sha256": "<sha256 of the pusht.xml the page loaded>", "control_hz": 10,
     "obs_layout": [...PushTEnv.OBS_LAYOUT], "act_layout": [...PushTEnv.ACT_LAYOUT],
     "policy": "the policy that ran (its file name)",
     "segments": [
       {"seed": 30000,                  # the reset seed of the episode's start
        "placed": false,                # the reader's hand moved the block first
        "start_step": 12,               # the episode's control step at the take-over
        "input": "keys",                # what drove: one of import_demos.INPUTS
        "observations": [[10 numbers], ...],  # what the reader saw before each action
        "actions": [[2 numbers], ...],        # what they sent, in [-1, 1]: the labels
        "policy_actions": [[2 numbers], ...], # what the policy would have sent
        "expert_actions": [[2 numbers], ...], # the scripted expert's, riding along
        "expert_pushing": [true, ...]},       # the expert's phase after each step
       ...]}

Refused, in one line naming the file (and the segment and field where there is one),
with a non-zero exit and nothing written: a file that cannot be read, is empty, over
import_demos.MAX_BYTES or not JSON; another schema or version; layouts or a control rate
that are not PushTEnv's; a ``model_sha256`` that is not this checkout's pusht.xml (the
file was recorded on another model); no segments; a segment of 0 steps, of more than
PushTEnv.MAX_STEPS, or whose lists differ in length; a number that is not finite (NaN),
an observation off the table, an action out of [-1, 1]; a seed that is a demo seed or a
held-out evaluation start (import_demos's rule: the policy would be graded on a start
it trained on); the same segment twice. --data must be a PushT demo dataset
(curriculum/common/demos.py's checks), --out a new folder or one this project wrote
(``--force`` replaces it once the new one is complete).
"""

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[3]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from curriculum.common import outputs  # noqa: E402
from curriculum.common.envs.pusht import gen_demos, import_demos  # noqa: E402
from curriculum.common.envs.pusht.import_demos import BadDemos  # noqa: E402
from curriculum.common.envs.pusht.pusht_env import PushTEnv  # noqa: E402

SCHEMA = "zero2robot/pusht-corrections"
VERSION = 1
LISTS = ("observations", "actions", "policy_actions", "expert_actions")
WIDTHS = {"observations": PushTEnv.OBS_DIM} | {
    key: PushTEnv.ACT_DIM for key in LISTS[1:]
}


def parse_corrections(text: str, name: str) -> list[dict]:
    """The file's segments, checked field by field; BadDemos (one line) on the first
    problem."""
    data = import_demos._json(text, name)
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        got = data.get("schema") if isinstance(data, dict) else None
        raise BadDemos(f"{name}: not a {SCHEMA} file (schema {json.dumps(got)})")
    version = data.get("version")
    if type(version) is not int or version != VERSION:
        raise BadDemos(
            f"{name}: schema version {json.dumps(version)}; this command reads version"
            f" {VERSION}"
        )
    recorded, ours = data.get("model_sha256"), import_demos.model_sha256()
    if recorded != ours:
        raise BadDemos(
            f"{name}: model_sha256: recorded on another model (the file's pusht.xml is"
            f" {str(recorded)[:12]}, this checkout's {ours[:12]}): record the"
            " corrections again on this checkout's page"
        )
    for key, expected in (
        ("obs_layout", list(PushTEnv.OBS_LAYOUT)),
        ("act_layout", list(PushTEnv.ACT_LAYOUT)),
        ("control_hz", PushTEnv.CONTROL_HZ),
    ):
        got = data.get(key)
        if isinstance(got, bool | float) or got != expected:
            raise BadDemos(
                f"{name}: {key} is {json.dumps(got)}, but PushTEnv's is"
                f" {json.dumps(expected)}"
            )
    segments = data.get("segments")
    if not isinstance(segments, list) or not segments:
        raise BadDemos(
            f"{name}: segments: the file holds no corrections (an empty or missing"
            " list): take over in the page before you download"
        )
    parsed = [_segment(s, f"{name}: segment {i}") for i, s in enumerate(segments)]
    seen = {}
    for i, segment in enumerate(parsed):
        key = hashlib.sha256(segment["observations"].tobytes()).hexdigest()
        if key in seen:
            raise BadDemos(
                f"{name}: segments {seen[key]} and {i}: the same segment twice; keep"
                " one of them"
            )
        seen[key] = i
    return parsed


def _segment(segment, where: str) -> dict:
    if not isinstance(segment, dict):
        raise BadDemos(f"{where}: not an object")
    seed = segment.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise BadDemos(f"{where}: seed: {json.dumps(seed)} is not a reset seed")
    for seeds, what in (
        (import_demos.HELD_OUT, "a held-out evaluation start"),
        (import_demos.DEMO_SEEDS, "a demo seed"),
    ):
        if seed in seeds:
            raise BadDemos(
                f"{where}: seed: {seed} is {what}: dagger.py would train on a start it"
                f" is graded on, or repeat a demo's; record on the page's starts"
                f" ({import_demos.RECORD_SEEDS.start}.."
                f"{import_demos.RECORD_SEEDS.stop - 1})"
            )
    for key in ("placed",):
        if not isinstance(segment.get(key), bool):
            raise BadDemos(
                f"{where}: {key}: {json.dumps(segment.get(key))} is not a bool"
            )
    if segment.get("input") not in import_demos.INPUTS:
        raise BadDemos(
            f"{where}: input: {json.dumps(segment.get('input'))} is not one of"
            f" {', '.join(import_demos.INPUTS)}"
        )
    steps = segment.get("actions")
    if steps == []:
        raise BadDemos(f"{where}: actions: a segment of 0 steps teaches nothing")
    arrays = {}
    for key in LISTS:
        value = segment.get(key)
        if not isinstance(value, list) or not value:
            raise BadDemos(f"{where}: {key}: expected a non-empty list")
        if len(value) != len(steps):
            raise BadDemos(
                f"{where}: {key}: {len(value)} entries for {len(steps)} actions (one"
                " each per step)"
            )
        arrays[key] = np.array(
            [
                import_demos.finite_numbers(v, WIDTHS[key], f"{where}: {key}[{t}]")
                for t, v in enumerate(value)
            ],
            dtype=np.float32,
        )
    if len(steps) > PushTEnv.MAX_STEPS:
        raise BadDemos(
            f"{where}: actions: {len(steps)} steps, but an episode ends after at most"
            f" {PushTEnv.MAX_STEPS} (PushTEnv.MAX_STEPS)"
        )
    for t, o in enumerate(arrays["observations"].tolist()):
        import_demos._on_table(o, PushTEnv.OBS_LAYOUT, f"{where}: observations[{t}]")
    for t, a in enumerate(arrays["actions"]):
        if np.abs(a).max() > 1.0:
            raise BadDemos(f"{where}: actions[{t}]: {a.tolist()} is outside [-1, 1]")
    pushing = segment.get("expert_pushing")
    if not (
        isinstance(pushing, list)
        and len(pushing) == len(steps)
        and all(isinstance(p, bool) for p in pushing)
    ):
        raise BadDemos(f"{where}: expert_pushing: expected one bool per step")
    return {"seed": seed, **arrays}


def demo_episodes(columns: dict) -> list[dict]:
    """load_demos' columns as episodes ({"observations", "actions"}), in order."""
    obs = np.concatenate(
        [columns["observation.state"], columns["observation.environment_state"]], axis=1
    )
    ids = columns["episode_index"]
    return [
        {"observations": obs[ids == i], "actions": columns["action"][ids == i]}
        for i in np.unique(ids)
    ]


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="aggregate_corrections.py", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--corrections",
        type=Path,
        required=True,
        help="the JSON file the page's Download corrections saved",
    )
    parser.add_argument(
        "--data",
        type=Path,
        default=Path("outputs/pusht-demos"),
        help="the LeRobot v3.0 demos the corrections join (make demos)",
    )
    gen_demos.add_out_flags(parser)
    args = parser.parse_args(argv)
    problem = gen_demos.out_problem(args.out, args.force)
    if problem:
        parser.error(f"{problem}; nothing written")
    for flag, path in (("--corrections", args.corrections), ("--data", args.data)):
        if args.out.exists() and path.resolve().is_relative_to(args.out.resolve()):
            parser.error(
                f"{flag} {path} lies inside --out {args.out}, which this command"
                " replaces (deleting it): choose another --out; nothing written"
            )
    name = import_demos.shown(args.corrections)
    try:
        segments = parse_corrections(import_demos.read_session(args.corrections), name)
    except BadDemos as error:
        sys.exit(f"aggregate_corrections: error: {error}; nothing written")
    from curriculum.common.demos import load_demos  # lerobot: after the cheap checks

    demos = demo_episodes(load_demos(args.data))
    with outputs.StagedOutput(
        args.out,
        gen_demos.KIND,
        "aggregate_corrections",
        untouched=f"nothing written to {args.out}",
        create=False,
    ) as staged:
        import_demos.write_dataset(demos + segments, staged.path)
        staged.commit()
    frames = sum(len(s["actions"]) for s in segments)
    print(
        f"wrote {len(demos)} demo episodes and {len(segments)} correction segments"
        f" ({frames} frames of your labels) to {args.out}; retrain with dagger.py"
        f" --iterations 1 --data {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
