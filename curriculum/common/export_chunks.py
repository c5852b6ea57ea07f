"""Export a chunk policy to ONNX under tensor contract v2, the file the playground plans
with.

Tensor contract v2 (chapter 1.2 onwards; v1, one action per observation, is
export_onnx.py):
- input  `obs`    float32[batch, 10], the raw observation in PushTEnv.OBS_LAYOUT order;
- output `action` float32[batch, K, 2], the next K raw pusher velocity commands, the
  first for the step the observation was taken at, in PushTEnv.ACT_LAYOUT order;
- normalization inside the graph and one self-contained file, as in v1;
- metadata_props name the contract, both layouts, K (`zero2robot.chunk_size`) and how
  the policy was evaluated: `zero2robot.n_action_steps` (actions run before replanning)
  and `zero2robot.ensemble` (ACT's temporal-ensembling rate m, or "off"), so a consumer
  runs the chunks the way the committed success rate was measured.

The output keeps v1's name, so the parity check (assert_parity.py) reads either
contract.
"""

from pathlib import Path

import torch

from curriculum.common.export_onnx import ACT_LAYOUT, CONTRACT_METADATA, export_graph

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
    """Write `policy` (raw obs[B, 10] -> raw actions[B, K, 2]) to `path` under contract
    v2.

    `ensemble` is the temporal-ensembling rate or None; with `program`, also save the
    torch.export program (see export_onnx.export_policy). Returns the ONNX path.
    """
    metadata = CONTRACT_METADATA | {
        "zero2robot.tensor_contract": CONTRACT_VERSION,
        "zero2robot.chunk_size": str(chunk_size),
        "zero2robot.n_action_steps": str(n_action_steps),
        "zero2robot.ensemble": "off" if ensemble is None else repr(float(ensemble)),
    }
    action_shape = (chunk_size, len(ACT_LAYOUT))
    return export_graph(policy, action_shape, path, metadata, program)
