"""Export a policy to ONNX under tensor contract v1, the file the browser playground runs.

Tensor contract v1 (the playground and every other consumer rely on it):
- input  `obs`    float32[batch, 10], the raw observation in PushTEnv.OBS_LAYOUT order;
- output `action` float32[batch, 2], the raw pusher velocity command in PushTEnv.ACT_LAYOUT
  order;
- normalization happens inside the graph, so a consumer feeds observations straight
  from the simulator and there is no stats file to lose;
- one self-contained .onnx file (no external .onnx.data);
- metadata_props name the contract version and both layouts.

The file is written atomically (curriculum/common/atomic.py): a reader sees the old file or
the new one, never half of one.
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


def export_policy(policy: torch.nn.Module, obs_dim: int, act_dim: int, path) -> Path:
    """Write `policy` (raw obs -> raw action) to `path` as a contract-v1 ONNX file; return the path."""
    if (obs_dim, act_dim) != (len(OBS_LAYOUT), len(ACT_LAYOUT)):
        raise ValueError(
            f"tensor contract {CONTRACT_VERSION} is obs[{len(OBS_LAYOUT)}] -> "
            f"action[{len(ACT_LAYOUT)}], got obs_dim={obs_dim}, act_dim={act_dim}"
        )
    path = Path(path)
    # Export a CPU copy so the caller's policy keeps its device and train/eval mode.
    cpu_policy = copy.deepcopy(policy).cpu().eval()
    example_obs = torch.zeros(2, obs_dim)  # batch 2: torch.export specializes a batch of 1
    with torch.no_grad():
        out = cpu_policy(example_obs)
    if tuple(out.shape) != (2, act_dim):
        raise ValueError(
            f"policy maps obs[2, {obs_dim}] to {tuple(out.shape)}, expected (2, {act_dim})"
        )

    with warnings.catch_warnings():  # torch.export's internal deprecation chatter
        warnings.simplefilter("ignore", FutureWarning)
        program = torch.onnx.export(
            cpu_policy,
            (example_obs,),
            input_names=["obs"],
            output_names=["action"],
            dynamo=True,
            external_data=False,
            verbose=False,
            dynamic_shapes=({0: torch.export.Dim("batch")},),
        )
    model = program.model_proto
    model.producer_name = "zero2robot"
    onnx.helper.set_model_props(model, CONTRACT_METADATA)
    onnx.checker.check_model(model, full_check=True)

    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomically(
        path, lambda tmp: onnx.save_model(model, tmp, save_as_external_data=False)
    )
