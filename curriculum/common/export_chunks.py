"""Export a chunk policy to ONNX under tensor contract v2, the file the playground plans with.

Tensor contract v2 (chapter 1.2 onwards; v1, one action per observation, is export_onnx.py):
- input  `obs`    float32[batch, 10], the raw observation in PushTEnv.OBS_LAYOUT order;
- output `action` float32[batch, K, 2], the next K raw pusher velocity commands, the first
  for the step the observation was taken at, in PushTEnv.ACT_LAYOUT order;
- normalization inside the graph and one self-contained file, as in v1;
- metadata_props name the contract, both layouts, K (`zero2robot.chunk_size`) and how the
  policy was evaluated: `zero2robot.n_action_steps` (actions run before replanning) and
  `zero2robot.ensemble` (ACT's temporal-ensembling rate m, or "off"), so a consumer runs
  the chunks the way the committed success rate was measured.

The output keeps v1's name, so the parity check (assert_parity.py) reads either contract.
"""

import copy
import warnings
from pathlib import Path

import onnx
import torch

from curriculum.common.atomic import write_atomically
from curriculum.common.export_onnx import (
    CONTRACT_METADATA,
    _save_program,
    strip_node_metadata,
)

CONTRACT_VERSION = "v2"


def export_chunk_policy(
    policy: torch.nn.Module,
    chunk_size: int,
    path,
    *,
    n_action_steps: int,
    ensemble,
    program=None,
) -> Path:
    """Write `policy` (raw obs[B, 10] -> raw actions[B, K, 2]) to `path` under contract v2.

    `ensemble` is the temporal-ensembling rate or None; with `program`, also save the
    torch.export program (see export_onnx.export_policy). Returns the ONNX path.
    """
    obs_dim = len(CONTRACT_METADATA["zero2robot.obs_layout"].split(","))
    act_dim = len(CONTRACT_METADATA["zero2robot.act_layout"].split(","))
    # the caller's policy keeps its device
    cpu_policy = copy.deepcopy(policy).cpu().eval()
    # batch 2: torch.export specializes a batch of 1
    example_obs = torch.zeros(2, obs_dim)
    with torch.no_grad():
        shape = tuple(cpu_policy(example_obs).shape)
    if shape != (2, chunk_size, act_dim):
        raise ValueError(
            f"policy maps obs[2, {obs_dim}] to {shape}, expected (2, {chunk_size}, {act_dim})"
        )
    with warnings.catch_warnings():  # torch.export's internal deprecation chatter
        warnings.simplefilter("ignore", FutureWarning)
        exported = torch.export.export(
            cpu_policy, (example_obs,), dynamic_shapes=({0: torch.export.Dim("batch")},)
        )
        model = torch.onnx.export(
            exported,
            input_names=["obs"],
            output_names=["action"],
            dynamo=True,
            external_data=False,
            verbose=False,
        ).model_proto
    strip_node_metadata(model)
    model.producer_name = "zero2robot"
    onnx.helper.set_model_props(
        model,
        CONTRACT_METADATA
        | {
            "zero2robot.tensor_contract": CONTRACT_VERSION,
            "zero2robot.chunk_size": str(chunk_size),
            "zero2robot.n_action_steps": str(n_action_steps),
            "zero2robot.ensemble": "off" if ensemble is None else repr(float(ensemble)),
        },
    )
    onnx.checker.check_model(model, full_check=True)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if program is not None:
        for node in exported.graph.nodes:  # source locations hold this machine's paths
            node.meta.pop("stack_trace", None)
        write_atomically(Path(program), lambda tmp: _save_program(exported, tmp))
    return write_atomically(
        path, lambda tmp: onnx.save_model(model, tmp, save_as_external_data=False)
    )
