"""How the playground runs a policy file: its tensor contract, read from its ONNX
metadata, and chunking.py's execution rule for chunks (web/src/onnx_meta.js and
web/src/chunks.js are the page's twins of what is here;
tests/web/test_playground_chunks.py holds them equal).

v1 (curriculum/common/export_onnx.py): obs float32[batch, 10] -> action float32[batch,
2]. v2 (curriculum/common/export_chunks.py): obs float32[batch, 10] -> action
float32[batch, K, 2], with metadata zero2robot.chunk_size (K), zero2robot.n_action_steps
and zero2robot.ensemble ("off" or ACT's temporal-ensembling rate), the way its success
rate was measured. denoiser-v1 (curriculum/common/export_denoiser.py, chapter 1.3): one
denoising step, (obs, x float32[batch, K, 2], t float32[batch]) -> velocity
float32[batch, K, 2], with zero2robot.chunk_size, .steps, .n_action_steps, .act_min and
.act_range; the consumer runs diffusion.py's sampling loop (`sample_plans` here,
web/src/sampler.js in the page) and its receding horizon (`Chunks`, never ensembled).
The noise of the page's plans comes from a seeded stream (`Gaussian`, the twin of
sampler.js's `gaussian`), PLANS plans each time it plans, the first one run.
"""

import json
import math
import re

import numpy as np

from curriculum.common.envs.pusht.pusht_env import PushTEnv

DENOISER = "denoiser-v1"
CONTRACTS = ("v1", "v2", DENOISER)
V2_KEYS = ("zero2robot.chunk_size", "zero2robot.n_action_steps", "zero2robot.ensemble")
DENOISER_KEYS = (
    "zero2robot.chunk_size",
    "zero2robot.steps",
    "zero2robot.n_action_steps",
    "zero2robot.act_min",
    "zero2robot.act_range",
)
PLANS = 8  # plans a denoiser samples each time it plans: one run, the rest drawn faint
NOISE_SEED = 0  # the seed of the page's noise stream (config.json's sampler.seed)
# repr(float), as chunks.js
DECIMAL = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?", re.IGNORECASE)


def policy_contract(path) -> dict:
    """How to run the ONNX policy at `path`, from its metadata and output shape:
    {"version": "v1"}, {"version": "v2", "chunk_size": K, "n_action_steps": n,
    "ensemble": m or None} or {"version": "denoiser-v1", "chunk_size", "steps",
    "n_action_steps", "ensemble": None, "act_min", "act_range"}. Raises ValueError
    with one sentence on anything the page could not run (the same rules and words
    as web/src/onnx_meta.js's policyContract; quoted values as JSON, as there).
    """
    import onnx  # noqa: PLC0415 (only pages with a playground need it)

    model = onnx.load(str(path), load_external_data=False)
    meta = {p.key: p.value for p in model.metadata_props}
    version = meta.get("zero2robot.tensor_contract")
    if version not in CONTRACTS:
        said = (
            "no tensor contract (zero2robot.tensor_contract)"
            if version is None
            else f"tensor contract {json.dumps(version)}"
        )
        raise ValueError(
            f"it declares {said}; the playground runs v1, v2 or denoiser-v1"
        )
    layout = meta.get("zero2robot.obs_layout")
    if layout != ",".join(PushTEnv.OBS_LAYOUT):
        raise ValueError(
            f"its observation layout {layout!r} is not PushTEnv.OBS_LAYOUT"
        )
    contract = {"version": version}
    if version == DENOISER:
        return _denoiser_contract(model, meta)
    if version == "v2":
        missing = [key for key in V2_KEYS if key not in meta]
        if missing:
            raise ValueError(
                f"tensor contract v2 needs metadata {', '.join(missing)}, which it"
                " lacks"
            )
        k = _whole(meta, "zero2robot.chunk_size", 1)
        n = _whole(meta, "zero2robot.n_action_steps", 1, k)
        rate = meta["zero2robot.ensemble"]
        if rate != "off" and not (
            DECIMAL.fullmatch(rate) and math.isfinite(float(rate))
        ):
            raise ValueError(
                f'its zero2robot.ensemble {json.dumps(rate)} is neither "off" nor a'
                " finite number"
            )
        contract |= {
            "chunk_size": k,
            "n_action_steps": n,
            "ensemble": None if rate == "off" else float(rate),
        }
    outputs = {o.name: o for o in model.graph.output}
    if "action" not in outputs:
        raise ValueError(
            f"it has no output named 'action' (its outputs: {', '.join(outputs)})"
        )
    dims = [d.dim_value or None for d in outputs["action"].type.tensor_type.shape.dim]
    want = [None, 2] if version == "v1" else [None, contract["chunk_size"], 2]
    if len(dims) != len(want) or any(
        w and d and d != w for d, w in zip(dims, want, strict=True)
    ):
        shape = ", ".join("batch" if d is None else str(d) for d in dims)
        raise ValueError(
            f"its output 'action' is [{shape}], not the [batch,"
            f" {', '.join(map(str, want[1:]))}] of tensor contract {version}"
        )
    return contract


class Chunks:
    """chunking.py's rollout rule for one episode (its `rollout` region;
    web/src/chunks.js is its twin in the page): without ensembling, plan when t % n == 0
    and run the plan's entry t % n; with ensembling rate m, plan every step, keep the
    last K chunks and run the mean of each one's entry for step t, chunk j (0 the
    oldest) weighted exp(-m * j)."""

    def __init__(self, plan, contract):
        self.plan, self.k = plan, contract["chunk_size"]
        self.n, self.m = contract["n_action_steps"], contract["ensemble"]
        self.recent, self.t = [], 0

    def act(self, obs):
        """The action for this step; also returns the chunk planned at it, or None."""
        planned = None
        if self.m is not None or self.t % self.n == 0:
            planned = self.plan(obs)
            self.recent = [*self.recent, planned][-self.k :]
        if self.m is None:
            action = self.recent[-1][self.t % self.n]
        else:
            last = len(self.recent) - 1
            predictions = np.stack([c[last - j] for j, c in enumerate(self.recent)])
            weights = np.exp(-self.m * np.arange(len(self.recent)))[:, None]
            action = (weights * predictions).sum(axis=0) / weights.sum()
        self.t += 1
        return action, planned


def plan_path(pusher_xy, chunk):
    """Where `chunk` would take the pusher from `pusher_xy` (the start included), as
    chunking.py draws it: pusher_xy + cumsum(clip(action, -1, 1)) * MAX_SPEED /
    CONTROL_HZ."""
    reach = PushTEnv.MAX_SPEED / PushTEnv.CONTROL_HZ
    path = np.asarray(pusher_xy) + reach * np.cumsum(np.clip(chunk, -1.0, 1.0), axis=0)
    return np.vstack([pusher_xy, path])


def _whole(meta, key, low, high=None):
    value = meta[key]
    if not (value.isdigit() and low <= int(value) <= (high or int(value))):
        upto = f" from {low} to its chunk size {high}" if high else f" >= {low}"
        raise ValueError(f"its {key} {json.dumps(value)} is not a whole number{upto}")
    return int(value)


def _pair(meta, key):
    parts = meta[key].split(",")
    if len(parts) != 2 or not all(
        DECIMAL.fullmatch(p.strip()) and math.isfinite(float(p)) for p in parts
    ):
        raise ValueError(
            f"its {key} {json.dumps(meta[key])} is not two finite numbers,"
            " comma-separated"
        )
    return [float(np.float32(p)) for p in parts]  # float32, as the program unscales


def _denoiser_contract(model, meta):
    """policy_contract for denoiser-v1: its metadata, then its tensors."""
    missing = [key for key in DENOISER_KEYS if key not in meta]
    if missing:
        raise ValueError(
            f"tensor contract {DENOISER} needs metadata {', '.join(missing)}, which"
            " it lacks"
        )
    k = _whole(meta, "zero2robot.chunk_size", 1)
    contract = {
        "version": DENOISER,
        "chunk_size": k,
        "steps": _whole(meta, "zero2robot.steps", 1),
        "n_action_steps": _whole(meta, "zero2robot.n_action_steps", 1, k),
        "ensemble": None,
        "act_min": _pair(meta, "zero2robot.act_min"),
        "act_range": _pair(meta, "zero2robot.act_range"),
    }
    inputs = [i.name for i in model.graph.input]
    outputs = {o.name: o for o in model.graph.output}
    if sorted(inputs) != ["obs", "t", "x"] or "velocity" not in outputs:
        raise ValueError(
            f"its tensors are ({', '.join(inputs)}) -> ({', '.join(outputs)}), not"
            f" (obs, x, t) -> (velocity) of tensor contract {DENOISER}"
        )
    dims = [d.dim_value or None for d in outputs["velocity"].type.tensor_type.shape.dim]
    if len(dims) != 3 or any(
        d and d != w for d, w in zip(dims[1:], (k, 2), strict=True)
    ):
        shape = ", ".join("batch" if d is None else str(d) for d in dims)
        raise ValueError(
            f"its output 'velocity' is [{shape}], not the [batch, {k}, 2] of tensor"
            f" contract {DENOISER}"
        )
    return contract


MASK = 0xFFFFFFFF


def _mix32(value):
    """murmur3's 32-bit finaliser, as sampler.js's mix32."""
    z = value & MASK
    z = ((z ^ (z >> 16)) * 0x85EBCA6B) & MASK
    z = ((z ^ (z >> 13)) * 0xC2B2AE35) & MASK
    return z ^ (z >> 16)


class Gaussian:
    """sampler.js's `gaussian(seed)` in Python, draw for draw: xorshift128 uniforms
    (u + 0.5) / 2**32, Box-Muller pairs, cos first."""

    def __init__(self, seed):
        self.state = [_mix32(seed + k * 0x9E3779B9) for k in (1, 2, 3, 4)]
        if not any(self.state):
            self.state[3] = 1
        self.spare = None

    def uniform(self):
        x, _, _, w = self.state
        t = (x ^ (x << 11)) & MASK
        self.state = [*self.state[1:3], w, w ^ (w >> 19) ^ t ^ (t >> 8)]
        return (self.state[3] + 0.5) / 2**32

    def next(self):
        if self.spare is not None:
            z, self.spare = self.spare, None
            return z
        radius = math.sqrt(-2.0 * math.log(self.uniform()))
        angle = 2.0 * math.pi * self.uniform()
        self.spare = radius * math.sin(angle)
        return radius * math.cos(angle)

    def draw(self, shape):
        """float32 draws of `shape`, in C order (as the page fills its noise)."""
        count = int(np.prod(shape))
        return np.array([self.next() for _ in range(count)], np.float32).reshape(shape)


def sample_plans(velocity, contract, obs, noise):
    """diffusion.py's `sample` on onnxruntime: plans for one raw observation from
    `noise` float32[N, K, 2]; `velocity(obs, x, t)` is the exported step. Returns the
    raw chunks float32[N, K, 2]."""
    steps = contract["steps"]
    low = np.float32(contract["act_min"])
    scale = np.float32(contract["act_range"])
    batch = np.repeat(np.asarray(obs, np.float32)[None, :], len(noise), axis=0)
    x = np.asarray(noise, np.float32)
    for i in range(steps):
        t = np.full(len(noise), i / steps, np.float32)
        x = x + velocity(batch, x, t) / np.float32(steps)
    one, two = np.float32(1.0), np.float32(2.0)
    return (np.clip(x, -one, one) + one) / two * scale + low
