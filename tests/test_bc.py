"""bc.py (chapter 1.1), run as a learner runs it: `python .../bc.py --smoke --out DIR`.

The smoke runs are the slow part (each trains, rolls out and exports for real), so the
session starts all four configurations at once, in parallel, and the tests share them.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import onnx
import pyarrow.parquet as pq
import pytest
import torch

REPO_ROOT = Path(__file__).resolve().parents[1]  # bc.py runs from the repo root, as a learner runs it
BC = "curriculum/phase1_imitation/ch1.1_bc/bc.py"
PARITY_CLI = "curriculum/common/assert_parity.py"
SPEC_KEYS = {"epochs", "eval_episodes", "final_train_loss", "final_val_loss", "mean_episode_return",
             "normalize", "parity_delta", "seed", "smoke", "success_rate"}
SMOKE_RUNS = {  # name -> extra flags
    "seed0": [],
    "seed0_again": [],
    "seed1": ["--seed", "1", "--no-rerun"],
    "narrow": ["--normalize", "narrow", "--no-rerun"],
}


def bc(*args, **kwargs):
    return subprocess.run([sys.executable, BC, *map(str, args)], capture_output=True, text=True, cwd=REPO_ROOT, **kwargs)


@pytest.fixture(scope="session")
def smoke(tmp_path_factory):
    """name -> output folder of a finished `bc.py --smoke` run (all four run concurrently)."""
    root = tmp_path_factory.mktemp("bc-smoke")
    # A stale dataset from some other run: --smoke must rebuild its own, not reuse this.
    (root / "seed0" / "smoke-demos").mkdir(parents=True)
    (root / "seed0" / "smoke-demos" / "stale.txt").write_text("left over from another run\n")
    started = {name: subprocess.Popen([sys.executable, BC, "--smoke", "--out", str(root / name), *flags],
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO_ROOT)
               for name, flags in SMOKE_RUNS.items()}
    for name, process in started.items():
        output, _ = process.communicate(timeout=600)
        assert process.returncode == 0, f"bc.py --smoke ({name}) failed:\n{output}"
        (root / name / "stdout.txt").write_text(output)
    return {name: root / name for name in SMOKE_RUNS}


def metrics(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())


# ---- determinism -------------------------------------------------------------------------

def test_two_smoke_runs_write_byte_identical_metrics(smoke):
    assert (smoke["seed0"] / "metrics.json").read_bytes() == (smoke["seed0_again"] / "metrics.json").read_bytes()


def test_another_seed_gives_different_metrics(smoke):
    seed0, seed1 = metrics(smoke["seed0"]), metrics(smoke["seed1"])
    assert seed1["seed"] == 1
    assert seed1["final_train_loss"] != seed0["final_train_loss"]
    assert [e["seed"] for e in seed1["episodes"]] == [10_001 + i for i in range(5)]


def test_smoke_rebuilds_its_dataset_every_run(smoke):
    demos = smoke["seed0"] / "smoke-demos"
    assert not (demos / "stale.txt").exists()
    assert (demos / "meta" / "info.json").is_file()


# ---- outputs -----------------------------------------------------------------------------

def test_smoke_writes_the_model_files_metrics_and_recording(smoke):
    names = {p.name for p in smoke["seed0"].iterdir()}
    assert {"bc_policy.pt", "bc_policy.ts.pt", "bc_policy.onnx", "metrics.json", "bc.rrd"} <= names
    assert not any(name.endswith(".tmp") or name.endswith(".onnx.data") for name in names)
    assert "bc.rrd" not in {p.name for p in smoke["seed1"].iterdir()}  # --no-rerun records nothing


def test_metrics_hold_the_spec_keys_and_the_smoke_pins(smoke):
    m = metrics(smoke["seed0"])
    assert SPEC_KEYS <= m.keys()
    assert (m["epochs"], m["eval_episodes"], m["smoke"], m["seed"], m["normalize"]) == (3, 5, True, 0, "full")
    assert 0.0 <= m["parity_delta"] < 1e-4
    assert m["final_train_loss"] > 0 and m["final_val_loss"] > 0
    text = (smoke["seed0"] / "metrics.json").read_text()
    assert text == json.dumps(m, indent=2, sort_keys=True) + "\n"  # sorted keys, stable layout


def test_metrics_record_each_eval_episode_for_the_near_far_split(smoke):
    m = metrics(smoke["seed0"])
    episodes = m["episodes"]
    assert [e["seed"] for e in episodes] == [10_000 + i for i in range(5)]  # 10_000 + seed + episode
    assert all({"seed", "start_distance", "success", "final_pos_err"} <= e.keys() for e in episodes)
    assert all(0.0 < e["start_distance"] < 0.35 for e in episodes)
    assert m["success_rate"] == round(sum(e["success"] for e in episodes) / 5, 6)
    assert m["mean_episode_return"] == pytest.approx(np.mean([e["episode_return"] for e in episodes]), abs=1e-5)


def test_eval_starts_are_the_envs_starts_for_the_held_out_seeds(smoke):
    from curriculum.common.envs.pusht import PushTEnv

    env = PushTEnv()
    for episode in metrics(smoke["seed0"])["episodes"]:
        obs = env.reset(seed=episode["seed"])
        assert episode["start_distance"] == round(float(np.hypot(obs[2] - obs[6], obs[3] - obs[7])), 6)


def test_onnx_export_follows_tensor_contract_v1(smoke):
    model = onnx.load(str(smoke["seed0"] / "bc_policy.onnx"))
    onnx.checker.check_model(model, full_check=True)
    [obs], [action] = model.graph.input, model.graph.output
    dims = lambda v: [d.dim_param or d.dim_value for d in v.type.tensor_type.shape.dim]  # noqa: E731
    assert obs.name == "obs" and obs.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    assert action.name == "action" and action.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    assert dims(obs)[1:] == [10] and dims(action)[1:] == [2] and isinstance(dims(obs)[0], str)
    props = {p.key: p.value for p in model.metadata_props}
    assert props["zero2robot.tensor_contract"] == "v1"
    assert props["zero2robot.obs_layout"].split(",")[:4] == ["pusher_x", "pusher_y", "block_x", "block_y"]
    assert len(props["zero2robot.act_layout"].split(",")) == 2


def test_onnx_matches_torchscript_in_a_fresh_process(smoke):
    result = subprocess.run([sys.executable, PARITY_CLI,
                             smoke["seed0"] / "bc_policy.onnx", smoke["seed0"] / "bc_policy.ts.pt",
                             "--n", "1000"], capture_output=True, text=True, cwd=REPO_ROOT)
    assert result.returncode == 0, result.stderr
    assert "parity ok" in result.stdout and "over 1000 observations" in result.stdout


def test_onnx_of_another_run_fails_the_parity_cli(smoke):
    result = subprocess.run([sys.executable, PARITY_CLI,
                             smoke["seed1"] / "bc_policy.onnx", smoke["seed0"] / "bc_policy.ts.pt"],
                            capture_output=True, text=True, cwd=REPO_ROOT)
    assert result.returncode == 1 and "parity failed" in result.stderr and "Traceback" not in result.stderr


def rrd_entities_by_timeline(rrd: Path) -> dict:
    """entity path -> set of timelines, as rerun's own reader (`rerun rrd print -vv`) reports them."""
    rerun_cli = Path(sys.executable).with_name("rerun")
    verified = subprocess.run([rerun_cli, "rrd", "verify", rrd], capture_output=True, text=True)
    assert verified.returncode == 0, verified.stderr
    printed = subprocess.run([rerun_cli, "rrd", "print", "-vv", rrd], capture_output=True, text=True)
    assert printed.returncode == 0, printed.stderr
    timelines, entity = {}, None
    for line in printed.stdout.splitlines():
        if header := re.match(r"Chunk\(.*\) with \d+ rows .* - (/\S+) - ", line):
            entity = header.group(1)
            timelines.setdefault(entity, set())
        elif entity and (index := re.search(r"index_name: (\w+)", line)):
            timelines[entity].update(re.findall(r"index_name: (\w+)", line))
    return timelines


def test_recording_opens_with_rerun_and_holds_the_spec_entities(smoke):
    timelines = rrd_entities_by_timeline(smoke["seed0"] / "bc.rrd")
    for entity in ("/policy/loss/train", "/policy/loss/val"):
        assert "step" in timelines[entity] and "sim_time" not in timelines[entity], entity
    for entity in ("/policy/action", "/eval/pos_err", "/eval/success", "/eval/episode_return"):
        assert "sim_time" in timelines[entity] and "step" not in timelines[entity], entity


# ---- normalization -----------------------------------------------------------------------

def read_demos(folder: Path):
    """observation.state and episode_index straight from the dataset's parquet files."""
    table = pq.read_table(sorted((folder / "data").rglob("*.parquet")), columns=["observation.state", "episode_index"])
    return np.stack(table.column("observation.state").to_pylist()).astype(np.float32), \
        np.asarray(table.column("episode_index").to_pylist())


def expected_obs_stats(obs, episode_ids, episodes):
    rows = obs[np.isin(episode_ids, episodes)]
    low, high = rows.min(0), rows.max(0)
    return low, np.where(high - low > 1e-6, high - low, 1.0).astype(np.float32)


def saved_stats(folder: Path):
    state = torch.load(folder / "bc_policy.pt", weights_only=True)  # a plain state dict
    return state["obs_min"].numpy(), state["obs_range"].numpy()


def train_episodes_of(folder: Path, episode_ids):
    return np.setdiff1d(np.unique(episode_ids), metrics(folder)["val_episodes"])


def test_full_stats_come_from_every_training_episode(smoke):
    obs, episode_ids = read_demos(smoke["seed0"] / "smoke-demos")
    train = train_episodes_of(smoke["seed0"], episode_ids)
    assert len(train) == 5 and len(metrics(smoke["seed0"])["val_episodes"]) == 1  # 6 demos: 10 %, at least 1
    obs_min, obs_range = saved_stats(smoke["seed0"])
    want_min, want_range = expected_obs_stats(obs, episode_ids, train)
    np.testing.assert_array_equal(obs_min, want_min)
    np.testing.assert_array_equal(obs_range, want_range)
    assert (obs_range[6:] == 1.0).all()  # the 4 constant target dims get range 1


def test_narrow_stats_come_from_the_fifth_of_training_episodes_that_start_nearest(smoke):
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
    assert metrics(smoke["narrow"])["val_episodes"] == metrics(smoke["seed0"])["val_episodes"]
    narrow_min, narrow_range = saved_stats(smoke["narrow"])
    full_min, full_range = saved_stats(smoke["seed0"])
    assert (narrow_range[:4] < full_range[:4]).all()  # a subset spans less of the table
    assert not np.array_equal(narrow_min, full_min)


# ---- bad input ---------------------------------------------------------------------------

def test_no_dataset_exits_nonzero_with_a_message_and_no_traceback(tmp_path):
    result = bc("--data", tmp_path / "nowhere", "--out", tmp_path / "out")
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    assert f"no dataset at {tmp_path / 'nowhere'}" in result.stderr and "make demos" in result.stderr
    assert not (tmp_path / "out").exists()  # nothing written


@pytest.fixture(scope="module")
def wrong_shape_dataset(tmp_path_factory):
    """A tiny real LeRobot v3.0 dataset whose observation.state is float32[7], not [10]."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path_factory.mktemp("wrong-shape") / "demos"
    features = {"observation.state": {"dtype": "float32", "shape": (7,), "names": None},
                "action": {"dtype": "float32", "shape": (2,), "names": None}}
    dataset = LeRobotDataset.create(repo_id="local/wrong-shape", fps=10, features=features, root=root,
                                    use_videos=False, video_backend="pyav")
    for episode in range(2):
        for _ in range(3):
            dataset.add_frame({"observation.state": np.zeros(7, np.float32),
                               "action": np.zeros(2, np.float32), "task": "push"})
        dataset.save_episode()
    dataset.finalize()
    return root


def test_wrong_feature_shapes_get_a_clear_error(wrong_shape_dataset, tmp_path):
    result = bc("--data", wrong_shape_dataset, "--out", tmp_path / "out", "--no-rerun")
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    [line] = result.stderr.strip().splitlines()
    assert "info.json" in line and "'observation.state' has shape (7,)" in line and "needs (10,)" in line


@pytest.mark.parametrize("flag, value", [("--epochs", "0"), ("--lr", "-1e-3"), ("--normalize", "half")])
def test_bad_flag_values_are_refused_before_any_work(flag, value, tmp_path):
    result = bc(flag, value, "--out", tmp_path / "out")
    assert result.returncode == 2 and flag in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


def test_help_lists_every_flag_of_the_chapter():
    result = bc("--help")
    assert result.returncode == 0
    for flag in ("--data", "--out", "--epochs", "--batch_size", "--lr", "--hidden_dim", "--seed",
                 "--eval_episodes", "--normalize", "--device", "--smoke", "--rerun", "--no-rerun"):
        assert flag in result.stdout, flag
