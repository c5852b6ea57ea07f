"""One seed for every source of randomness a chapter script touches.

`set_seed(seed)` seeds Python's `random`, NumPy's global state and torch (CPU and every
GPU), asks torch for deterministic kernels, and returns a fresh `numpy.random.Generator`
built from the same seed. Scripts draw their own randomness (the train/val split, say)
from that Generator rather than from NumPy's global state, so a library that happens to
call `np.random` cannot shift the split.

On CPU this gives bit-identical runs for the same seed on the same machine. On cuda or
mps a run is reproducible statistically, not bit for bit: some GPU kernels have no
deterministic version, and torch is told to warn about those rather than refuse them.
"""

import os
import random

import numpy as np
import torch


def set_seed(seed: int) -> np.random.Generator:
    """Seed python, numpy and torch with `seed`; return a numpy Generator seeded the
    same way."""
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool):
        raise TypeError(f"seed must be an int, got {type(seed).__name__}: {seed!r}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    seed = int(seed)
    random.seed(seed)
    np.random.seed(seed % 2**32)  # the legacy global state only takes 32 bits
    torch.manual_seed(seed)  # also seeds every cuda device
    # cuBLAS is only deterministic with a fixed workspace; it reads this before cuda
    # starts.
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    # autotuning may pick a different kernel each run
    torch.backends.cudnn.benchmark = False
    torch.backends.cudnn.deterministic = True
    # warn_only: GPU ops without a deterministic version still run (with a warning)
    # instead of stopping a learner's run; on CPU, every op this book uses is
    # deterministic.
    torch.use_deterministic_algorithms(True, warn_only=True)
    return np.random.default_rng(seed)
