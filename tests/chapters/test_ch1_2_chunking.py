"""chunking.py (chapter 1.2), run as a learner runs it: `python .../chunking.py
--smoke`.

The smoke runs train, roll out and export for real; the session starts them together and
the tests share them. K = 1 with mse must be chapter 1.1's bc.py, bit for bit.
"""

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from helpers import metrics
from helpers import run_script as run

pytestmark = pytest.mark.slow  # each smoke run trains, rolls out and exports for real

CHUNKING = "curriculum/phase1_imitation/ch1.2_chunking/chunking.py"
BC = "curriculum/phase1_imitation/ch1.1_bc/bc.py"
SMOKE_RUNS = {  # name -> (script, extra flags)
    "default": (CHUNKING, []),
    "default_again": (CHUNKING, []),
    "k1_mse": (CHUNKING, ["--chunk_size", "1", "--loss", "mse"]),
    "bc": (BC, []),
    "ensemble_shove": (
        CHUNKING,
        ["--chunk_size", "6", "--ensemble", "0.01", "--shove", "0.05"],
    ),
    "long_chunks": (CHUNKING, ["--chunk_size", "64", "--n_action_steps", "64"]),
    # one network evaluated three ways in one run, against two runs that each train it
    "also": (
        CHUNKING,
        ["--chunk_size", "6", "--also_n_action_steps", "1", "--also_ensemble", "0.01"]
        + ["--shove", "0.05"],
    ),
    "replan_shove": (
        CHUNKING,
        ["--chunk_size", "6", "--n_action_steps", "1", "--shove", "0.05"],
    ),
}


@pytest.fixture(scope="session")
def smoke(tmp_path_factory):
    """name -> (completed process, out folder), all started at once."""
    base = tmp_path_factory.mktemp("chunking-smoke")

    def one(item):
        name, (script, flags) = item
        out = base / name
        return name, (run(script, "--smoke", "--no-rerun", *flags, "--out", out), out)

    with ThreadPoolExecutor(3) as pool:
        done = dict(pool.map(one, SMOKE_RUNS.items()))
    for name, (proc, _) in done.items():
        assert proc.returncode == 0, f"{name}: {proc.stderr[-2000:]}"
    return done


def test_two_smoke_runs_write_byte_identical_metrics(smoke):
    texts = {
        (smoke[n][1] / "metrics.json").read_bytes()
        for n in ("default", "default_again")
    }
    assert len(texts) == 1


def test_k1_with_mse_is_chapter_1_1s_bc_bit_for_bit(smoke):
    chunk, bc = metrics(smoke["k1_mse"][1]), metrics(smoke["bc"][1])
    assert chunk["loss_curve"] == bc["loss_curve"]
    assert chunk["episodes"] == bc["episodes"]
    assert chunk["chunk_size"] == 1 and chunk["n_action_steps"] == 1


def test_metrics_record_how_the_chunks_ran_and_the_stalls(smoke):
    m = metrics(smoke["default"][1])
    assert (m["chunk_size"], m["n_action_steps"], m["ensemble"], m["loss"]) == (
        4,
        2,
        None,
        "l1",
    )
    assert len(m["episodes"]) == m["eval_episodes"] == 5
    assert all(0.0 <= e["stall_share"] <= 1.0 for e in m["episodes"])
    assert m["mean_stall_share"] == pytest.approx(
        np.mean([e["stall_share"] for e in m["episodes"]]), abs=1e-6
    )
    stalls = m["plan_at_stalls"]
    assert stalls["speed"] is None or len(stalls["speed"]) == 4
    assert "shoved" not in m


def test_also_evaluates_the_same_network_as_a_run_made_that_way_would(smoke):
    # The network does not depend on how it is run, so each extra evaluation must be
    # exactly what a separate run with those flags measures, shove included.
    also = metrics(smoke["also"][1])
    assert also["n_action_steps"] == 3 and sorted(also["also"]) == ["ensemble", "n1"]
    fields = ("episodes", "shoved", "plan_at_stalls", "successes", "mean_stall_share")
    for name, run_name in (("ensemble", "ensemble_shove"), ("n1", "replan_shove")):
        separate = metrics(smoke[run_name][1])
        assert also["loss_curve"] == separate["loss_curve"]  # the same training
        assert {f: also["also"][name][f] for f in fields} == {
            f: separate[f] for f in fields
        }, name
    assert also["also"]["n1"]["episodes"] != also["episodes"]  # run another way
    assert "also" not in metrics(smoke["default"][1])  # only when asked for


def test_ensembling_plans_every_step_and_a_shove_is_a_second_paired_evaluation(smoke):
    m = metrics(smoke["ensemble_shove"][1])
    assert (m["ensemble"], m["n_action_steps"]) == (0.01, 1)
    shoved = m["shoved"]
    assert [e["seed"] for e in shoved["episodes"]] == [e["seed"] for e in m["episodes"]]
    assert shoved["successes"] == sum(e["success"] for e in shoved["episodes"])
    assert shoved["episodes"] != m["episodes"]  # the shove changed what happened


def test_a_chunk_longer_than_every_demo_is_said_and_masked(smoke):
    proc, out = smoke["long_chunks"]
    note = next(
        line for line in proc.stdout.splitlines() if line.startswith("note: K=64")
    )
    lengths = _episode_lengths(out / "smoke-demos")
    padded = sum(
        max(0, 64 - (lengths[e] - t)) for e in lengths for t in range(lengths[e])
    )
    share = padded / (64 * sum(lengths.values()))
    assert f"({share:.0%} of all targets)" in note
    assert f"shortest demo ({min(lengths.values())} steps)" in note


def _episode_lengths(dataset: Path) -> dict:
    import pyarrow.parquet as pq

    ids = np.concatenate(
        [
            pq.read_table(p, columns=["episode_index"])["episode_index"].to_numpy()
            for p in sorted((dataset / "data").rglob("*.parquet"))
        ]
    )
    return {int(e): int((ids == e).sum()) for e in np.unique(ids)}


def test_onnx_export_follows_tensor_contract_v2(smoke):
    import onnx
    import onnxruntime as ort

    path = smoke["ensemble_shove"][1] / "chunk_policy.onnx"
    props = {p.key: p.value for p in onnx.load(path).metadata_props}
    assert props["zero2robot.tensor_contract"] == "v2"
    assert (props["zero2robot.chunk_size"], props["zero2robot.n_action_steps"]) == (
        "6",
        "1",
    )
    assert props["zero2robot.ensemble"] == "0.01"
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    out = session.run(["action"], {"obs": np.zeros((3, 10), np.float32)})[0]
    assert out.shape == (3, 6, 2)
    assert metrics(smoke["ensemble_shove"][1])["parity_delta"] < 1e-4


def test_the_parity_cli_accepts_the_chunk_export(smoke):
    out = smoke["default"][1]
    proc = run(
        "curriculum/common/assert_parity.py",
        out / "chunk_policy.onnx",
        out / "chunk_policy.pt2",
    )
    assert proc.returncode == 0 and proc.stdout.startswith("parity ok"), proc.stderr


@pytest.mark.parametrize(
    "flags, message",
    [
        (
            ["--chunk_size", "4", "--n_action_steps", "5"],
            "--n_action_steps: at most --chunk_size (4)",
        ),
        (["--chunk_size", "65"], "--chunk_size: must be at most 64"),
        (["--chunk_size", "0"], "--chunk_size: must be > 0"),
        (["--ensemble", "nan"], "--ensemble: must be a finite number"),
        (["--eval_episodes", "501"], "--eval_episodes: must be at most 500"),
        (["--shove", "-0.1"], "--shove: must be > 0"),
        (
            ["--chunk_size", "8", "--also_n_action_steps", "2", "9"],
            "--also_n_action_steps: at most --chunk_size (8), got 9",
        ),
        (["--also_n_action_steps", "0"], "--also_n_action_steps: must be > 0"),
        (["--also_ensemble", "inf"], "--also_ensemble: must be a finite number"),
        (["--seed", "-1"], "--seed: must be in [0, 2**62)"),
    ],
)
def test_bad_flags_are_one_line_and_nothing_is_written(tmp_path, flags, message):
    proc = run(CHUNKING, *flags, "--out", tmp_path / "out")
    assert proc.returncode == 2
    assert message in proc.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "out").exists()


def test_a_dataset_without_the_features_is_one_line(tmp_path):
    data = tmp_path / "not-demos"
    (data / "meta").mkdir(parents=True)
    (data / "meta" / "info.json").write_text(json.dumps({"features": {"action": {}}}))
    proc = run(CHUNKING, "--data", data, "--epochs", "1", "--out", tmp_path / "out")
    assert proc.returncode != 0
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("error:") and str(data) in last
    assert not (tmp_path / "out").exists()
