"""export_chunk_policy writes tensor contract v2: obs float32[batch,10] -> action
float32[batch,K,2], with K and how the chunks were run in the file's metadata."""

import numpy as np
import pytest

K = 4


def chunk_policy():
    """Raw obs[B, 10] -> raw actions[B, K, 2]; torch is imported here, not on
    collection."""
    import torch
    from torch import nn

    class ChunkMLP(nn.Module):
        def __init__(self):
            super().__init__()
            torch.manual_seed(0)
            self.net = nn.Sequential(nn.Linear(10, 16), nn.ReLU(), nn.Linear(16, K * 2))

        def forward(self, obs):
            return self.net(obs).reshape(-1, K, 2)

    return ChunkMLP().eval()


@pytest.mark.parametrize(
    "ensemble, recorded", [(None, "off"), (0.01, "0.01")], ids=["plain", "ensembled"]
)
def test_the_file_runs_as_the_policy_and_names_its_chunks(tmp_path, ensemble, recorded):
    import onnx
    import onnxruntime as ort
    import torch

    from curriculum.common.export_chunks import export_chunk_policy

    policy = chunk_policy()
    path = export_chunk_policy(
        policy, K, tmp_path / "chunks.onnx", n_action_steps=2, ensemble=ensemble
    )
    assert path == tmp_path / "chunks.onnx"
    obs = np.random.default_rng(0).uniform(-1, 1, (5, 10)).astype(np.float32)
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    [action] = session.run(["action"], {"obs": obs})
    assert action.shape == (5, K, 2) and action.dtype == np.float32
    with torch.no_grad():
        expected = policy(torch.from_numpy(obs)).numpy()
    assert np.abs(action - expected).max() < 1e-5
    metadata = {p.key: p.value for p in onnx.load(str(path)).metadata_props}
    assert {
        key: metadata[key]
        for key in (
            "zero2robot.tensor_contract",
            "zero2robot.chunk_size",
            "zero2robot.n_action_steps",
            "zero2robot.ensemble",
        )
    } == {
        "zero2robot.tensor_contract": "v2",
        "zero2robot.chunk_size": str(K),
        "zero2robot.n_action_steps": "2",
        "zero2robot.ensemble": recorded,
    }
    # the layouts of contract v1 stay
    assert metadata["zero2robot.act_layout"] and metadata["zero2robot.obs_layout"]
