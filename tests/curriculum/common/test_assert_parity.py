"""assert_parity: torch vs onnxruntime in process, and a CLI that reloads both in a
fresh interpreter (its refusals of bad files are checked on main() in process)."""

import subprocess
import sys

import numpy as np
import pytest

CLI = "curriculum/common/assert_parity.py"


def normalized_mlp(seed=0):
    """Raw obs in, min/max stats as buffers, clamp, raw action out (the book's policy
    shape). The class is built here so that torch is imported by the tests that use it,
    not on collection.
    """
    import torch
    from torch import nn

    class NormalizedMLP(nn.Module):
        def __init__(self, seed):
            super().__init__()
            torch.manual_seed(seed)
            self.net = nn.Sequential(nn.Linear(10, 64), nn.ReLU(), nn.Linear(64, 2))
            self.register_buffer("obs_min", torch.full((10,), -0.3))
            self.register_buffer("obs_range", torch.full((10,), 0.6))

        def forward(self, obs):
            return self.net(
                (2.0 * (obs - self.obs_min) / self.obs_range - 1.0).clamp(-1.0, 1.0)
            )

    return NormalizedMLP(seed)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """One exported policy, its torch.export twin, and a second, different program."""
    from curriculum.common.export_onnx import export_policy

    folder = tmp_path_factory.mktemp("parity")
    policy, other = normalized_mlp(seed=0).eval(), normalized_mlp(seed=1).eval()
    onnx_path = export_policy(
        policy, 10, 2, folder / "policy.onnx", program=folder / "policy.pt2"
    )
    export_policy(other, 10, 2, folder / "other.onnx", program=folder / "other.pt2")
    return {
        "policy": policy,
        "other": other,
        "onnx": onnx_path,
        "ts": folder / "policy.pt2",
        "other_ts": folder / "other.pt2",
        "folder": folder,
    }


def run_cli(*args):
    return subprocess.run(
        [sys.executable, CLI, *map(str, args)], capture_output=True, text=True
    )


def test_matching_models_give_a_delta_under_the_tolerance(files):
    from curriculum.common.assert_parity import assert_parity

    delta = assert_parity(files["policy"], files["onnx"], 10)
    assert 0.0 <= delta < 1e-4


def test_a_different_policy_raises_with_the_delta_in_the_message(files):
    from curriculum.common.assert_parity import ParityError, assert_parity

    with pytest.raises(
        ParityError, match=r"disagree by .* \(tolerance 1e-04\) on 1000 random"
    ):
        assert_parity(files["other"], files["onnx"], 10)


def test_a_zero_tolerance_is_a_real_threshold(files):
    from curriculum.common.assert_parity import ParityError, assert_parity

    with pytest.raises(ParityError):
        assert_parity(files["policy"], files["onnx"], 10, tol=0.0)


def test_observations_span_and_exceed_the_table():
    from curriculum.common.assert_parity import random_observations

    obs = random_observations(10, 1000)
    assert obs.shape == (1000, 10) and obs.dtype == np.float32
    row_extent = np.abs(obs).max(axis=1)
    assert (row_extent <= 0.35).sum() > 200  # on the table
    assert (row_extent > 1.0).sum() > 200  # beyond the table and the sin/cos range
    assert obs.min() < -2.5 and obs.max() > 2.5


def test_the_check_leaves_the_global_random_state_alone(files):
    import torch

    from curriculum.common.assert_parity import assert_parity

    np_state, torch_state = (
        np.random.get_state()[1].copy(),
        torch.get_rng_state().clone(),
    )
    assert_parity(files["policy"], files["onnx"], 10)
    assert (np.random.get_state()[1] == np_state).all()
    assert torch.equal(torch.get_rng_state(), torch_state)


def test_cli_passes_matching_files_in_a_fresh_interpreter(files):
    # The subprocess has never seen NormalizedMLP: the program carries its own graph.
    result = run_cli(files["onnx"], files["ts"])
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("parity ok: max |torch - onnx| = ")
    assert "over 1000 observations" in result.stdout


def one_line_error(result, *fragments):
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    for fragment in fragments:
        assert fragment in lines[0]


def test_cli_fails_on_a_mismatch(files):
    # In a fresh interpreter: stderr holds the one line and nothing else (no import
    # noise).
    one_line_error(
        run_cli(files["onnx"], files["other_ts"]), "parity failed", "disagree by"
    )


@pytest.fixture
def main_cli(capsys):
    """The CLI's main() in this process, as run_cli's result: a refusal before any
    parity check needs no fresh interpreter (test_cli_fails_on_a_mismatch runs the
    script itself).
    """
    from curriculum.common.assert_parity import main

    def call(*args):
        capsys.readouterr()
        code = main([str(arg) for arg in args])
        out, err = capsys.readouterr()
        return subprocess.CompletedProcess(args, code, out, err)

    return call


def test_cli_fails_on_a_missing_file(files, main_cli):
    one_line_error(
        main_cli(files["folder"] / "nope.onnx", files["ts"]),
        "no such file",
        "nope.onnx",
    )
    one_line_error(
        main_cli(files["onnx"], files["folder"] / "nope.pt2"),
        "no such file",
        "nope.pt2",
    )


def test_cli_fails_on_a_file_that_is_not_onnx(files, main_cli):
    junk = files["folder"] / "junk.onnx"
    junk.write_bytes(b"not a model")
    one_line_error(
        main_cli(junk, files["ts"]), "junk.onnx", "not a loadable ONNX model"
    )


def test_cli_fails_on_a_file_that_is_not_a_program(files, main_cli):
    one_line_error(
        main_cli(files["onnx"], files["onnx"]), "not a loadable torch.export program"
    )
