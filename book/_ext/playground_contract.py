"""How the playground runs a policy file: its tensor contract, read from its ONNX
metadata, and chunking.py's execution rule for chunks (web/src/onnx_meta.js and
web/src/chunks.js are the page's twins of what is here;
tests/web/test_playground_chunks.py holds them equal).

v1 (curriculum/common/export_onnx.py): obs float32[batch, 10] -> action float32[batch,
2]. v2 (curriculum/common/export_chunks.py): obs float32[batch, 10] -> action
float32[batch, K, 2], with metadata zero2robot.chunk_size (K), zero2robot.n_action_steps
and zero2robot.ensemble ("off" or ACT's temporal-ensembling rate), the way its success
rate was measured.
"""

import json
import math
import re

import numpy as np

from curriculum.common.envs.pusht.pusht_env import PushTEnv

CONTRACTS = ("v1", "v2")
V2_KEYS = ("zero2robot.chunk_size", "zero2robot.n_action_steps", "zero2robot.ensemble")
# repr(float), as chunks.js
DECIMAL = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?", re.IGNORECASE)


def policy_contract(path) -> dict:
    """How to run the ONNX policy at `path`, from its metadata and output shape:
    {"version": "v1"} or {"version": "v2", "chunk_size": K, "n_action_steps": n,
    "ensemble": m or None}. Raises ValueError with one sentence on anything the page
    could not run (the same rules and words as web/src/onnx_meta.js's policyContract;
    quoted values as JSON, as there).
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
        raise ValueError(f"it declares {said}; the playground runs v1 or v2")
    layout = meta.get("zero2robot.obs_layout")
    if layout != ",".join(PushTEnv.OBS_LAYOUT):
        raise ValueError(
            f"its observation layout {layout!r} is not PushTEnv.OBS_LAYOUT"
        )
    contract = {"version": version}
    if version == "v2":
        missing = [key for key in V2_KEYS if key not in meta]
        if missing:
            raise ValueError(
                f"tensor contract v2 needs metadata {', '.join(missing)}, which it"
                " lacks"
            )
        k, n, rate = (meta[key] for key in V2_KEYS)
        if not (k.isdigit() and int(k) >= 1):
            raise ValueError(
                f"its zero2robot.chunk_size {json.dumps(k)} is not a whole number >= 1"
            )
        if not (n.isdigit() and 1 <= int(n) <= int(k)):
            raise ValueError(
                f"its zero2robot.n_action_steps {json.dumps(n)} is not a whole number"
                f" from 1 to its chunk size {k}"
            )
        if rate != "off" and not (
            DECIMAL.fullmatch(rate) and math.isfinite(float(rate))
        ):
            raise ValueError(
                f'its zero2robot.ensemble {json.dumps(rate)} is neither "off" nor a'
                " finite number"
            )
        contract |= {
            "chunk_size": int(k),
            "n_action_steps": int(n),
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
