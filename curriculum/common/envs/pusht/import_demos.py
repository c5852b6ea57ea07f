"""Turn demonstrations recorded in the playground into a LeRobot (v3.0) dataset.

    python curriculum/common/envs/pusht/import_demos.py my-demos.json --out outputs/my-demos
    python curriculum/phase1_imitation/ch1.1_bc/bc.py --data outputs/my-demos --out outputs/my-bc

The dataset has gen_demos.py's features (``observation.state``,
``observation.environment_state``, ``action``; no video) and holds the observations the
demonstrator saw and reacted to. Each episode is also replayed in Python from its start
with its actions; the output says how far the replay drifts from the recording, and
``--report PATH`` writes it as JSON (below). The two engines are one MuJoCo version
built twice: they agree bit for bit until a contact amplifies a last-bit difference, so
drift is information, not an error.

The file (what the playground's "Download" saves), schema ``SCHEMA``, versions
``VERSIONS``. Version 1::

    {"schema": "zero2robot/pusht-demos", "version": 1, "control_hz": 10,
     "obs_layout": [...PushTEnv.OBS_LAYOUT], "act_layout": [...PushTEnv.ACT_LAYOUT],
     "episodes": [
       {"seed": 30000,                        # PushTEnv.reset seed of the start
        "start": [bx, by, yaw, px, py],       # the start that seed draws
        "observations": [[10 numbers], ...],  # what the reader saw before each action
        "actions": [[2 numbers], ...],        # what they sent, each in [-1, 1]
        "success": true, "final_coverage": 0.93, "final_pos_err": 0.012},
       ...]}

Version 2 (chapter 0.4's teleoperation page) is version 1 with ``"version": 2`` and,
all required:

- ``"model_sha256"`` (top level): the sha256, 64 lowercase hex digits, of the bytes of
  pusht.xml the page loaded; it must be this checkout's (``model_sha256()``);
- ``"discarded"`` (top level): how many episodes the reader discarded, an integer >= 0;
- per episode, ``"paused_s"`` and ``"duration_s"``: seconds paused and seconds the
  episode took, each a finite number >= 0; and ``"input"``: what drove the pusher, one
  of ``INPUTS``.

Every refusal is one line naming the file, and the episode and field where there is
one; the exit status is non-zero, nothing is written, and a dataset already at
``--out`` is left as it was. Refused:

- before the file is parsed: a file over ``MAX_BYTES`` (20 MiB; a session of 50
  episodes of 200 steps is about 3 MB), one that cannot be read, an empty file, and
  bytes that are not UTF-8 text (the first bad byte and its offset);
- JSON that stops before its document ends (truncated: a download cut short; the byte
  offset where it stops), other JSON that is not valid (its line and byte offset), or
  that Python cannot hold (nested too deeply, an integer of more than 4300 digits);
- another schema or version; layouts or a control rate that are not PushTEnv's; in
  version 2 a ``model_sha256`` that is not this checkout's pusht.xml ("recorded on
  another model version", with both short hashes), a missing or malformed one, and a
  ``discarded``, ``paused_s``, ``duration_s`` or ``input`` of the wrong type or range;
- an empty episode list, an episode of 0 steps, an observation or action of the wrong
  width, a number that is not finite as float32 (``1e39`` is not), NaN, a position off
  the table, an action out of [-1, 1], a value of the wrong JSON type (``"success":
  "false"``, a string or ``NaN`` for a number), an episode longer than
  ``PushTEnv.MAX_STEPS`` steps, a seed that is a demo seed (gen_demos draws demos from
  seed 0 up, below 10_000) or a held-out evaluation start
  (curriculum/common/evaluation.py);
- the same episode twice (the same seed and identical actions: both are named), and a
  ``start`` that is not the one its seed draws (found by the replay);
- a full disk or a read-only ``--out``. An existing ``--out`` is refused unless
  ``--force``, with gen_demos' rule: only a dataset this project wrote is replaced,
  once the new one is complete. A recording inside that ``--out`` (which the
  replacement would delete), an ``--out`` whose name is not UTF-8 (which the dataset's
  writer cannot store), and a ``--report`` inside ``--out``, equal to the recording or
  in a folder that does not exist are refused before any work.

``--report PATH`` (written, atomically, only once the dataset is) is JSON: the file,
its version, ``model_sha256`` and ``discarded``, and per episode its seed, ``steps``
(recorded) and ``steps_replayed``, ``max_pusher_drift_m`` and ``max_block_drift_m``
(the largest distance between the recorded and replayed pusher, and block centre, over
the steps), ``max_block_yaw_drift_rad``, ``max_obs_drift`` (the largest difference in
any observation number), ``first_step_beyond_1e-6`` (the first step at which any
differs by more than 1e-6, or null), ``success_recorded`` and ``success_replayed``, and
in version 2 ``input``, ``duration_s`` and ``paused_s``. ``summarize`` reduces it to the
figures chapter 0.4's replay_session.py records.
"""

import argparse
import hashlib
import json
import math
import os
import re
import stat
import statistics
import sys
from pathlib import Path

import numpy as np

from curriculum.common import outputs
from curriculum.common.atomic import write_text_atomically
from curriculum.common.envs.pusht import gen_demos
from curriculum.common.envs.pusht.pusht_env import XML_PATH, PushTEnv
from curriculum.common.evaluation import EVAL_SEED_BASE, EVAL_STARTS

SCHEMA = "zero2robot/pusht-demos"
VERSIONS = (1, 2)  # the versions this importer reads
# The version the playground is told to write (book/_ext/playground.py); 2 once the
# page writes version 2's fields.
VERSION = 1
INPUTS = ("keys", "pointer", "touch", "gamepad", "mixed")
# The largest file read: a session of 50 full episodes (200 steps of 12 numbers of at
# most ~22 characters) is about 3 MB; anything near the cap is not a recording.
MAX_BYTES = 20 * 2**20
DIVERGED = 1e-6  # an observation number this far from the recording has diverged
# the playground's recording starts: neither demo (0..) nor eval (10_000..) seeds
RECORD_SEEDS = range(30_000, 30_050)
# Seeds a recording may not use: demos are drawn from seed 0 up (gen_demos --seed 0,
# episode i is seed i), below the held-out evaluation starts, which every chapter grades
# on (curriculum/common/evaluation.py). A policy trained on a recording from either
# would be trained twice on a demo's start, or graded on a start it trained on.
HELD_OUT = range(EVAL_SEED_BASE, EVAL_SEED_BASE + EVAL_STARTS)
DEMO_SEEDS = range(0, EVAL_SEED_BASE)
TASK = gen_demos.TASK
# what a JSON document cut short can end in after its last whole token: part of a
# number, or of true, false or null
_PARTIAL_NUMBER = re.compile(r"-?\d*\.?\d*(?:[eE][-+]?\d*)?")
_LITERALS = ("true", "false", "null")


class BadDemos(Exception):
    """One line: what is wrong, and where in the file."""


def model_sha256() -> str:
    """The sha256 (hex) of this checkout's pusht.xml, which version 2 files name."""
    return hashlib.sha256(XML_PATH.read_bytes()).hexdigest()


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


def read_session(path: Path) -> str:
    """The file's text, or BadDemos: over MAX_BYTES (judged on its size before a byte
    is parsed), unreadable, empty, or not UTF-8."""
    name = shown(path)
    cap = f"the importer's cap of {MAX_BYTES} bytes ({MAX_BYTES >> 20} MiB)"
    try:
        with open(path, "rb") as file:
            info = os.fstat(file.fileno())
            if stat.S_ISREG(info.st_mode) and info.st_size > MAX_BYTES:
                raise BadDemos(
                    f"{name}: {info.st_size} bytes, over {cap}: not a recording the"
                    " page writes"
                )
            data = file.read(MAX_BYTES + 1)  # a pipe or device has no size to judge
    except OSError as error:
        raise BadDemos(f"{name}: cannot read it ({error.strerror or error})") from None
    if len(data) > MAX_BYTES:
        raise BadDemos(f"{name}: more than {cap}: not a recording the page writes")
    if not data.strip():
        raise BadDemos(
            f"{name}: the file is empty ({len(data)} bytes), not a recording"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise BadDemos(
            f"{name}: not UTF-8 text (byte 0x{data[error.start]:02x} at byte offset"
            f" {error.start}): not a {SCHEMA} file"
        ) from None


def _json(text: str, name: str):
    """TEXT as JSON, or BadDemos saying where it stops or breaks (as a byte offset)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        offset = len(text[: error.pos].encode("utf-8"))
        if _truncated(text, error):
            size = len(text.encode("utf-8"))
            raise BadDemos(
                f"{name}: truncated: the JSON stops at byte {size} (the end of the"
                f" file) before its document ends ({error.msg} at byte {offset}); the"
                " download was cut short: download it again"
            ) from None
        raise BadDemos(
            f"{name}:{error.lineno}: not valid JSON ({error.msg} at byte {offset})"
        ) from None
    except RecursionError:
        raise BadDemos(f"{name}: nested too deeply to be a {SCHEMA} file") from None
    except ValueError as error:  # an integer of more than 4300 digits, say
        raise BadDemos(
            f"{name}: not valid JSON ({str(error).split(':')[0][:120]})"
        ) from None


def _truncated(text: str, error: json.JSONDecodeError) -> bool:
    """Whether TEXT, which does not parse (ERROR), is the start of a JSON document that
    would: it breaks off at its end, in a string or in a token that can still be
    completed (``tr``, ``-``, ``1e``); completing the token must move the error to the
    end. ``[1 2`` is not truncated: its ``2`` is whole and still wrong there."""
    for _ in range(3):
        rest = text[error.pos :].rstrip()
        if not rest or error.msg.startswith("Unterminated string"):
            return True
        literal = next((w for w in _LITERALS if w.startswith(rest)), None)
        if literal is None and not _PARTIAL_NUMBER.fullmatch(rest):
            return False
        whole = literal or (rest + "0" if rest[-1] in "-+.eE" else rest)
        if whole == rest:
            return False
        text = text[: error.pos] + whole
        try:
            json.loads(text)
        except json.JSONDecodeError as again:
            error = again
        else:
            return True
    return False


def _number(value, low, high, where):
    """VALUE if it is a finite number (as float32) in [LOW, HIGH], else BadDemos."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not _finite_as_float32(value)
        or value < low
        or (high is not None and value > high)
    ):
        bounds = f"in [{low:g}, {high:g}]" if high is not None else f">= {low:g}"
        raise BadDemos(f"{where}: {_short(value)} is not a finite number {bounds}")
    return float(value)


def parse_session(text: str, name: str) -> dict:
    """The file's header (``version``, and in version 2 ``model_sha256`` and
    ``discarded``) and its ``episodes``, checked field by field, duplicates included;
    BadDemos (one line) on the first problem."""
    data = _json(text, name)
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise BadDemos(
            f"{name}: not a {SCHEMA} file (schema"
            f" {json.dumps(data.get('schema') if isinstance(data, dict) else None)})"
        )
    version = data.get("version")
    if type(version) is not int or version not in VERSIONS:
        raise BadDemos(
            f"{name}: schema version {json.dumps(version)}; this importer reads"
            f" versions {', '.join(map(str, VERSIONS))}"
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
    header = {"version": version}
    if version >= 2:
        header |= _header_v2(data, name)
    episodes = data.get("episodes")
    if not isinstance(episodes, list) or not episodes:
        raise BadDemos(
            f"{name}: episodes: the file holds no episodes (an empty or missing list)"
        )
    parsed = [
        _episode(e, f"{name}: episode {i}", version) for i, e in enumerate(episodes)
    ]
    _no_duplicates(parsed, name)
    return header | {"episodes": parsed}


def parse(text: str, name: str) -> list[dict]:
    """The file's episodes (``parse_session``'s)."""
    return parse_session(text, name)["episodes"]


def _header_v2(data: dict, name: str) -> dict:
    recorded = data.get("model_sha256")
    if not isinstance(recorded, str) or not re.fullmatch(r"[0-9a-f]{64}", recorded):
        raise BadDemos(
            f"{name}: model_sha256: {_short(recorded)} is not a sha256 (64 lowercase"
            " hex digits) of the pusht.xml the page loaded"
        )
    ours = model_sha256()
    if recorded != ours:
        raise BadDemos(
            f"{name}: model_sha256: recorded on another model version (the file's"
            f" pusht.xml is {recorded[:12]}, this checkout's {ours[:12]}): record it"
            " again on this checkout's page, or import it with the checkout it was"
            " recorded on"
        )
    discarded = data.get("discarded")
    if isinstance(discarded, bool) or not isinstance(discarded, int) or discarded < 0:
        raise BadDemos(
            f"{name}: discarded: {_short(discarded)} is not a count (an integer >= 0)"
        )
    return {"model_sha256": recorded, "discarded": discarded}


def _no_duplicates(episodes: list[dict], name: str) -> None:
    """BadDemos naming the first two episodes with the same seed and actions."""
    seen = {}
    for i, episode in enumerate(episodes):
        key = (episode["seed"], episode["actions"].shape, episode["actions"].tobytes())
        if key in seen:
            raise BadDemos(
                f"{name}: episodes {seen[key]} and {i}: the same episode twice (seed"
                f" {episode['seed']}, the same {len(episode['actions'])} actions);"
                " keep one of them"
            )
        seen[key] = i


def _episode(episode, where, version=1):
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
    if observations == [] and actions == []:
        raise BadDemos(
            f"{where}: actions: an episode of 0 steps (no observations, no actions):"
            " it teaches nothing; discard it in the page"
        )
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
        if key in episode:
            _number(episode[key], low, high, f"{where}: {key}")
    extra = {}
    if version >= 2:
        for key in ("paused_s", "duration_s"):
            extra[key] = _number(episode.get(key), 0.0, None, f"{where}: {key}")
        if episode.get("input") not in INPUTS or not isinstance(episode["input"], str):
            raise BadDemos(
                f"{where}: input: {_short(episode.get('input'))} is not one of"
                f" {', '.join(INPUTS)}"
            )
        extra["input"] = episode["input"]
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
    } | extra


def replay(episode, env=None):
    """Python's replay of one episode: the start check, how far the observations drift
    (all of them, and the pusher's and the block's in metres) and the success it
    reaches."""
    env = env or PushTEnv()
    obs = env.reset(episode["seed"])
    start = np.array([*env.block_pose(), *env.pusher_xy()])
    start_err = float(np.abs(start - episode["start"]).max())
    drift, pusher, block, yaw, first_beyond = [], [], [], [], None
    recorded = episode["observations"].astype(np.float64)
    info = env.info()
    for t, action in enumerate(episode["actions"]):
        ours, theirs = obs.astype(np.float64), recorded[t]
        err = float(np.abs(ours - theirs).max())
        drift.append(err)
        pusher.append(math.hypot(*(ours[0:2] - theirs[0:2])))
        block.append(math.hypot(*(ours[2:4] - theirs[2:4])))
        turn = math.atan2(ours[4], ours[5]) - math.atan2(theirs[4], theirs[5])
        yaw.append(abs(math.remainder(turn, math.tau)))
        if first_beyond is None and err > DIVERGED:
            first_beyond = t
        obs, _, done, info = env.step(action)
        if done:
            break
    return {
        "start_err": start_err,
        "max_drift": max(drift),
        "max_pusher_drift_m": max(pusher),
        "max_block_drift_m": max(block),
        "max_block_yaw_drift_rad": max(yaw),
        "first_step_beyond_1e-6": first_beyond,
        "steps_replayed": len(drift),
        "success_replayed": bool(info["success"]),
    }


def replay_session(session: dict, name: str, env=None) -> list[dict]:
    """Every episode of a ``parse_session`` result replayed: the report's rows, or
    BadDemos at the first episode whose start is not its seed's."""
    env = env or PushTEnv()
    rows = []
    for i, episode in enumerate(session["episodes"]):
        figures = replay(episode, env)
        if figures["start_err"] > 1e-9:
            raise BadDemos(
                f"{name}: episode {i}: start: it is not the start reset seed"
                f" {episode['seed']} draws (off by {figures['start_err']:.2e})"
            )
        rows.append(
            {
                "episode": i,
                "seed": episode["seed"],
                "steps": len(episode["actions"]),
                "steps_replayed": figures["steps_replayed"],
                "max_pusher_drift_m": figures["max_pusher_drift_m"],
                "max_block_drift_m": figures["max_block_drift_m"],
                "max_block_yaw_drift_rad": figures["max_block_yaw_drift_rad"],
                "max_obs_drift": figures["max_drift"],
                "first_step_beyond_1e-6": figures["first_step_beyond_1e-6"],
                "success_recorded": episode["success"],
                "success_replayed": figures["success_replayed"],
            }
            | {
                k: episode[k]
                for k in ("input", "duration_s", "paused_s")
                if k in episode
            }
        )
    return rows


def report(session: dict, rows: list[dict], name: str) -> dict:
    """The ``--report`` document: the file's header and one row per episode."""
    header = {
        k: session[k] for k in ("version", "model_sha256", "discarded") if k in session
    }
    return {"file": name, **header, "episodes": rows}


def summarize(rows: list[dict]) -> dict:
    """The replay of a session in a few figures: how many episodes and steps, the
    largest and the median of the episodes' largest drifts, how many diverged beyond
    1e-6, and the share whose replayed success is the recorded one."""
    figures = {"episodes": len(rows), "steps": sum(r["steps"] for r in rows)}
    for key in ("max_pusher_drift_m", "max_block_drift_m", "max_obs_drift"):
        values = [r[key] for r in rows]
        drift = key.removeprefix("max_")
        figures[f"max_{drift}"] = max(values)
        figures[f"median_{drift}"] = statistics.median(values)
    figures["diverged_episodes"] = sum(
        r["first_step_beyond_1e-6"] is not None for r in rows
    )
    figures["recorded_success_count"] = sum(r["success_recorded"] for r in rows)
    figures["replayed_success_count"] = sum(r["success_replayed"] for r in rows)
    figures["success_agreement_share"] = round(
        sum(r["success_recorded"] == r["success_replayed"] for r in rows) / len(rows), 6
    )
    return figures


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


def report_problem(report_path: Path | None, recording: Path, out: Path) -> str | None:
    """Why ``--report`` may not be REPORT_PATH, or None: inside ``--out`` (the dataset
    would hold it, or its replacement delete it), the recording itself, or in a folder
    that does not exist."""
    if report_path is None:
        return None
    where = f"--report {shown(report_path)}"
    if report_path.resolve() == recording.resolve():
        return f"{where} is the recording itself, which it would overwrite"
    if report_path.resolve().is_relative_to(out.resolve()):
        return f"{where} lies inside --out {shown(out)}, which holds only the dataset"
    if report_path.is_dir():
        return f"{where} is a folder; name the file to write"
    if not report_path.parent.is_dir():
        return f"{where}: the folder {shown(report_path.parent)} does not exist"
    return None


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="import_demos.py", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "file", type=Path, help="the JSON file the playground's Download saved"
    )
    gen_demos.add_out_flags(parser)
    parser.add_argument(
        "--report",
        type=Path,
        help="also write the replay's figures per episode to this JSON file",
    )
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
    problem = report_problem(args.report, args.file, args.out)
    if problem:
        parser.error(f"{problem}; nothing written")
    name = shown(args.file)
    env = PushTEnv()
    try:
        session = parse_session(read_session(args.file), name)
        rows = replay_session(session, name, env)
    except BadDemos as error:
        sys.exit(f"import_demos: error: {error}; nothing written")
    episodes = session["episodes"]
    for row in rows:
        beyond = row["first_step_beyond_1e-6"]
        where = (
            "never beyond 1e-6"
            if beyond is None
            else f"first beyond 1e-6 at step {beyond}"
        )
        print(
            f"episode {row['episode']} (seed {row['seed']}, {row['steps']} steps,"
            f" {'success' if row['success_recorded'] else 'no success'}): Python's"
            f" replay drifts at most {row['max_obs_drift']:.2e} from the recorded"
            f" observations ({where}; pusher {row['max_pusher_drift_m']:.2e} m, block"
            f" {row['max_block_drift_m']:.2e} m; replayed:"
            f" {'success' if row['success_replayed'] else 'no success'})"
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
    if args.report is not None:
        document = report(session, rows, name) | {"summary": summarize(rows)}
        try:
            write_text_atomically(
                args.report, json.dumps(document, indent=2, sort_keys=True) + "\n"
            )
        except OSError as error:
            sys.exit(
                f"import_demos: error: cannot write --report {shown(args.report)}"
                f" ({error.strerror or error}); the dataset at {args.out} is written"
            )
        print(f"the replay's figures per episode: {args.report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
