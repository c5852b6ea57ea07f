"""Turn demonstrations recorded in the chapter's playground into a LeRobot (v3.0)
dataset.

    python curriculum/common/envs/pusht/import_demos.py my-demos.json --out outputs/my-demos
    python curriculum/phase1_imitation/ch1.1_bc/bc.py --data outputs/my-demos --out outputs/my-bc

The dataset has gen_demos.py's features (``observation.state``,
``observation.environment_state``, ``action``; no video) and holds the observations the
demonstrator saw and reacted to. Each episode is also replayed in Python from its start
with its actions; the report says how far the replay drifts from the recording. The two
engines are one MuJoCo version built twice: they agree bit for bit until a contact
amplifies a last-bit difference, so drift is information, not an error.

The file (what the playground's "Download" saves), schema ``SCHEMA`` version
``VERSION``::

    {"schema": "zero2robot/pusht-demos", "version": 1, "control_hz": 10,
     "obs_layout": [...PushTEnv.OBS_LAYOUT], "act_layout": [...PushTEnv.ACT_LAYOUT],
     "episodes": [
       {"seed": 30000,                        # PushTEnv.reset seed of the start
        "start": [bx, by, yaw, px, py],       # the start that seed draws
        "observations": [[10 numbers], ...],  # what the reader saw before each action
        "actions": [[2 numbers], ...],        # what they sent, each in [-1, 1]
        "success": true, "final_coverage": 0.93, "final_pos_err": 0.012},
       ...]}

A malformed file, another schema or version, an observation or action of the wrong
width, a number that is not finite as float32 (``1e39`` is), a position off the table,
an action out of [-1, 1], a value of the wrong JSON type (``"success": "false"``, a
string or ``NaN`` for a number), an episode longer than ``PushTEnv.MAX_STEPS`` steps,
a seed that is a demo seed (gen_demos draws demos from seed 0 up, below 10_000) or a
held-out evaluation start (curriculum/common/evaluation.py), or an empty episode list
is one line naming the episode and the field, and nothing is written; so is a full disk
or a read-only ``--out``. An existing ``--out`` is refused unless ``--force``, with
gen_demos' rule: only a dataset this project wrote is replaced, once the new one is
complete. A recording inside that ``--out`` (which the replacement would delete) and an
``--out`` whose name is not UTF-8 (which the dataset's writer cannot store) are refused
before any work.
"""

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

from curriculum.common import outputs
from curriculum.common.envs.pusht import gen_demos
from curriculum.common.envs.pusht.pusht_env import PushTEnv
from curriculum.common.evaluation import EVAL_SEED_BASE, EVAL_STARTS

SCHEMA = "zero2robot/pusht-demos"
VERSION = 1
# the playground's recording starts: neither demo (0..) nor eval (10_000..) seeds
RECORD_SEEDS = range(30_000, 30_050)
# Seeds a recording may not use: demos are drawn from seed 0 up (gen_demos --seed 0,
# episode i is seed i), below the held-out evaluation starts, which every chapter grades
# on (curriculum/common/evaluation.py). A policy trained on a recording from either
# would be trained twice on a demo's start, or graded on a start it trained on.
HELD_OUT = range(EVAL_SEED_BASE, EVAL_SEED_BASE + EVAL_STARTS)
DEMO_SEEDS = range(0, EVAL_SEED_BASE)
TASK = gen_demos.TASK


class BadDemos(Exception):
    """One line: what is wrong, and where in the file."""


# Where a recorded position may lie: the pusher stays on the table (its joints stop at
# 0.34 m); the block's centre can be pushed past the edge by about the T's half-length
# (0.1 m).
TABLE_HALF = 0.35  # m, pusht.xml's table is [-0.35, 0.35]^2
BLOCK_REACH = TABLE_HALF + 0.15  # m


def _short(item) -> str:
    text = repr(item) if isinstance(item, int) and not isinstance(item, bool) else None
    try:
        text = text or json.dumps(item)
    except (ValueError, RecursionError):
        text = type(item).__name__
    return text if len(text) <= 40 else f"{text[:20]}...({len(text)} characters)"


def _finite_as_float32(item) -> bool:
    """Checked after the conversion the dataset makes: 1e39 is a finite Python float but
    inf in float32, and a 400-digit integer is not even a float."""
    try:
        value = float(item)
    except OverflowError:
        return False
    with np.errstate(over="ignore"):
        return bool(np.isfinite(np.float32(value)))


def finite_numbers(value, width, where):
    """A list of `width` numbers that are finite as float32 (the dataset's type), or
    BadDemos."""
    if not isinstance(value, list) or len(value) != width:
        raise BadDemos(f"{where}: expected {width} numbers, got {_short(value)}")
    for item in value:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise BadDemos(f"{where}: {_short(item)} is not a number")
        if not _finite_as_float32(item):
            raise BadDemos(
                f"{where}: {_short(item)} is not a finite number (as float32, the"
                " dataset's type)"
            )
    return [float(item) for item in value]


def _on_table(values, names, where):
    """BadDemos if a recorded position in ``values`` (by layout ``names``) is off the
    table."""
    for name, value in zip(names, values, strict=True):
        limit = TABLE_HALF if name.startswith("pusher") else BLOCK_REACH
        if (
            name in ("pusher_x", "pusher_y", "block_x", "block_y")
            and abs(value) > limit
        ):
            raise BadDemos(
                f"{where}: {name} {value:g} is off the table (|{name[-1]}| <="
                f" {limit:g} m)"
            )
        if name.endswith(("sin_yaw", "cos_yaw")) and abs(value) > 1:
            raise BadDemos(f"{where}: {name} {value:g} is not a sine or cosine")


def parse(text: str, name: str) -> list[dict]:
    """The file's episodes, checked field by field; BadDemos (one line) on the first
    problem."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise BadDemos(f"{name}:{error.lineno}: not valid JSON ({error.msg})") from None
    except RecursionError:
        raise BadDemos(f"{name}: nested too deeply to be a {SCHEMA} file") from None
    except ValueError as error:  # an integer of more than 4300 digits, say
        raise BadDemos(
            f"{name}: not valid JSON ({str(error).split(':')[0][:120]})"
        ) from None
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise BadDemos(
            f"{name}: not a {SCHEMA} file (schema"
            f" {json.dumps(data.get('schema') if isinstance(data, dict) else None)})"
        )
    if type(data.get("version")) is not int or data.get("version") != VERSION:
        raise BadDemos(
            f"{name}: schema version {json.dumps(data.get('version'))}; this importer"
            f" reads version {VERSION}"
        )
    for key, expected in (
        ("obs_layout", PushTEnv.OBS_LAYOUT),
        ("act_layout", PushTEnv.ACT_LAYOUT),
        ("control_hz", PushTEnv.CONTROL_HZ),
    ):
        got = data.get(key)
        if isinstance(got, bool | float) or (
            list(got) if isinstance(got, list) else got
        ) != (list(expected) if isinstance(expected, tuple) else expected):
            raise BadDemos(
                f"{name}: {key} is {json.dumps(got)}, but PushTEnv's is"
                f" {json.dumps(expected)}"
            )
    episodes = data.get("episodes")
    if not isinstance(episodes, list) or not episodes:
        raise BadDemos(
            f"{name}: episodes: the file holds no episodes (an empty or missing list)"
        )
    return [_episode(e, f"{name}: episode {i}") for i, e in enumerate(episodes)]


def _episode(episode, where):
    if not isinstance(episode, dict):
        raise BadDemos(f"{where}: not an object")
    seed = episode.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise BadDemos(
            f"{where}: seed: {json.dumps(seed)} is not a reset seed (an integer >= 0)"
        )
    if seed in HELD_OUT:
        raise BadDemos(
            f"{where}: seed: {seed} is a held-out evaluation start (seeds"
            f" {HELD_OUT.start}..{HELD_OUT.stop - 1}, curriculum/common/evaluation.py):"
            " bc.py would be graded on a start it trained on; record on the"
            f" playground's starts ({RECORD_SEEDS.start}..{RECORD_SEEDS.stop - 1})"
        )
    if seed in DEMO_SEEDS:
        raise BadDemos(
            f"{where}: seed: {seed} is a demo seed (gen_demos draws demos from seed 0"
            f" up, below {EVAL_SEED_BASE}): the dataset would repeat a demo's start;"
            " record on the playground's starts"
            f" ({RECORD_SEEDS.start}..{RECORD_SEEDS.stop - 1})"
        )
    start = finite_numbers(episode.get("start"), 5, f"{where}: start")
    _on_table(
        start,
        ("block_x", "block_y", "block_yaw", "pusher_x", "pusher_y"),
        f"{where}: start",
    )
    observations, actions = episode.get("observations"), episode.get("actions")
    for key, value in (("observations", observations), ("actions", actions)):
        if not isinstance(value, list) or not value:
            raise BadDemos(f"{where}: {key}: expected a non-empty list")
    if len(observations) != len(actions):
        raise BadDemos(
            f"{where}: {len(observations)} observations but {len(actions)} actions (one"
            " each per step)"
        )
    if len(actions) > PushTEnv.MAX_STEPS:
        raise BadDemos(
            f"{where}: actions: {len(actions)} steps, but an episode ends after at most"
            f" {PushTEnv.MAX_STEPS} (PushTEnv.MAX_STEPS); a session of several episodes"
            " is one episode each"
        )
    success = episode.get("success")
    if not isinstance(success, bool):
        raise BadDemos(
            f"{where}: success: {_short(success)} is not true or false (a JSON boolean)"
        )
    for key, low, high in (("final_coverage", 0.0, 1.0), ("final_pos_err", 0.0, None)):
        if key not in episode:
            continue
        value = episode[key]
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not _finite_as_float32(value)
            or value < low
            or (high is not None and value > high)
        ):
            bounds = f"in [{low:g}, {high:g}]" if high is not None else f">= {low:g}"
            raise BadDemos(
                f"{where}: {key}: {_short(value)} is not a finite number {bounds}"
            )
    obs = [
        finite_numbers(o, PushTEnv.OBS_DIM, f"{where}: observations[{t}]")
        for t, o in enumerate(observations)
    ]
    for t, o in enumerate(obs):
        _on_table(o, PushTEnv.OBS_LAYOUT, f"{where}: observations[{t}]")
    act = [
        finite_numbers(a, PushTEnv.ACT_DIM, f"{where}: actions[{t}]")
        for t, a in enumerate(actions)
    ]
    for t, a in enumerate(act):
        if max(abs(v) for v in a) > 1.0:
            raise BadDemos(
                f"{where}: actions[{t}]: {a} is outside [-1, 1] (the playground clips"
                " as PushTEnv does)"
            )
    return {
        "seed": seed,
        "start": start,
        "observations": np.array(obs, dtype=np.float32),
        "actions": np.array(act, dtype=np.float32),
        "success": success,
    }


def replay(episode, env=None):
    """Python's replay of one episode: the start check and how far the observations
    drift."""
    env = env or PushTEnv()
    obs = env.reset(episode["seed"])
    start = np.array([*env.block_pose(), *env.pusher_xy()])
    start_err = float(np.abs(start - episode["start"]).max())
    drift, first_beyond, steps = [], None, 0
    recorded = episode["observations"]
    for t, action in enumerate(episode["actions"]):
        err = float(np.abs(obs - recorded[t]).max())
        drift.append(err)
        if first_beyond is None and err > 1e-6:
            first_beyond = t
        obs, _, done, _ = env.step(action)
        steps += 1
        if done:
            break
    return {
        "start_err": start_err,
        "max_drift": max(drift),
        "first_step_beyond_1e-6": first_beyond,
        "steps_replayed": steps,
    }


def write_dataset(episodes, root):
    """The episodes as a LeRobot dataset at `root` (which must not exist yet), with
    lerobot's writer."""
    import datasets  # heavy imports after the cheap checks
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    datasets.disable_progress_bars()
    dataset = LeRobotDataset.create(
        repo_id="local/my-demos",
        fps=PushTEnv.CONTROL_HZ,
        root=root,
        features=gen_demos.features(False, 96),
        use_videos=False,
        video_backend="pyav",
    )
    try:
        for episode in episodes:
            state, environment_state = PushTEnv.split_obs(episode["observations"])
            for t in range(len(episode["actions"])):
                dataset.add_frame(
                    {
                        "observation.state": state[t],
                        "observation.environment_state": environment_state[t],
                        "action": episode["actions"][t],
                        "task": TASK,
                    }
                )
            dataset.save_episode()
    finally:
        # flush lerobot's writers before the staging folder is swapped or removed
        dataset.finalize()


def utf8(path: Path) -> bool:
    """Whether PATH's name is UTF-8 text (a name with a stray byte reaches Python as a
    surrogate, which pyarrow cannot encode)."""
    try:
        os.fsencode(path).decode("utf-8")
    except UnicodeDecodeError:
        return False
    return True


def shown(path: Path) -> str:
    """PATH as one printable line, a byte that is not UTF-8 as \\xNN."""
    return os.fsencode(path).decode("utf-8", "backslashreplace")


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="import_demos.py", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "file", type=Path, help="the JSON file the playground's Download saved"
    )
    gen_demos.add_out_flags(parser)
    args = parser.parse_args(argv)
    if not utf8(args.out):
        parser.error(
            f"--out {shown(args.out)}: the path is not UTF-8 text, which the dataset's"
            " writer cannot store; choose another name; nothing written"
        )
    problem = gen_demos.out_problem(args.out, args.force)
    if problem:
        parser.error(problem)
    if args.out.exists() and args.file.resolve().is_relative_to(args.out.resolve()):
        parser.error(
            f"the recording {args.file} lies inside --out {args.out}, which this import"
            " replaces (deleting it): move it out or choose another --out; nothing"
            " written"
        )
    try:
        text = args.file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        sys.exit(
            f"import_demos: error: cannot read {args.file}"
            f" ({getattr(error, 'strerror', None) or error})"
        )
    try:
        episodes = parse(text, str(args.file))
    except BadDemos as error:
        sys.exit(f"import_demos: error: {error}; nothing written")

    env = PushTEnv()
    for i, episode in enumerate(episodes):
        report = replay(episode, env)
        if report["start_err"] > 1e-9:
            sys.exit(
                f"import_demos: error: {args.file}: episode {i}: start: it is not the"
                f" start reset seed {episode['seed']} draws (off by"
                f" {report['start_err']:.2e}); nothing written"
            )
        beyond = report["first_step_beyond_1e-6"]
        where = (
            "never beyond 1e-6"
            if beyond is None
            else f"first beyond 1e-6 at step {beyond}"
        )
        print(
            f"episode {i} (seed {episode['seed']}, {len(episode['actions'])} steps,"
            f" {'success' if episode['success'] else 'no success'}): Python's replay"
            f" drifts at most {report['max_drift']:.2e} from the recorded observations"
            f" ({where})"
        )

    # Ctrl-C, a full disk, a read-only --out: one line, nothing written (outputs.py)
    with outputs.StagedOutput(
        args.out,
        gen_demos.KIND,
        "import_demos",
        untouched=f"nothing written to {args.out}",
        create=False,
    ) as staged:
        write_dataset(episodes, staged.path)
        staged.commit()
    frames = sum(len(e["actions"]) for e in episodes)
    print(
        f"wrote {len(episodes)} episodes / {frames} frames to {args.out}; train on them"
        f" with bc.py --data {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
