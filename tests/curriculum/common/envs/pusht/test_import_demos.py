"""import_demos on hostile recordings: demo and evaluation seeds, a session longer than
an episode can be, values of the wrong JSON type, the recording inside the --out it
would replace, and an --out whose name is not UTF-8; and on version 2 sessions (chapter
0.4's): another model version, a bad header or episode field, the same episode twice,
an episode of 0 steps, a truncated file, 50 MB of garbage, bytes that are not UTF-8, a
--report it cannot write where asked. A good session is a dataset LeRobotDataset reads,
and its --report says how far Python's replay drifted.

Each is one line naming the file and where in it, a non-zero exit, nothing written, and
the dataset already at --out (a real one, written by the importer itself) byte for byte
as it was. Every recording is a real expert rollout from its seed, so that, but for the
one thing wrong with it, it imports: today's importer would take each of them.
"""

import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from helpers import REPO_ROOT, snapshot, teleop_session

IMPORT = REPO_ROOT / "curriculum" / "common" / "envs" / "pusht" / "import_demos.py"
ENV = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "TQDM_DISABLE": "1"}


def recording(seed: int, steps: int = 6, zeros: bool = False) -> dict:
    """A file as the playground's Download writes it: one episode from SEED, the
    expert's actions (or none, ZEROS) for STEPS steps or until the episode ends."""
    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert, import_demos

    env, expert = PushTEnv(), ScriptedExpert()
    obs, done = env.reset(seed), False
    expert.reset()
    start, observations, actions = [*env.block_pose(), *env.pusher_xy()], [], []
    info = {"success": False, "coverage": 0.0, "pos_err": 0.1}
    while not done and len(actions) < steps:
        action = np.zeros(2) if zeros else np.clip(expert.act(obs), -1, 1)
        observations.append([float(v) for v in obs])
        actions.append([float(v) for v in action])
        obs, _, done, info = env.step(action)
    episode = {
        "seed": seed,
        "start": start,
        "observations": observations,
        "actions": actions,
        "success": bool(info["success"]),
        "final_coverage": float(info["coverage"]),
        "final_pos_err": float(info["pos_err"]),
    }
    return {
        "schema": import_demos.SCHEMA,
        "version": import_demos.VERSION,
        "control_hz": PushTEnv.CONTROL_HZ,
        "obs_layout": list(PushTEnv.OBS_LAYOUT),
        "act_layout": list(PushTEnv.ACT_LAYOUT),
        "episodes": [episode],
    }


def run(*argv):
    return subprocess.run(
        [sys.executable, IMPORT, *map(str, argv)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        env=ENV,
        timeout=300,
    )


def call(*argv):
    """import_demos.main(ARGV) in this process, as `run` reports a subprocess: its exit
    status, stdout and stderr (a sys.exit message as the interpreter prints it). The
    subprocess's start-up (numpy, MuJoCo, lerobot) is what a test of dozens of files
    would spend its time on."""
    from curriculum.common.envs.pusht import import_demos

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = import_demos.main([str(a) for a in argv])
        except SystemExit as exit:
            code = exit.code
    if isinstance(code, str):
        err.write(f"{code}\n")
        code = 1
    return SimpleNamespace(
        returncode=code, stdout=out.getvalue(), stderr=err.getvalue()
    )


def one_line(done) -> str:
    """The one line on stderr (argparse's usage line aside), after a non-zero exit."""
    lines = [
        line
        for line in done.stderr.strip().splitlines()
        if not line.startswith(("usage:", " "))
    ]
    assert done.returncode != 0 and len(lines) == 1, done.stderr[-3000:]
    assert "Traceback" not in done.stderr
    return lines[0]


@pytest.fixture(scope="module")
def valid():
    from curriculum.common.envs.pusht import import_demos

    return recording(import_demos.RECORD_SEEDS[0])


@pytest.fixture(scope="module")
def made(valid, tmp_path_factory):
    """A dataset the importer wrote (copy it to change it)."""
    folder = tmp_path_factory.mktemp("made")
    (folder / "demos.json").write_text(json.dumps(valid))
    done = call(folder / "demos.json", "--out", folder / "dataset")
    assert done.returncode == 0, done.stderr[-3000:]
    return folder / "dataset"


@pytest.fixture
def dataset(made, tmp_path):
    """An existing dataset at --out, which a refused import must leave as it was."""
    shutil.copytree(made, tmp_path / "dataset")
    return tmp_path / "dataset"


def refused(
    tmp_path, dataset, data, *, text=None, where="episode 0: ", runner=run
) -> str:
    """Import DATA (or TEXT, str or bytes) over DATASET with --force, asking for a
    --report: the one line, which names the file (and WHERE); DATASET intact, no
    report."""
    path = tmp_path / "session.json"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text if text is not None else json.dumps(data))
    before = snapshot(dataset)
    report = tmp_path / "report.json"
    line = one_line(runner(path, "--out", dataset, "--force", "--report", report))
    assert snapshot(dataset) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dataset", "session.json"]
    # WHERE after the file's name: "episode 0: ..." or a JSON error's ":LINE: ..."
    named = f"{path}{where}" if where.startswith(":") else f"{path}: {where}"
    assert line.startswith(f"import_demos: error: {named}"), line
    assert line.endswith("nothing written"), line
    return line


def test_the_valid_recording_imports_over_an_existing_dataset(valid, dataset, tmp_path):
    (tmp_path / "session.json").write_text(json.dumps(valid))
    done = run(tmp_path / "session.json", "--out", dataset, "--force")
    assert done.returncode == 0, done.stderr[-3000:]
    assert "wrote 1 episodes / 6 frames" in done.stdout


@pytest.mark.parametrize(
    "seed, message",
    [
        (10_000, "seed: 10000 is a held-out evaluation start (seeds 10000..10499"),
        (10_499, "seed: 10499 is a held-out evaluation start"),
        (0, "seed: 0 is a demo seed"),
        (5, "seed: 5 is a demo seed (gen_demos draws demos from seed 0 up"),
    ],
)
def test_a_recording_on_a_demo_or_evaluation_seed_is_refused(
    dataset, tmp_path, seed, message
):
    line = refused(tmp_path, dataset, recording(seed))
    assert message in line and "30000..30049" in line, line


def test_a_session_longer_than_an_episode_can_be_is_refused(dataset, tmp_path):
    from curriculum.common.envs.pusht import PushTEnv, import_demos

    # the pusher held still: the env ends the episode after MAX_STEPS steps, and the
    # replay stopped there, so the steps past it were never compared
    data = recording(import_demos.RECORD_SEEDS[1], steps=10**6, zeros=True)
    episode = data["episodes"][0]
    assert len(episode["actions"]) == PushTEnv.MAX_STEPS
    episode["observations"] += [episode["observations"][-1]] * 430
    episode["actions"] += [[0.0, 0.0]] * 430
    line = refused(tmp_path, dataset, data)
    assert "actions: 630 steps, but an episode ends after at most 200" in line, line


@pytest.mark.parametrize(
    "key, text, message",
    [
        ("success", '"false"', 'success: "false" is not true or false'),
        ("success", "1", "success: 1 is not true or false"),
        ("success", None, "success: null is not true or false"),
        ("final_coverage", '"0.93"', 'final_coverage: "0.93" is not a finite number'),
        ("final_coverage", "NaN", "final_coverage: NaN is not a finite number in [0,"),
        ("final_coverage", "1.5", "final_coverage: 1.5 is not a finite number in [0,"),
        ("final_pos_err", "Infinity", "final_pos_err: Infinity is not a finite"),
        ("final_pos_err", "true", "final_pos_err: true is not a finite number >= 0"),
        ("seed", '"30000"', 'seed: "30000" is not a reset seed'),
    ],
)
def test_a_value_of_the_wrong_json_type_is_refused(
    valid, dataset, tmp_path, key, text, message
):
    data = json.loads(json.dumps(valid))
    if text is None:
        del data["episodes"][0][key]
        body = json.dumps(data)
    else:
        data["episodes"][0][key] = "@@"
        body = json.dumps(data).replace('"@@"', text)
    line = refused(tmp_path, dataset, data, text=body)
    assert message in line, line


@pytest.mark.parametrize("key, text", [("version", "true"), ("control_hz", "10.0")])
def test_a_header_of_the_wrong_json_type_is_refused(valid, tmp_path, key, text):
    data = json.loads(json.dumps(valid))
    data[key] = "@@"
    (tmp_path / "session.json").write_text(json.dumps(data).replace('"@@"', text))
    line = one_line(run(tmp_path / "session.json", "--out", tmp_path / "out"))
    assert f"{tmp_path / 'session.json'}: " in line and f"{text}" in line, line
    assert line.endswith("nothing written") and not (tmp_path / "out").exists()


def test_a_recording_inside_the_out_it_would_replace_is_refused_and_kept(
    valid, dataset, tmp_path
):
    inside = dataset / "my-session.json"
    inside.write_text(json.dumps(valid))
    before = snapshot(dataset)
    line = one_line(run(inside, "--out", dataset, "--force"))
    assert f"the recording {inside} lies inside --out {dataset}" in line, line
    assert "nothing written" in line
    assert snapshot(dataset) == before  # the session and the dataset, as they were


def test_an_out_whose_name_is_not_utf8_is_one_line_before_any_work(valid, tmp_path):
    (tmp_path / "session.json").write_text(json.dumps(valid))
    out = os.fsdecode(os.fsencode(tmp_path) + b"/demos-\xff")
    line = one_line(run(tmp_path / "session.json", "--out", out))
    assert f"--out {tmp_path}/demos-\\xff: the path is not UTF-8 text" in line, line
    assert "nothing written" in line
    assert sorted(os.listdir(tmp_path)) == ["session.json"]


# ---- version 2: chapter 0.4's sessions -----------------------------------------------


@pytest.fixture(scope="module")
def session():
    """A version 2 session of three whole expert episodes, recorded by Python (until
    the page's own fixture lands: tests/helpers.py's teleop_session)."""
    from curriculum.common.envs.pusht import import_demos

    return teleop_session(import_demos.RECORD_SEEDS[:3])


def edited(session, edit):
    data = json.loads(json.dumps(session))
    edit(data)
    return data


def test_a_version_2_session_is_a_dataset_lerobot_reads_and_a_report_of_no_drift(
    session, tmp_path
):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    (tmp_path / "session.json").write_text(json.dumps(session))
    out, report = tmp_path / "my-demos", tmp_path / "report.json"
    done = call(tmp_path / "session.json", "--out", out, "--report", report)
    assert done.returncode == 0, done.stderr[-3000:]
    episodes = session["episodes"]
    steps = [len(e["actions"]) for e in episodes]
    assert f"wrote 3 episodes / {sum(steps)} frames" in done.stdout

    dataset = LeRobotDataset("local/my-demos", root=out)
    assert (dataset.num_episodes, dataset.num_frames) == (3, sum(steps))
    frames = dataset.hf_dataset.with_format("numpy")[:]
    assert np.array_equal(
        np.asarray(frames["action"], dtype=np.float32),
        np.array([a for e in episodes for a in e["actions"]], dtype=np.float32),
    )
    assert np.array_equal(
        np.concatenate(
            [frames["observation.state"], frames["observation.environment_state"]],
            axis=1,
        ).astype(np.float32),
        np.array([o for e in episodes for o in e["observations"]], dtype=np.float32),
    )
    assert np.bincount(np.asarray(frames["episode_index"])).tolist() == steps

    document = json.loads(report.read_text())
    assert document["version"] == 2 and document["discarded"] == 0
    assert document["model_sha256"] == session["model_sha256"]
    rows = document["episodes"]
    assert [r["steps"] for r in rows] == [r["steps_replayed"] for r in rows] == steps
    for row, episode in zip(rows, episodes, strict=True):
        # recorded by the same Python engine, so replayed bit for bit
        assert row["max_pusher_drift_m"] == row["max_block_drift_m"] == 0.0, row
        assert row["first_step_beyond_1e-6"] is None, row
        assert row["success_recorded"] is row["success_replayed"] is episode["success"]
        assert row["input"] == "keys"
    assert document["summary"]["success_agreement_share"] == 1.0


def test_a_report_of_a_replay_that_drifts_says_where_and_how_far(session, tmp_path):
    from curriculum.common.envs.pusht import import_demos

    # the page showed the reader a pusher 1 mm off at step 4, and the recorded end is
    # the wrong way round
    data = edited(session, lambda d: None)
    data["episodes"][1]["observations"][4][0] += 1e-3
    data["episodes"][2]["success"] = not data["episodes"][2]["success"]
    parsed = import_demos.parse_session(json.dumps(data), "s.json")
    rows = import_demos.replay_session(parsed, "s.json")
    assert [r["first_step_beyond_1e-6"] for r in rows] == [None, 4, None]
    assert abs(rows[1]["max_pusher_drift_m"] - 1e-3) < 1e-6
    assert rows[1]["max_block_drift_m"] == 0.0
    assert [r["success_recorded"] == r["success_replayed"] for r in rows] == [
        True,
        True,
        False,
    ]
    summary = import_demos.summarize(rows)
    assert summary["diverged_episodes"] == 1
    assert summary["success_agreement_share"] == round(2 / 3, 6)


def _other_model(d):
    d["model_sha256"] = "0" * 64


V2_BAD = [  # (an edit of the valid session, where the line points, what it says)
    (_other_model, "model_sha256: ", "recorded on another model version"),
    (
        lambda d: d.pop("model_sha256"),
        "model_sha256: ",
        "null is not a sha256 (64 lowercase hex digits)",
    ),
    (
        lambda d: d.update(model_sha256="93DA" + "0" * 60),
        "model_sha256: ",
        "is not a sha256",
    ),
    (lambda d: d.update(discarded=-1), "discarded: ", "-1 is not a count"),
    (lambda d: d.update(discarded="2"), "discarded: ", '"2" is not a count'),
    (lambda d: d.update(discarded=True), "discarded: ", "true is not a count"),
    (lambda d: d.update(version=3), "", "schema version 3; this importer reads"),
    (
        lambda d: d["episodes"][1].update(paused_s=-0.5),
        "episode 1: paused_s: ",
        "-0.5 is not a finite number >= 0",
    ),
    (
        lambda d: d["episodes"][0].pop("duration_s"),
        "episode 0: duration_s: ",
        "null is not a finite number >= 0",
    ),
    (
        lambda d: d["episodes"][0].update(duration_s="6.3"),
        "episode 0: duration_s: ",
        '"6.3" is not a finite number',
    ),
    (
        lambda d: d["episodes"][2].update(input="joystick"),
        "episode 2: input: ",
        '"joystick" is not one of keys, pointer, touch, gamepad, mixed',
    ),
    (
        lambda d: d["episodes"][0].pop("input"),
        "episode 0: input: ",
        "null is not one of",
    ),
    (
        lambda d: d["episodes"].append(json.loads(json.dumps(d["episodes"][0]))),
        "episodes 0 and 3: ",
        "the same episode twice (seed 30000, the same",
    ),
    (
        lambda d: d["episodes"][1].update(observations=[], actions=[]),
        "episode 1: actions: ",
        "an episode of 0 steps",
    ),
    (
        lambda d: d["episodes"][2]["actions"].__setitem__(3, [1.5, 0.0]),
        "episode 2: actions[3]: ",
        "[1.5, 0.0] is outside [-1, 1]",
    ),
]


@pytest.mark.parametrize(
    "edit, where, message", V2_BAD, ids=[f"{b[1]}{b[2]}"[:48] for b in V2_BAD]
)
def test_a_bad_version_2_session_is_one_line_naming_where(
    session, dataset, tmp_path, edit, where, message
):
    line = refused(tmp_path, dataset, edited(session, edit), where=where, runner=call)
    assert message in line, line


def test_another_model_version_names_both_short_hashes(session, dataset, tmp_path):
    from curriculum.common.envs.pusht import import_demos

    line = refused(
        tmp_path, dataset, edited(session, _other_model), where="", runner=call
    )
    ours = import_demos.model_sha256()[:12]
    assert f"the file's pusht.xml is 000000000000, this checkout's {ours}" in line


def test_a_nan_action_in_a_version_2_session_is_refused(session, dataset, tmp_path):
    data = edited(
        session, lambda d: d["episodes"][1]["actions"][2].__setitem__(0, "@@")
    )
    text = json.dumps(data).replace('"@@"', "NaN")
    line = refused(tmp_path, dataset, data, text=text, where="episode 1: ", runner=call)
    assert "episode 1: actions[2]: NaN is not a finite number" in line, line


def test_the_same_seed_with_other_actions_is_two_episodes_not_a_duplicate(session):
    from curriculum.common.envs.pusht import import_demos

    data = edited(session, lambda d: None)
    again = json.loads(json.dumps(data["episodes"][0]))
    again["actions"][-1][0] = again["actions"][-1][0] / 2  # the last one differs
    data["episodes"].append(again)
    parsed = import_demos.parse_session(json.dumps(data), "s.json")
    assert [e["seed"] for e in parsed["episodes"]] == [30000, 30001, 30002, 30000]


def _cut_inside(text, marker, into):
    """TEXT cut INTO characters past the first MARKER."""
    return text[: text.index(marker) + into]


TRUNCATIONS = {
    "in half": lambda t: t[: len(t) // 2],
    "inside a number": lambda t: _cut_inside(t, '"start": [', 13),
    "inside a key": lambda t: _cut_inside(t, '"observations"', 5),
    "inside true": lambda t: _cut_inside(t, '"success": true', 13),
    "after a comma": lambda t: _cut_inside(t, '"discarded": 0,', 15),
    "one byte": lambda t: t[:1],
    "all but the last": lambda t: t[:-1],
}


@pytest.mark.parametrize("cut", TRUNCATIONS, ids=list(TRUNCATIONS))
def test_a_truncated_session_says_so_with_the_byte_offset(
    session, dataset, tmp_path, cut
):
    text = TRUNCATIONS[cut](json.dumps(session))
    line = refused(tmp_path, dataset, None, text=text, where="truncated: ", runner=call)
    assert f"the JSON stops at byte {len(text.encode())} (the end of the file)" in line
    assert "download it again" in line, line


@pytest.mark.parametrize(
    "broken, offset",
    [
        # a brace too many before "discarded"
        (lambda t, at: t[:at] + "}" + t[at:], lambda t, at: at),
        # the last comma of the start dropped: `[..., 0.1 0.2]`, each number whole
        (
            lambda t, at: (
                t[: t.index("]", t.index('"start"'))].rsplit(",", 1)[0]
                + t[t.index("]", t.index('"start"')) :].replace("]", " 0.2]", 1)
            ),
            None,
        ),
    ],
    ids=["a brace too many", "a comma missing"],
)
def test_json_broken_mid_file_is_not_called_truncated(
    session, dataset, tmp_path, broken, offset
):
    text = json.dumps(session)
    at = text.index('"discarded"')
    text = broken(text, at)
    line = refused(
        tmp_path, dataset, None, text=text, where=":1: not valid JSON", runner=call
    )
    assert "truncated" not in line, line
    if offset is not None:
        assert f"at byte {offset(text, at)})" in line, line


def test_fifty_megabytes_of_garbage_are_refused_on_their_size_before_parsing(
    dataset, tmp_path
):
    from curriculum.common.envs.pusht import import_demos

    path = tmp_path / "session.json"
    with open(path, "wb") as file:
        file.truncate(50_000_000)  # sparse: 50 MB of NUL bytes, none of them read
    before = snapshot(dataset)
    line = one_line(call(path, "--out", dataset, "--force"))
    assert snapshot(dataset) == before
    cap = import_demos.MAX_BYTES
    assert (
        f"{path}: 50000000 bytes, over the importer's cap of {cap} bytes (20 MiB)"
        in line
    ), line
    assert line.endswith("nothing written")


def test_garbage_bytes_that_are_not_utf8_are_refused_at_the_first_bad_byte(
    session, dataset, tmp_path
):
    body = json.dumps(session).encode()
    at = body.index(b'"episodes"')
    line = refused(
        tmp_path,
        dataset,
        None,
        text=body[:at] + b"\xff\xfe" + body[at:],
        where="not UTF-8 text",
        runner=call,
    )
    assert f"(byte 0xff at byte offset {at})" in line, line


def test_random_bytes_are_refused_in_one_line(dataset, tmp_path):
    noise = np.random.default_rng(0).bytes(4096)
    try:
        noise.decode("utf-8")
    except UnicodeDecodeError as error:
        first = error.start
    line = refused(
        tmp_path, dataset, None, text=noise, where="not UTF-8 text", runner=call
    )
    assert f"at byte offset {first})" in line, line


def test_an_empty_file_is_refused(dataset, tmp_path):
    line = refused(
        tmp_path, dataset, None, text="", where="the file is empty", runner=call
    )
    assert "(0 bytes)" in line, line


@pytest.mark.parametrize(
    "report, message",
    [
        (lambda t: t / "session.json", "is the recording itself"),
        (lambda t: t / "dataset" / "report.json", "lies inside --out"),
        (lambda t: t / "no-such-folder" / "report.json", "does not exist"),
    ],
    ids=["the recording", "inside --out", "no folder"],
)
def test_a_report_that_cannot_be_written_where_asked_is_refused_before_any_work(
    session, dataset, tmp_path, report, message
):
    path = tmp_path / "session.json"
    path.write_text(json.dumps(session))
    before, recording = snapshot(dataset), path.read_bytes()
    line = one_line(
        call(path, "--out", dataset, "--force", "--report", report(tmp_path))
    )
    assert message in line and line.endswith("nothing written"), line
    assert snapshot(dataset) == before and path.read_bytes() == recording
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dataset", "session.json"]
