"""Prove that torch and onnxruntime compute the same actions before an ONNX file ships.

In process:  `assert_parity(policy, onnx_path, obs_dim)` returns the largest absolute
difference between the two on `n` random observations and raises ParityError above
`tol`.

From a shell, in a fresh interpreter that has never seen the policy's class:

    python curriculum/common/assert_parity.py MODEL.onnx MODEL.pt2

reloads the torch.export program (it carries its own graph, so no class is needed) and
the ONNX file, runs the same check, prints one line and exits 0, or prints one `error:`
line and exits 1.

The observations are drawn from the check's own seeded Generator (never the global RNG,
so calling it does not change a script's later random draws). A third of them lie on the
table (|x| <= 0.35 m), a third within the sin/cos range, a third far outside anything a
policy saw in training, which is where the clamp and normalization in the graph must
agree.
"""

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from curriculum.common.export_onnx import load_program

# Half-widths of the three sampling bands: table, sin/cos, well beyond both.
SAMPLE_BANDS = (0.35, 1.0, 3.0)


class ParityError(AssertionError):
    """torch and onnxruntime disagree by more than the tolerance."""


def random_observations(obs_dim: int, n: int, seed: int = 0) -> np.ndarray:
    """`n` float32 observations, each row scaled to one of SAMPLE_BANDS."""
    rng = np.random.default_rng(seed)
    half_width = rng.choice(SAMPLE_BANDS, size=(n, 1))
    return (rng.uniform(-1.0, 1.0, size=(n, obs_dim)) * half_width).astype(np.float32)


def _onnx_session(onnx_path):
    import onnxruntime as ort  # imported here: only the parity check needs it

    options = ort.SessionOptions()
    options.intra_op_num_threads = 1  # one thread: the same result every time it runs
    options.log_severity_level = 3  # errors only
    return ort.InferenceSession(
        str(onnx_path), options, providers=["CPUExecutionProvider"]
    )


def assert_parity(
    policy, onnx_path, obs_dim: int, n: int = 1000, tol: float = 1e-4, seed: int = 0
) -> float:
    """Max |torch - onnxruntime| over `n` random observations; raise ParityError if >=
    tol."""
    obs = random_observations(obs_dim, n, seed)
    session = _onnx_session(onnx_path)
    onnx_actions = session.run(["action"], {"obs": obs})[0]

    device = next(iter(policy.parameters()), torch.empty(0)).device
    # a torch.export module refuses eval(): it was exported in eval mode
    switch = policy.training and not isinstance(policy, torch.fx.GraphModule)
    if switch:
        policy.eval()
    with torch.no_grad():
        torch_actions = policy(torch.from_numpy(obs).to(device)).cpu().numpy()
    if switch:
        policy.train()
    if torch_actions.shape != onnx_actions.shape:
        raise ParityError(
            f"{onnx_path}: torch gives actions of shape {torch_actions.shape}, "
            f"onnxruntime {onnx_actions.shape}"
        )
    delta = float(np.max(np.abs(torch_actions.astype(np.float64) - onnx_actions)))
    if not delta < tol:  # `not <` also catches NaN
        raise ParityError(
            f"{onnx_path}: torch and onnxruntime disagree by {delta:.3e} "
            f"(tolerance {tol:.0e}) on {n} random observations"
        )
    return delta


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description="Check an ONNX policy against its torch.export twin."
    )
    parser.add_argument(
        "onnx_path", type=Path, help="the exported policy, e.g. bc_policy.onnx"
    )
    parser.add_argument(
        "program_path",
        type=Path,
        help="the same policy as a torch.export program, e.g. bc_policy.pt2",
    )
    parser.add_argument(
        "--n", type=int, default=1000, help="number of random observations"
    )
    parser.add_argument(
        "--tol", type=float, default=1e-4, help="largest allowed |torch - onnx|"
    )
    args = parser.parse_args(argv)

    def fail(message: str) -> int:
        print(f"error: {message}", file=sys.stderr)
        return 1

    for path in (args.onnx_path, args.program_path):
        if not path.is_file():
            return fail(f"no such file: {path}")
    try:
        session = _onnx_session(args.onnx_path)
    # onnxruntime raises several unrelated types for a bad file
    except Exception as err:
        return fail(
            f"{args.onnx_path} is not a loadable ONNX model ({type(err).__name__}: "
            f"{str(err).splitlines()[0] if str(err) else ''})"
        )
    inputs = session.get_inputs()
    if [i.name for i in inputs] != ["obs"] or not isinstance(inputs[0].shape[-1], int):
        return fail(
            f"{args.onnx_path} does not follow tensor contract v1 "
            "(expected one input `obs` of shape [batch, obs_dim])"
        )
    obs_dim = inputs[0].shape[-1]
    try:
        policy = load_program(args.program_path)
    except Exception as err:  # torch.export.load raises several types for a bad file
        return fail(
            f"{args.program_path} is not a loadable torch.export program"
            f" ({type(err).__name__})"
        )
    try:
        delta = assert_parity(policy, args.onnx_path, obs_dim, n=args.n, tol=args.tol)
    except ParityError as err:
        return fail(f"parity failed: {err}")
    except Exception as err:  # e.g. a program of another shape
        return fail(
            f"could not run both models on obs[{args.n}, {obs_dim}] "
            f"({type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''})"
        )
    print(
        f"parity ok: max |torch - onnx| = {delta:.2e} over {args.n} observations "
        f"(tolerance {args.tol:.0e})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
