"""The files a playground page loads, and what its Start button costs the reader.

The build copies the page's code (web/src/, SOURCES), the single-threaded wasm builds of
MuJoCo and onnxruntime-web (web/node_modules/, VENDOR), pusht.xml and, per playground,
config.json and the policy into _static/playground/ (`write_assets`); nothing is fetched
from another host. `start_weight` counts what Start then downloads, as a host serving
the site's pre-compressed copies sends it (precompress.py), for the button's label
(playground_html.starter). `check --html` compares the site with these same lists
(tools/site_files.py).
"""

import json
import shutil
from pathlib import Path

import precompress

from curriculum.common.envs.pusht import pusht_env

WEB = "web"
SOURCES = [
    "playground.js",
    "recorder.js",
    "gamepad.js",
    "kept.js",
    "session.js",
    "session_panel.js",
    "pusht.js",
    "obs.js",
    "tgeom.js",
    "policy.js",
    "chunks.js",
    "sampler.js",
    "onnx_meta.js",
    "expert.js",
    "dagger.js",
    "corrections.js",
    "playground.css",
]
VENDOR = {  # what the page loads from web/node_modules: the single-threaded builds only
    "mujoco.js": "@mujoco/mujoco/mujoco.js",
    "mujoco.wasm": "@mujoco/mujoco/mujoco.wasm",
    "ort.wasm.min.mjs": "onnxruntime-web/dist/ort.wasm.min.mjs",
    "ort-wasm-simd-threaded.mjs": "onnxruntime-web/dist/ort-wasm-simd-threaded.mjs",
    "ort-wasm-simd-threaded.wasm": "onnxruntime-web/dist/ort-wasm-simd-threaded.wasm",
}
STATIC_DIR = "_static/playground"
# What pressing "Start" downloads, with a progress bar over their bytes (the policy
# comes on top).
LIVE_FILES = ("mujoco.wasm", "ort-wasm-simd-threaded.wasm")
# Everything Start fetches besides (the engines' loaders; pusht.xml, config.json and the
# policy come on top), counted in the button's size: a teleop page loads no onnxruntime.
START_FILES = {"policy": tuple(VENDOR), "teleop": ("mujoco.js", "mujoco.wasm")}


def start_weight(root: Path, mode: str, config: dict, policy: Path | None) -> dict:
    """{"sent", "raw"}: the bytes Start fetches (the vendor files of START_FILES,
    pusht.xml, config.json and the policy) as a host serving the site's pre-compressed
    copies sends them (precompress.sent_bytes: the `.gz` beside each file it ships one
    for, else the file), and unpacked. Missing vendor files count nothing (the build
    fails on them anyway)."""
    modules = root / WEB / "node_modules"
    files = [modules / VENDOR[name] for name in START_FILES[mode]]
    files = [p for p in files if p.is_file()] + [Path(pusht_env.XML_PATH)]
    files += [policy] if policy is not None else []
    written = json.dumps(config, indent=1).encode()  # as write_assets writes it
    return {
        "sent": precompress.sent_size("config.json", written)
        + sum(precompress.sent_bytes(p) for p in files),
        "raw": len(written) + sum(p.stat().st_size for p in files),
    }


def write_assets(root: Path, outdir: Path, playgrounds) -> list[str]:
    """Write _static/playground/ under OUTDIR for PLAYGROUNDS ({"slug", "config",
    "policy"} each): the page code, the vendor builds, pusht.xml, each config.json and
    policy. Returns the vendor files node_modules lacks (then nothing is written).
    tests/web's teleop page is assembled with it too."""
    modules = root / WEB / "node_modules"
    missing = [rel for rel in VENDOR.values() if not (modules / rel).is_file()]
    if missing:
        return missing
    out = outdir / STATIC_DIR
    (out / "vendor").mkdir(parents=True, exist_ok=True)
    for name in SOURCES:
        shutil.copyfile(root / WEB / "src" / name, out / name)
    for name, rel in VENDOR.items():
        shutil.copyfile(modules / rel, out / "vendor" / name)
    shutil.copyfile(pusht_env.XML_PATH, out / "pusht.xml")  # the very file Python loads
    for info in playgrounds:
        folder = out / info["slug"]
        folder.mkdir(exist_ok=True)
        if info["policy"] is not None:  # a teleop playground runs no policy
            shutil.copyfile(info["policy"], folder / "policy.onnx")
        (folder / "config.json").write_text(
            json.dumps(info["config"], indent=1), encoding="utf-8"
        )
    return []
