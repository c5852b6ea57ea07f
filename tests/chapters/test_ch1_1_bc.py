"""bc.py (chapter 1.1), run as a learner runs it: `python .../bc.py --smoke --out DIR`.

The smoke runs are the slow part (each trains, rolls out and exports for real), so the
session starts all four configurations at once, in parallel, and the tests share them.
"""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import REPO_ROOT, metrics

from curriculum.common import outputs

pytestmark = pytest.mark.slow  # each smoke run trains, rolls out and exports for real

REPO_ROOT = REPO_ROOT  # bc.py runs from the repo root, as a learner runs it
BC = "curriculum/phase1_imitation/ch1.1_bc/bc.py"
PARITY_CLI = "curriculum/common/assert_parity.py"
SPEC_KEYS = {
    "epochs",
    "eval_episodes",
    "final_train_loss",
    "final_val_loss",
    "mean_episode_return",
    "normalize",
    "parity_delta",
    "seed",
    "smoke",
    "success_rate",
}
SMOKE_RUNS = {  # name -> extra flags
    "seed0": [],
    "seed0_again": [],
    "seed1": ["--seed", "1", "--no-rerun"],
    "narrow": ["--normalize", "narrow", "--no-rerun"],
    "constant": ["--lr_schedule", "constant", "--no-rerun"],
}


def bc(*args, **kwargs):
    return subprocess.run(
        [sys.executable, BC, *map(str, args)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        **kwargs,
    )


@pytest.fixture(scope="session")
def smoke(tmp_path_factory):
    """name -> output folder of a finished `bc.py --smoke` run (all four run
    concurrently)."""
    root = tmp_path_factory.mktemp("bc-smoke")
    # An earlier run of ours with a stale dataset: --smoke must rebuild its own, and the
    # new run replaces the old folder whole.
    (root / "seed0" / "smoke-demos").mkdir(parents=True)
    outputs.write_marker(root / "seed0", "bc-run")
    (root / "seed0" / "smoke-demos" / "stale.txt").write_text(
        "left over from another run\n"
    )
    (root / "seed0" / "old-run-only.txt").write_text("a file only the old run wrote\n")
    started = {
        name: subprocess.Popen(
            [sys.executable, BC, "--smoke", "--out", str(root / name), *flags],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=REPO_ROOT,
        )
        for name, flags in SMOKE_RUNS.items()
    }
    for name, process in started.items():
        output, _ = process.communicate(timeout=600)
        assert process.returncode == 0, f"bc.py --smoke ({name}) failed:\n{output}"
        (root / name / "stdout.txt").write_text(output)
    return {name: root / name for name in SMOKE_RUNS}


# ---- determinism ---------------------------------------------------------------------


def test_two_smoke_runs_write_byte_identical_metrics(smoke):
    assert (smoke["seed0"] / "metrics.json").read_bytes() == (
        smoke["seed0_again"] / "metrics.json"
    ).read_bytes()


def test_another_seed_gives_different_metrics(smoke):
    seed0, seed1 = metrics(smoke["seed0"]), metrics(smoke["seed1"])
    assert seed1["seed"] == 1
    assert seed1["final_train_loss"] != seed0["final_train_loss"]
    # Another training seed, the same held-out starts: runs compare start by start.
    assert [e["seed"] for e in seed1["episodes"]] == [
        e["seed"] for e in seed0["episodes"]
    ]


def test_smoke_rebuilds_its_dataset_every_run(smoke):
    demos = smoke["seed0"] / "smoke-demos"
    assert not (demos / "stale.txt").exists()
    assert (demos / "meta" / "info.json").is_file()


def test_a_run_replaces_an_earlier_run_whole(smoke):
    # all new, nothing old mixed in
    assert not (smoke["seed0"] / "old-run-only.txt").exists()
    assert outputs.is_ours(smoke["seed0"], "bc-run")
    # no staging
    assert not [p for p in smoke["seed0"].parent.iterdir() if p.name.startswith(".")]


# ---- outputs -------------------------------------------------------------------------


def test_smoke_writes_the_model_files_metrics_and_recording(smoke):
    names = {p.name for p in smoke["seed0"].iterdir()}
    assert {
        "bc_policy.pt",
        "bc_policy.pt2",
        "bc_policy.onnx",
        "metrics.json",
        "bc.rrd",
    } <= names
    # TorchScript is deprecated: torch.export replaces it
    assert "bc_policy.ts.pt" not in names
    assert not any(
        name.endswith(".tmp") or name.endswith(".onnx.data") for name in names
    )
    # --no-rerun records nothing
    assert "bc.rrd" not in {p.name for p in smoke["seed1"].iterdir()}


def test_metrics_hold_the_spec_keys_and_the_smoke_pins(smoke):
    m = metrics(smoke["seed0"])
    assert SPEC_KEYS <= m.keys()
    assert m["lr_schedule"] == "cosine"
    assert (m["epochs"], m["eval_episodes"], m["smoke"], m["seed"], m["normalize"]) == (
        3,
        5,
        True,
        0,
        "full",
    )
    assert 0.0 <= m["parity_delta"] < 1e-4
    assert m["final_train_loss"] > 0 and m["final_val_loss"] > 0
    text = (smoke["seed0"] / "metrics.json").read_text()
    # sorted keys, stable layout
    assert text == json.dumps(m, indent=2, sort_keys=True) + "\n"


def test_metrics_record_each_eval_episode_for_the_near_far_split(smoke):
    m = metrics(smoke["seed0"])
    episodes = m["episodes"]
    # The fixed held-out starts, whatever the seed: 10_000 + episode.
    assert [e["seed"] for e in episodes] == [10_000 + i for i in range(5)]
    assert [e["seed"] for e in metrics(smoke["seed1"])["episodes"]] == [
        e["seed"] for e in episodes
    ]
    assert all(
        {"seed", "start_distance", "success", "final_pos_err"} <= e.keys()
        for e in episodes
    )
    assert all(0.0 < e["start_distance"] < 0.35 for e in episodes)
    assert m["success_rate"] == round(sum(e["success"] for e in episodes) / 5, 6)
    assert m["mean_episode_return"] == pytest.approx(
        np.mean([e["episode_return"] for e in episodes]), abs=1e-5
    )


def test_metrics_record_final_coverage_per_episode_and_its_mean(smoke):
    m = metrics(smoke["seed0"])
    coverage = [e["final_coverage"] for e in m["episodes"]]
    assert all(0.0 <= c <= 1.0 for c in coverage)
    assert m["mean_final_coverage"] == round(float(np.mean(coverage)), 6)


def test_loss_curve_holds_one_train_and_one_val_loss_per_epoch(smoke):
    m = metrics(smoke["seed0"])
    curve = m["loss_curve"]
    assert len(curve["train"]) == len(curve["val"]) == m["epochs"] == 3
    assert curve["train"][-1] == pytest.approx(m["final_train_loss"], rel=1e-5)
    assert curve["val"][-1] == pytest.approx(m["final_val_loss"], rel=1e-5)
    # 6 significant digits
    assert all(float(f"{x:.6g}") == x for x in curve["train"] + curve["val"])


def test_constant_lr_schedule_is_recorded_and_trains_differently(smoke):
    constant, cosine = metrics(smoke["constant"]), metrics(smoke["seed0"])
    assert constant["lr_schedule"] == "constant"
    # same start
    assert constant["loss_curve"]["train"][0] == cosine["loss_curve"]["train"][0]
    assert constant["final_train_loss"] != cosine["final_train_loss"]


def test_eval_starts_are_the_envs_starts_for_the_held_out_seeds(smoke):
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    for episode in metrics(smoke["seed0"])["episodes"]:
        env.reset(seed=episode["seed"])
        bx, by, _ = env.block_pose()
        # target at 0
        assert episode["start_distance"] == pytest.approx(np.hypot(bx, by), abs=2e-6)


def test_onnx_export_follows_tensor_contract_v1(smoke):
    import onnx

    model = onnx.load(str(smoke["seed0"] / "bc_policy.onnx"))
    onnx.checker.check_model(model, full_check=True)
    [obs], [action] = model.graph.input, model.graph.output

    def dims(v):
        return [d.dim_param or d.dim_value for d in v.type.tensor_type.shape.dim]

    assert (
        obs.name == "obs" and obs.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    )
    assert (
        action.name == "action"
        and action.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    )
    assert (
        dims(obs)[1:] == [10]
        and dims(action)[1:] == [2]
        and isinstance(dims(obs)[0], str)
    )
    props = {p.key: p.value for p in model.metadata_props}
    assert props["zero2robot.tensor_contract"] == "v1"
    assert props["zero2robot.obs_layout"].split(",")[:4] == [
        "pusher_x",
        "pusher_y",
        "block_x",
        "block_y",
    ]
    assert len(props["zero2robot.act_layout"].split(",")) == 2


def test_metrics_record_steps_and_stalls_per_episode_and_the_recorded_sample(smoke):
    m = metrics(smoke["seed0"])
    for e in m["episodes"]:
        assert 1 <= e["steps"] <= 200 and 0.0 <= e["stall_share"] <= 1.0
        assert e["steps"] < 200 or not e["success"]
    assert m["mean_stall_share"] == round(
        float(np.mean([e["stall_share"] for e in m["episodes"]])), 6
    )
    assert m["recorded_episodes"] == [0, 1, 2, 3, 4]  # the first 10, here all 5


def test_artifacts_hold_no_absolute_path_of_this_machine(smoke):
    # torch's exporter writes stack traces (site-packages, the script's path) per node.
    for name in ("bc_policy.onnx", "bc_policy.pt2"):
        data = (smoke["seed0"] / name).read_bytes()
        for needle in (str(REPO_ROOT).encode(), b"site-packages", sys.prefix.encode()):
            assert needle not in data, (name, needle)


def test_onnx_matches_the_exported_program_in_a_fresh_process(smoke):
    result = subprocess.run(
        [
            sys.executable,
            PARITY_CLI,
            smoke["seed0"] / "bc_policy.onnx",
            smoke["seed0"] / "bc_policy.pt2",
            "--n",
            "1000",
        ],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
    )
    assert result.returncode == 0, result.stderr
    assert "parity ok" in result.stdout and "over 1000 observations" in result.stdout


def test_onnx_of_another_run_fails_the_parity_cli(smoke):
    result = subprocess.run(
        [
            sys.executable,
            PARITY_CLI,
            smoke["seed1"] / "bc_policy.onnx",
            smoke["seed0"] / "bc_policy.pt2",
        ],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
    )
    assert (
        result.returncode == 1
        and "parity failed" in result.stderr
        and "Traceback" not in result.stderr
    )


def rrd_entities_by_timeline(rrd: Path) -> dict:
    """entity path -> set of timelines, as rerun's own reader (`rerun rrd print -vv`)
    reports them."""
    rerun_cli = Path(sys.executable).with_name("rerun")
    verified = subprocess.run(
        [rerun_cli, "rrd", "verify", rrd], capture_output=True, text=True
    )
    assert verified.returncode == 0, verified.stderr
    printed = subprocess.run(
        [rerun_cli, "rrd", "print", "-vv", rrd], capture_output=True, text=True
    )
    assert printed.returncode == 0, printed.stderr
    timelines, entity = {}, None
    for line in printed.stdout.splitlines():
        if header := re.match(r"Chunk\(.*\) with \d+ rows .* - (/\S+) - ", line):
            entity = header.group(1)
            timelines.setdefault(entity, set())
        elif entity and re.search(r"index_name: (\w+)", line):
            timelines[entity].update(re.findall(r"index_name: (\w+)", line))
    return timelines


def test_recording_opens_with_rerun_and_holds_the_spec_entities(smoke):
    timelines = rrd_entities_by_timeline(smoke["seed0"] / "bc.rrd")
    for entity in ("/policy/loss/train", "/policy/loss/val"):
        assert "step" in timelines[entity] and "sim_time" not in timelines[entity], (
            entity
        )
    for entity in (
        "/policy/action",
        "/eval/pos_err",
        "/eval/success",
        "/eval/episode_return",
    ):
        assert "sim_time" in timelines[entity] and "step" not in timelines[entity], (
            entity
        )


# ---- normalization -------------------------------------------------------------------


def read_demos(folder: Path):
    """The 10-d observations (state, then environment state) and episode_index, straight
    from the dataset's parquet files."""
    import pyarrow.parquet as pq

    keys = ["observation.state", "observation.environment_state", "episode_index"]
    table = pq.read_table(sorted((folder / "data").rglob("*.parquet")), columns=keys)
    obs = np.concatenate(
        [np.stack(table.column(k).to_pylist()) for k in keys[:2]], axis=1
    )
    return obs.astype(np.float32), np.asarray(table.column("episode_index").to_pylist())


def expected_obs_stats(obs, episode_ids, episodes):
    rows = obs[np.isin(episode_ids, episodes)]
    low, high = rows.min(0), rows.max(0)
    return low, np.where(high - low > 1e-6, high - low, 1.0).astype(np.float32)


def saved_stats(folder: Path):
    import torch

    state = torch.load(folder / "bc_policy.pt", weights_only=True)  # a plain state dict
    return state["obs_min"].numpy(), state["obs_range"].numpy()


def train_episodes_of(folder: Path, episode_ids):
    return np.setdiff1d(np.unique(episode_ids), metrics(folder)["val_episodes"])


def test_full_stats_come_from_every_training_episode(smoke):
    obs, episode_ids = read_demos(smoke["seed0"] / "smoke-demos")
    train = train_episodes_of(smoke["seed0"], episode_ids)
    # 6 demos: 10 %, at least 1
    assert len(train) == 5 and len(metrics(smoke["seed0"])["val_episodes"]) == 1
    obs_min, obs_range = saved_stats(smoke["seed0"])
    want_min, want_range = expected_obs_stats(obs, episode_ids, train)
    np.testing.assert_array_equal(obs_min, want_min)
    np.testing.assert_array_equal(obs_range, want_range)
    assert (obs_range[6:] == 1.0).all()  # the 4 constant target dims get range 1


def test_narrow_stats_come_from_the_fifth_of_training_episodes_that_start_nearest(
    smoke,
):
    obs, episode_ids = read_demos(smoke["narrow"] / "smoke-demos")
    train = train_episodes_of(smoke["narrow"], episode_ids)
    first = np.array([obs[np.flatnonzero(episode_ids == e)[0]] for e in train])
    distance = np.hypot(first[:, 2] - first[:, 6], first[:, 3] - first[:, 7])
    nearest = train[np.argsort(distance)[: max(1, len(train) // 5)]]
    obs_min, obs_range = saved_stats(smoke["narrow"])
    want_min, want_range = expected_obs_stats(obs, episode_ids, nearest)
    np.testing.assert_array_equal(obs_min, want_min)
    np.testing.assert_array_equal(obs_range, want_range)


def test_narrow_stats_differ_from_full_stats(smoke):
    # Same seed, so the same demos and the same split: only the stats' source differs.
    assert (
        metrics(smoke["narrow"])["val_episodes"]
        == metrics(smoke["seed0"])["val_episodes"]
    )
    narrow_min, narrow_range = saved_stats(smoke["narrow"])
    full_min, full_range = saved_stats(smoke["seed0"])
    assert (narrow_range[:4] < full_range[:4]).all()  # a subset spans less of the table
    assert not np.array_equal(narrow_min, full_min)


# ---- bad input -----------------------------------------------------------------------


def test_no_dataset_exits_nonzero_with_a_message_and_no_traceback(tmp_path):
    result = bc("--data", tmp_path / "nowhere", "--out", tmp_path / "out")
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    assert (
        f"no dataset at {tmp_path / 'nowhere'}" in result.stderr
        and "make demos" in result.stderr
    )
    assert not (tmp_path / "out").exists()  # nothing written


@pytest.fixture(scope="module")
def wrong_shape_dataset(tmp_path_factory):
    """A tiny real LeRobot v3.0 dataset whose observation.state is float32[7], not
    [10]."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path_factory.mktemp("wrong-shape") / "demos"
    features = {
        "observation.state": {"dtype": "float32", "shape": (7,), "names": None},
        "action": {"dtype": "float32", "shape": (2,), "names": None},
    }
    dataset = LeRobotDataset.create(
        repo_id="local/wrong-shape",
        fps=10,
        features=features,
        root=root,
        use_videos=False,
        video_backend="pyav",
    )
    for _ in range(2):
        for _ in range(3):
            dataset.add_frame(
                {
                    "observation.state": np.zeros(7, np.float32),
                    "action": np.zeros(2, np.float32),
                    "task": "push",
                }
            )
        dataset.save_episode()
    dataset.finalize()
    return root


def test_wrong_feature_shapes_get_a_clear_error(wrong_shape_dataset, tmp_path):
    result = bc("--data", wrong_shape_dataset, "--out", tmp_path / "out", "--no-rerun")
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    [line] = result.stderr.strip().splitlines()
    assert (
        "info.json" in line
        and "'observation.state' has shape (7,)" in line
        and "need (2,)" in line
    )


@pytest.mark.parametrize(
    "flag, value",
    [
        ("--epochs", "0"),
        ("--lr", "-1e-3"),
        ("--normalize", "half"),
        ("--seed", str(2**63)),
        ("--lr_schedule", "step"),
        ("--eval_episodes", "501"),
        ("--hidden_dim", "300000"),
    ],
)
def test_bad_flag_values_are_refused_before_any_work(flag, value, tmp_path):
    result = bc(flag, value, "--out", tmp_path / "out")
    assert (
        result.returncode == 2
        and flag in result.stderr
        and "Traceback" not in result.stderr
    )
    assert not (tmp_path / "out").exists()


def test_help_lists_every_flag_of_the_chapter():
    result = bc("--help")
    assert result.returncode == 0
    for flag in (
        "--data",
        "--out",
        "--epochs",
        "--batch_size",
        "--lr",
        "--lr_schedule",
        "--hidden_dim",
        "--seed",
        "--eval_episodes",
        "--normalize",
        "--device",
        "--smoke",
        "--rerun",
        "--no-rerun",
    ):
        assert flag in result.stdout, flag


def not_a_run_of_ours(tmp_path, what):
    folder = tmp_path / "victim"
    if what == "git repository":
        subprocess.run(["git", "init", "-q", str(folder)], check=True)
        (folder / "work.txt").write_text("precious")
    elif what == "notes":
        folder.mkdir()
        (folder / "notes.txt").write_text("precious")
    elif what == "a dataset of ours":
        folder.mkdir()
        outputs.write_marker(folder, "pusht-demos")
    elif what == "a file":
        folder.write_text("precious")
    return folder


@pytest.mark.parametrize(
    "what", ["git repository", "notes", "a dataset of ours", "a file"]
)
def test_out_never_replaces_anything_but_an_earlier_run(tmp_path, what):
    folder = not_a_run_of_ours(tmp_path, what)
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    # --data does not exist either: the --out check comes first, before any data work.
    result = bc("--data", tmp_path / "nowhere", "--out", folder, "--no-rerun")
    assert result.returncode == 1 and "Traceback" not in result.stderr
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"bc.py: error: --out {folder}")
    assert ("is not a folder" if what == "a file" else "refusing to replace it") in line
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before


def test_a_damaged_dataset_is_one_line_and_never_asks_the_hub(smoke, tmp_path):
    import shutil

    for damage in ("no meta/episodes", "truncated parquet"):
        data = tmp_path / damage.replace(" ", "-")
        shutil.copytree(smoke["seed0"] / "smoke-demos", data)
        if damage == "no meta/episodes":
            shutil.rmtree(data / "meta" / "episodes")
        else:
            parquet = sorted((data / "data").rglob("*.parquet"))[0]
            parquet.write_bytes(parquet.read_bytes()[:200])
        # a learner's shell
        env = {k: v for k, v in os.environ.items() if k != "HF_HUB_OFFLINE"}
        result = bc(
            "--data",
            data,
            "--out",
            tmp_path / "out",
            "--no-rerun",
            env=env,
            timeout=120,
        )
        assert result.returncode == 1 and "Traceback" not in result.stderr, damage
        [line] = result.stderr.strip().splitlines()
        assert line.startswith(f"error: {data} is a damaged LeRobot dataset"), line
        assert not (tmp_path / "out").exists()


def test_a_non_finite_loss_stops_the_run_naming_epoch_and_step_and_saves_nothing(
    smoke, tmp_path
):
    result = bc(
        "--data",
        smoke["seed0"] / "smoke-demos",
        "--out",
        tmp_path / "out",
        "--lr",
        "inf",
        "--epochs",
        "3",
        "--no-rerun",
        "--device",
        "cpu",
        timeout=120,
    )
    assert result.returncode == 1 and "Traceback" not in result.stderr
    [line] = result.stderr.strip().splitlines()
    assert re.fullmatch(
        r"error: the loss became (nan|inf) at epoch 0, step \d+ .*; nothing saved", line
    )
    # no --out, no staging folder
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_ctrl_c_is_one_line_and_leaves_the_old_outputs_untouched(smoke, tmp_path):
    import shutil

    out = tmp_path / "run"
    shutil.copytree(smoke["seed1"], out)  # an earlier run of ours
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    process = subprocess.Popen(
        [
            sys.executable,
            BC,
            "--data",
            str(smoke["seed0"] / "smoke-demos"),
            "--out",
            str(out),
            "--epochs",
            "100000",
            "--device",
            "cpu",
        ],
        cwd=REPO_ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".run.partial-*/*/bc.rrd")):  # training has started
        assert process.poll() is None and time.monotonic() < deadline, (
            process.communicate()
        )
        time.sleep(0.1)
    time.sleep(1.0)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 1
    [line] = stderr.strip().splitlines()
    assert line == f"bc.py: interrupted; {out} left as it was"
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # the staging folder is gone


def bc_regions():
    """bc.py's regions, name -> code, read from the tangled file's region markers."""
    text = (REPO_ROOT / BC).read_text()
    parts = re.split(r"^# %% bc\.py#(\w+) sha256:\w+\n", text, flags=re.M)
    return dict(zip(parts[1::2], parts[2::2], strict=True))


def test_rollout_plays_a_batch_of_episodes_and_reports_how_each_ended():
    from curriculum.common.envs.pusht import PushTBatch, PushTEnv, ScriptedExpert
    from curriculum.common.evaluation import episode_records

    namespace = {"PushTEnv": PushTEnv, "np": np, "episode_records": episode_records}
    # the region alone: a pure function of its arguments
    exec(bc_regions()["rollout"], namespace)
    rollout, seeds = namespace["rollout"], [0, 1, 2]
    experts = [ScriptedExpert() for _ in seeds]
    solved, trace = rollout(
        lambda obs: np.stack([e.act(o) for e, o in zip(experts, obs, strict=True)]),
        PushTBatch(threads=1),
        seeds,
    )
    assert [e["seed"] for e in solved] == seeds and all(e["success"] for e in solved)
    assert all(e["final_pos_err"] < PushTEnv.POS_TOL for e in solved)
    assert all(
        0 < e["steps"] < PushTEnv.MAX_STEPS and e["episode_return"] < 0 for e in solved
    )
    # until the last is done
    assert len(trace["action"]) == max(e["steps"] for e in solved)
    assert all(e["stall_share"] == 0.0 for e in solved)  # the expert never hesitates
    idle, _ = rollout(
        lambda obs: np.zeros((len(obs), 2), np.float32), PushTBatch(), seeds
    )
    assert not any(e["success"] for e in idle) and all(e["steps"] == 200 for e in idle)
    assert all(e["stall_share"] == 1.0 for e in idle)  # a pusher that never moves
    assert [e["start_distance"] for e in idle] == [e["start_distance"] for e in solved]


def test_a_policy_that_returns_nan_for_one_start_stops_the_run_naming_it(tmp_path):
    # A NaN in one row of the batch: bc.py's own rollout and PushTBatch name the start.
    from curriculum.common.envs.pusht import PushTBatch, PushTEnv
    from curriculum.common.evaluation import episode_records

    namespace = {"PushTEnv": PushTEnv, "np": np, "episode_records": episode_records}
    exec(bc_regions()["rollout"], namespace)

    def act(obs):
        actions = np.zeros((len(obs), 2), np.float32)
        actions[1] = np.nan
        return actions

    with pytest.raises(ValueError, match="seed 10001"):
        namespace["rollout"](act, PushTBatch(threads=1), [10_000, 10_001, 10_002])
