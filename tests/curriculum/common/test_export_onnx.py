"""export_policy writes tensor contract v1: obs float32[batch,10] -> action
float32[batch,2]."""

import numpy as np
import pytest


def normalized_mlp(seed=0):
    """A small policy shaped like the book's: raw obs in, stats as buffers, clamp, raw
    action out. The class is built here so that torch is imported by the tests that use
    it, not on collection.
    """
    import torch
    from torch import nn

    class NormalizedMLP(nn.Module):
        def __init__(self, seed=0):
            super().__init__()
            torch.manual_seed(seed)
            self.net = nn.Sequential(nn.Linear(10, 32), nn.ReLU(), nn.Linear(32, 2))
            self.register_buffer("obs_min", torch.linspace(-0.3, 0.1, 10))
            self.register_buffer("obs_range", torch.linspace(0.2, 0.7, 10))

        def forward(self, obs):
            normalized = (2.0 * (obs - self.obs_min) / self.obs_range - 1.0).clamp(
                -1.0, 1.0
            )
            return 0.5 * self.net(normalized) + 0.1

    return NormalizedMLP(seed)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    from curriculum.common.export_onnx import export_policy

    policy = normalized_mlp()
    path = export_policy(
        policy, 10, 2, tmp_path_factory.mktemp("export") / "policy.onnx"
    )
    return policy, path


def test_returns_the_path_and_writes_one_self_contained_file(exported):
    import onnx

    _, path = exported
    assert path.is_file()
    # no .onnx.data, no temp
    assert sorted(p.name for p in path.parent.iterdir()) == ["policy.onnx"]
    model = onnx.load(str(path), load_external_data=False)
    assert not any(
        onnx.external_data_helper.uses_external_data(t) for t in model.graph.initializer
    )


def test_passes_the_onnx_checker(exported):
    import onnx

    onnx.checker.check_model(str(exported[1]), full_check=True)


def test_has_the_contract_names_dtypes_and_shapes(exported):
    import onnx

    graph = onnx.load(str(exported[1])).graph

    def signature(values):
        return [
            (
                v.name,
                v.type.tensor_type.elem_type,
                [d.dim_param or d.dim_value for d in v.type.tensor_type.shape.dim],
            )
            for v in values
        ]

    [(in_name, in_type, (in_batch, in_width))] = signature(graph.input)
    [(out_name, out_type, (out_batch, out_width))] = signature(graph.output)
    assert (in_name, in_type, in_width) == ("obs", onnx.TensorProto.FLOAT, 10)
    assert (out_name, out_type, out_width) == ("action", onnx.TensorProto.FLOAT, 2)
    assert isinstance(in_batch, str) and in_batch == out_batch  # one symbolic batch dim


def test_metadata_names_the_contract_version_and_layouts(exported):
    import onnx

    from curriculum.common.export_onnx import ACT_LAYOUT, OBS_LAYOUT

    props = {p.key: p.value for p in onnx.load(str(exported[1])).metadata_props}
    assert props["zero2robot.tensor_contract"] == "v1"
    assert (
        props["zero2robot.obs_layout"].split(",") == list(OBS_LAYOUT)
        and len(OBS_LAYOUT) == 10
    )
    assert (
        props["zero2robot.act_layout"].split(",") == list(ACT_LAYOUT)
        and len(ACT_LAYOUT) == 2
    )


@pytest.mark.parametrize("batch", [1, 37])
def test_normalization_runs_inside_the_graph_on_raw_observations(exported, batch):
    import onnxruntime as ort
    import torch

    policy, path = exported
    raw_obs = (
        np.random.default_rng(batch).uniform(-2, 2, size=(batch, 10)).astype(np.float32)
    )
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["obs"]  # no separate stats input
    with torch.no_grad():
        expected = policy(torch.from_numpy(raw_obs)).numpy()
    np.testing.assert_allclose(
        session.run(None, {"obs": raw_obs})[0], expected, atol=1e-5
    )


def test_leaves_the_callers_policy_in_its_mode(tmp_path):
    from curriculum.common.export_onnx import export_policy

    policy = normalized_mlp().train()
    export_policy(policy, 10, 2, tmp_path / "p.onnx")
    assert policy.training


def test_rejects_dims_other_than_the_contracts(tmp_path):
    from curriculum.common.export_onnx import export_policy

    with pytest.raises(ValueError, match="contract v1"):
        export_policy(normalized_mlp(), 12, 2, tmp_path / "p.onnx")
    assert not (tmp_path / "p.onnx").exists()


def test_a_failed_export_keeps_the_previous_file(tmp_path):
    from torch import nn

    from curriculum.common.export_onnx import export_policy

    target = tmp_path / "p.onnx"
    export_policy(normalized_mlp(), 10, 2, target)
    before = target.read_bytes()
    wrong_output = nn.Sequential(nn.Linear(10, 3))  # 3 actions: not the contract
    with pytest.raises(ValueError, match=r"expected \(2, 2\)"):
        export_policy(wrong_output, 10, 2, target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.onnx"]


def test_exporting_again_replaces_the_file(tmp_path):
    from curriculum.common.export_onnx import export_policy

    target = tmp_path / "p.onnx"
    export_policy(normalized_mlp(seed=0), 10, 2, target)
    first = target.read_bytes()
    export_policy(normalized_mlp(seed=1), 10, 2, target)
    assert target.read_bytes() != first
