"""Export a policy to ONNX under tensor contract v1, the file the browser playground runs.

Tensor contract v1 (SPEC §9):
- input  `obs`    float32[batch, 10], the raw observation in OBS_LAYOUT order;
- output `action` float32[batch, 2], the raw pusher velocity command in ACT_LAYOUT order;
- normalization happens inside the graph, so a consumer feeds observations straight
  from the simulator and there is no stats file to lose;
- one self-contained .onnx file (no external .onnx.data);
- metadata_props name the contract version and both layouts.

The file is written atomically: a reader sees the old file or the new one, never half of one.
"""

import copy
import os
import tempfile
import warnings
from pathlib import Path

import onnx
import torch

CONTRACT_VERSION = "v1"
OBS_LAYOUT = ("pusher_x", "pusher_y", "block_x", "block_y", "block_sin_yaw", "block_cos_yaw",
              "target_x", "target_y", "target_sin_yaw", "target_cos_yaw")
ACT_LAYOUT = ("pusher_vx", "pusher_vy")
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
        raise ValueError(f"tensor contract {CONTRACT_VERSION} is obs[{len(OBS_LAYOUT)}] -> "
                         f"action[{len(ACT_LAYOUT)}], got obs_dim={obs_dim}, act_dim={act_dim}")
    path = Path(path)
    # Export a CPU copy so the caller's policy keeps its device and train/eval mode.
    cpu_policy = copy.deepcopy(policy).cpu().eval()
    example_obs = torch.zeros(2, obs_dim)  # batch 2: torch.export specializes a batch of 1
    with torch.no_grad():
        out = cpu_policy(example_obs)
    if tuple(out.shape) != (2, act_dim):
        raise ValueError(f"policy maps obs[2, {obs_dim}] to {tuple(out.shape)}, "
                         f"expected (2, {act_dim})")

    with warnings.catch_warnings():  # torch.export's internal deprecation chatter
        warnings.simplefilter("ignore", FutureWarning)
        program = torch.onnx.export(
            cpu_policy, (example_obs,), input_names=["obs"], output_names=["action"],
            dynamo=True, external_data=False, verbose=False,
            dynamic_shapes=({0: torch.export.Dim("batch")},),
        )
    model = program.model_proto
    model.producer_name = "zero2robot"
    onnx.helper.set_model_props(model, CONTRACT_METADATA)
    onnx.checker.check_model(model, full_check=True)

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        onnx.save_model(model, tmp, save_as_external_data=False)
        os.chmod(tmp, 0o644)  # mkstemp makes it owner-only; a model file is for everyone
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
