"""Export a policy to ONNX under tensor contract v1, the file the browser playground
runs.

Tensor contract v1 (the playground and every other consumer rely on it):
- input  `obs`    float32[batch, 10], the raw observation in PushTEnv.OBS_LAYOUT order;
- output `action` float32[batch, 2], the raw pusher velocity command in
  PushTEnv.ACT_LAYOUT order;
- normalization happens inside the graph, so a consumer feeds observations straight
  from the simulator and there is no stats file to lose;
- one self-contained .onnx file (no external .onnx.data);
- metadata_props name the contract version and both layouts.

The file is written atomically (curriculum/common/atomic.py): a reader sees the old file
or the new one, never half of one.
"""

import copy
import warnings
from pathlib import Path

import onnx
import torch

from curriculum.common.atomic import write_atomically
from curriculum.common.envs.pusht.pusht_env import PushTEnv

CONTRACT_VERSION = "v1"
OBS_LAYOUT, ACT_LAYOUT = PushTEnv.OBS_LAYOUT, PushTEnv.ACT_LAYOUT  # the env owns both
CONTRACT_METADATA = {
    "zero2robot.tensor_contract": CONTRACT_VERSION,
    "zero2robot.obs_layout": ",".join(OBS_LAYOUT),
    "zero2robot.act_layout": ",".join(ACT_LAYOUT),
    "zero2robot.obs_units": "meters for x/y, unitless for sin/cos; raw, not normalized",
    "zero2robot.act_units": "pusher velocity command in [-1, 1]",
}


def export_policy(
    policy: torch.nn.Module, obs_dim: int, act_dim: int, path, program=None
) -> Path:
    """Write `policy` (raw obs -> raw action) to `path` as a contract-v1 ONNX file;
    return the path.

    With `program` (a path), also save the ``torch.export`` program the ONNX file is
    made from (torch's successor to TorchScript):
    ``torch.export.load(program).module()`` runs the policy in any process, without the
    source of its class.
    """
    if (obs_dim, act_dim) != (len(OBS_LAYOUT), len(ACT_LAYOUT)):
        raise ValueError(
            f"tensor contract {CONTRACT_VERSION} is obs[{len(OBS_LAYOUT)}] -> "
            f"action[{len(ACT_LAYOUT)}], got obs_dim={obs_dim}, act_dim={act_dim}"
        )
    return export_graph(policy, (act_dim,), path, CONTRACT_METADATA, program)


def export_graph(
    policy: torch.nn.Module, action_shape: tuple, path, metadata: dict, program=None
) -> Path:
    """The export every tensor contract shares: obs float32[B, 10] -> `action`
    float32[B, *action_shape], checked, stripped of this machine's paths, with
    `metadata` as the file's metadata_props, written atomically (and the torch.export
    `program`).
    """
    path = Path(path)
    # Export a CPU copy so the caller's policy keeps its device and train/eval mode.
    cpu_policy = copy.deepcopy(policy).cpu().eval()
    # batch 2: torch.export specializes a batch of 1
    example_obs = torch.zeros(2, len(OBS_LAYOUT))
    with torch.no_grad():
        shape = tuple(cpu_policy(example_obs).shape)
    if shape != (2, *action_shape):
        raise ValueError(
            f"policy maps obs[2, {len(OBS_LAYOUT)}] to {shape}, "
            f"expected {(2, *action_shape)}"
        )

    with warnings.catch_warnings():  # torch.export's internal deprecation chatter
        warnings.simplefilter("ignore", FutureWarning)
        exported = torch.export.export(
            cpu_policy, (example_obs,), dynamic_shapes=({0: torch.export.Dim("batch")},)
        )
        onnx_program = torch.onnx.export(
            exported,
            input_names=["obs"],
            output_names=["action"],
            dynamo=True,
            external_data=False,
            verbose=False,
        )
    model = onnx_program.model_proto
    strip_node_metadata(model)
    model.producer_name = "zero2robot"
    onnx.helper.set_model_props(model, metadata)
    onnx.checker.check_model(model, full_check=True)

    path.parent.mkdir(parents=True, exist_ok=True)
    if program is not None:
        for node in exported.graph.nodes:  # source locations: absolute paths, as above
            node.meta.pop("stack_trace", None)
        write_atomically(Path(program), lambda tmp: _save_program(exported, tmp))
    return write_atomically(
        path, lambda tmp: onnx.save_model(model, tmp, save_as_external_data=False)
    )


def _save_program(exported, path) -> None:
    with open(path, "wb") as handle:  # a file object: torch.export wants names in .pt2
        torch.export.save(exported, handle)


def load_program(path) -> torch.nn.Module:
    """The policy saved by ``export_policy(..., program=path)``, as a callable
    module."""
    with open(path, "rb") as handle, warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # read-only buffer note from torch
        return torch.export.load(handle).module()


def strip_node_metadata(model: onnx.ModelProto) -> None:
    """Drop what torch's exporter writes per node for debugging: stack traces and source
    locations, which hold absolute paths of the exporting machine (site-packages, the
    script). The graph does not read them; a published file should not carry them."""
    graphs = [model.graph, *(f for f in model.functions)]
    while graphs:
        graph = graphs.pop()
        nodes = graph.node
        for node in nodes:
            del node.metadata_props[:]
            node.doc_string = ""
            graphs += [a.g for a in node.attribute if a.HasField("g")]
            graphs += [g for a in node.attribute for g in a.graphs]
        if hasattr(graph, "metadata_props"):
            del graph.metadata_props[:]
        if hasattr(graph, "doc_string"):
            graph.doc_string = ""
