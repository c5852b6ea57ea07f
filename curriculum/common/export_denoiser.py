"""Export one denoising step of a chunk policy to ONNX, and check it against torch.

A diffusion-style policy plans by calling its denoiser several times, so what ships is
the step, and the consumer runs the loop (chapter 1.3 says how, in its metadata):

- inputs  `obs` float32[batch, 10], the raw observation in PushTEnv.OBS_LAYOUT order;
  `x` float32[batch, K, 2], the chunk being denoised, in the policy's scaled action
  space ([-1, 1] per entry once denoised); `t` float32[batch], the time in [0, 1];
- output `velocity` float32[batch, K, 2], dx/dt at (x, t): a flow-matching sampler
  starts from x ~ N(0, I) at t = 0 and takes Euler steps of 1/steps up to t = 1;
- metadata_props: the v1 layouts, `zero2robot.tensor_contract` = "denoiser-v1",
  `zero2robot.chunk_size`, `zero2robot.steps`, `zero2robot.n_action_steps`, and
  `zero2robot.act_min` / `zero2robot.act_range` (comma-separated), which map a final
  x, clipped to [-1, 1], to raw actions: (x + 1) / 2 * range + min.

`assert_step_parity` is assert_parity.py's gate for this contract: the largest
|torch - onnxruntime| over random inputs, ParityError above the tolerance.
"""

import copy
import warnings
from pathlib import Path

import numpy as np
import onnx
import torch

from curriculum.common.assert_parity import (
    ParityError,
    _onnx_session,
    random_observations,
)
from curriculum.common.atomic import write_atomically
from curriculum.common.export_onnx import (
    CONTRACT_METADATA,
    OBS_LAYOUT,
    strip_node_metadata,
)

CONTRACT_VERSION = "denoiser-v1"


def export_denoiser(
    denoiser,
    chunk_size: int,
    path,
    *,
    steps: int,
    n_action_steps: int,
    act_min,
    act_range,
) -> Path:
    """Write `denoiser` ((obs, x, t) -> velocity) to `path`; return the path."""
    model = copy.deepcopy(denoiser).cpu().eval()
    example = (
        torch.zeros(2, len(OBS_LAYOUT)),
        torch.zeros(2, chunk_size, 2),
        torch.full((2,), 0.5),
    )
    batch = torch.export.Dim("batch")
    with warnings.catch_warnings():  # torch.export's internal deprecation chatter
        warnings.simplefilter("ignore", FutureWarning)
        exported = torch.export.export(
            model, example, dynamic_shapes=({0: batch}, {0: batch}, {0: batch})
        )
        program = torch.onnx.export(
            exported,
            input_names=["obs", "x", "t"],
            output_names=["velocity"],
            dynamo=True,
            external_data=False,
            verbose=False,
        )
    proto = program.model_proto
    strip_node_metadata(proto)  # no paths of the exporting machine in the file
    proto.producer_name = "zero2robot"
    onnx.helper.set_model_props(
        proto,
        CONTRACT_METADATA
        | {
            "zero2robot.tensor_contract": CONTRACT_VERSION,
            "zero2robot.chunk_size": str(chunk_size),
            "zero2robot.steps": str(steps),
            "zero2robot.n_action_steps": str(n_action_steps),
            "zero2robot.act_min": ",".join(repr(float(v)) for v in act_min),
            "zero2robot.act_range": ",".join(repr(float(v)) for v in act_range),
        },
    )
    onnx.checker.check_model(proto, full_check=True)
    path = Path(path)
    return write_atomically(
        path, lambda tmp: onnx.save_model(proto, tmp, save_as_external_data=False)
    )


def assert_step_parity(
    denoiser,
    onnx_path,
    chunk_size: int,
    n: int = 1000,
    tol: float = 1e-4,
    seed: int = 0,
) -> float:
    """Max |torch - onnxruntime| of the step over `n` random (obs, x, t), from a
    Generator of its own; ParityError if it is not below `tol`."""
    rng = np.random.default_rng(seed)
    obs = random_observations(len(OBS_LAYOUT), n, seed)
    x = rng.standard_normal((n, chunk_size, 2)) * rng.choice([1.0, 3.0], (n, 1, 1))
    inputs = {
        "obs": obs,
        "x": x.astype(np.float32),
        "t": rng.uniform(0.0, 1.0, n).astype(np.float32),
    }
    onnx_velocity = _onnx_session(onnx_path).run(["velocity"], inputs)[0]
    device = next(iter(denoiser.parameters())).device
    with torch.no_grad():
        torch_velocity = (
            denoiser(*(torch.from_numpy(v).to(device) for v in inputs.values()))
            .cpu()
            .numpy()
        )
    if torch_velocity.shape != onnx_velocity.shape:
        raise ParityError(
            f"{onnx_path}: torch gives {torch_velocity.shape}, "
            f"onnxruntime {onnx_velocity.shape}"
        )
    delta = float(np.max(np.abs(torch_velocity.astype(np.float64) - onnx_velocity)))
    if not delta < tol:  # `not <` also catches NaN
        raise ParityError(
            f"{onnx_path}: torch and onnxruntime disagree by {delta:.3e} "
            f"(tolerance {tol:.0e}) on {n} random inputs"
        )
    return delta
