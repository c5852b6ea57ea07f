"""Sphinx extension: the ```{playground}``` directive, the chapter's policy live in the
page.

    ```{playground}
    :policy: default/bc_policy.onnx
    :coverage: demo-coverage
    ```

`:policy:` is RUN/FILE, a file the chapter's run keeps (`keep:` in its front matter),
here the ONNX export of the default run, under tensor contract v1 (one action per
observation) or v2 (a chunk of K actions, run as its metadata says, with the plan drawn
ahead of the pusher; see playground_contract.py) or denoiser-v1 (chapter 1.3's one
denoising step: the page samples several plans each time it plans, web/src/sampler.js,
draws them faint and the one it runs bold); `:coverage:` is the run whose
metrics.json holds the demonstrated region
(curriculum/common/envs/pusht/demo_coverage.py): RUN, or SLUG/RUN for another chapter's
(chapter 1.2 shows 1.1's `ch1.1-bc/demo-coverage`). Missing results are a build error.

The page gets the poster (an SVG from a Python rollout of the policy, see
playground_poster.py), which is all a reader with JS off sees, and the live playground
over it once the wasm has loaded (its markup: playground_html.py): web/src/*.js on
@mujoco/mujoco (loading curriculum/common/envs/pusht/pusht.xml) and onnxruntime-web,
from web/node_modules (`npm ci` in web/, which `make book` runs). The build copies
those files, the model, the policy and a config.json (every PushTEnv constant the
JavaScript needs, written from PushTEnv itself) into _static/playground/
(playground_assets.py). Nothing is fetched from another host.

`:mode: teleop` (chapter 0.4) is the reader at the controls and no policy: the page
records teleoperated episodes from import_demos.RECORD_SEEDS and measures the session
as it grows (web/src/recorder.js, session.js); it takes `:coverage:` only, its poster is
the scripted expert from the first record start, and its live part loads MuJoCo alone.
Its session file is the pusht-demos schema's version TELEOP_VERSION, which adds the
sha256 of pusht.xml (in config.json as `record.model_sha256`), the discarded count and
each episode's pause, duration and input device.

For a development build before the reference runs exist,
ZERO2ROBOT_PLAYGROUND_POLICY=PATH points the page at another ONNX file; the page then
says so in a visible note.
"""

import json
import os
import sys
from pathlib import Path

from docutils import nodes
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

REPO_ROOT = Path(__file__).resolve().parents[2]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from curriculum.common.envs.pusht import import_demos, pusht_env  # noqa: E402
from curriculum.common.envs.pusht.pusht_env import PushTEnv  # noqa: E402
from curriculum.common.episode_measures import BLOCK_STILL_M  # noqa: E402
from curriculum.common.evaluation import STALL_FRACTION  # noqa: E402
from tools.chapter import parse_chapter  # noqa: E402
from tools.directives import PLAYGROUND  # noqa: E402
from tools.errors import UserError  # noqa: E402
from tools.provenance import run_folder  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
import directive_env  # noqa: E402
import playground_assets  # noqa: E402
import playground_contract  # noqa: E402
import playground_expert  # noqa: E402
import playground_html  # noqa: E402
import playground_poster  # noqa: E402

logger = logging.getLogger(__name__)
DEV_POLICY_VAR = "ZERO2ROBOT_PLAYGROUND_POLICY"
MODES = ("policy", "teleop", "dagger")  # dagger: playground_expert.py
# The session file a teleop page writes: pusht-demos version 1 plus the fields the
# module docstring names (the importer learns to read them).
TELEOP_VERSION = 2


def env_config(model=None) -> dict:
    """Every number of the task the JavaScript needs, read from PushTEnv and the
    model."""
    env = PushTEnv() if model is None else None
    model = env.model if model is None else model
    return {
        "control_hz": PushTEnv.CONTROL_HZ,
        "max_speed": PushTEnv.MAX_SPEED,
        "max_steps": PushTEnv.MAX_STEPS,
        "pos_tol": PushTEnv.POS_TOL,
        "yaw_tol": PushTEnv.YAW_TOL,
        "target_pose": list(PushTEnv.TARGET_POSE),
        "obs_layout": list(PushTEnv.OBS_LAYOUT),
        "t_rects": [list(rect) for rect in pusht_env.T_RECTS],
        "t_area": pusht_env.T_AREA,
        "pusher_radius": pusht_env.PUSHER_RADIUS,
        "table_half": float(model.geom("table").size[0]),
        "view_half": view_half(model),
        "drag_half": round(pusher_reach(model), 4),
        "act_layout": list(PushTEnv.ACT_LAYOUT),
    }


COAST_M = 0.02  # pusht.xml: the block coasts a centimetre or two after the last push


def view_half(model) -> float:
    """Half the side of the square the page draws as the table: everywhere the physics
    can put the block's centre. The block has no joint limits; only the pusher moves it,
    and the pusher's centre stays within its joint range, so the block's centre stays
    within that range plus the pusher's radius, the T's reach from its centre and its
    coast (the table geom is only drawn; nothing collides with it). The page clamps a
    drag to the pusher's reach, so the policy can always get behind the block."""
    pusher = max(abs(float(v)) for v in model.joint("pusher_x").range)
    return round(pusher + pusht_env.PUSHER_RADIUS + pusht_env.T_REACH + COAST_M, 4)


def pusher_reach(model) -> float:
    """How far from the centre the pusher's edge can go: where a drag may put the
    block's centre."""
    return (
        float(max(abs(float(v)) for v in model.joint("pusher_x").range))
        + pusht_env.PUSHER_RADIUS
    )


def start_pose(env: PushTEnv, seed: int) -> list[float]:
    """The start PushTEnv.reset(seed) draws, as [block x, y, yaw, pusher x, y] (seeding
    stays in Python)."""
    env.reset(seed)
    return [*env.block_pose(), *env.pusher_xy()]


def _read_json(path: Path, rel: str):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        raise UserError(
            rel, None, f"cannot read it ({error}); fix: make results"
        ) from None


class Playground(SphinxDirective):
    has_content = False
    option_spec = PLAYGROUND

    def run(self):
        try:
            return self._run()
        except UserError as error:
            directive_env.build_error(self.env, str(error), self.lineno)
            return []

    def _run(self):
        env = self.env
        root = directive_env.root(env)
        chapter = parse_chapter(Path(env.doc2path(env.docname)), root)
        shown = render(
            root,
            chapter,
            self.options,
            self.lineno,
            os.environ.get(DEV_POLICY_VAR),
        )
        for path in shown["inputs"]:
            env.note_dependency(str(path))
        store = env.__dict__.setdefault("z2r_playgrounds", {})
        store[env.docname] = {
            "slug": chapter.slug,
            "config": shown["config"],
            "policy": str(shown["policy"]) if shown["policy"] else None,
        }
        return [nodes.raw("", shown["html"], format="html")]


def render(
    root: Path, chapter, options: dict, lineno: int, dev_policy: str | None = None
) -> dict:
    """What the page shows and the site serves for one playground: {"html", "config"
    (config.json), "policy" (the ONNX file copied to policy.onnx), "inputs" (files it is
    made from), "poster" (the poster's rollout: its evaluation seed, start, steps,
    success and the actions it sent)}. The directive and `check --html` both call it,
    so the check compares with what a build makes now.
    """
    if not chapter.slug:
        raise UserError(
            chapter.rel, lineno, "playground: the chapter declares no zero2robot.slug"
        )
    mode = options.get("mode", "policy")
    if mode not in MODES:
        raise UserError(
            chapter.rel,
            lineno,
            f"playground: :mode: {mode!r} is not one of {', '.join(MODES)}",
        )
    if mode == "teleop":
        return render_teleop(root, chapter, options, lineno)
    policy_ref = options.get("policy", "")
    if policy_ref.count("/") != 1:
        raise UserError(
            chapter.rel,
            lineno,
            f"playground: :policy: {policy_ref!r} must be RUN/FILE, e.g."
            " default/bc_policy.onnx",
        )
    run, policy_file = policy_ref.split("/")
    coverage_run = options.get("coverage", "")
    # RUN, or SLUG/RUN for another chapter's run: the demos are the book's, not one
    # chapter's
    coverage_slug, _, coverage_name = coverage_run.rpartition("/")
    metrics_rel = f"{run_folder(chapter.slug, run)}/metrics.json"
    coverage_rel = (
        f"{run_folder(coverage_slug or chapter.slug, coverage_name)}/metrics.json"
    )
    for rel in (metrics_rel, coverage_rel):
        if not (root / rel).is_file():
            raise UserError(
                chapter.rel,
                lineno,
                f"playground: {rel} does not exist (fix: make results)",
            )
    policy_rel = f"{run_folder(chapter.slug, run)}/{policy_file}"
    policy = Path(dev_policy).resolve() if dev_policy else root / policy_rel
    if not policy.is_file():
        raise UserError(
            chapter.rel,
            lineno,
            f"playground: {dev_policy or policy_rel} does not exist "
            f"(fix: make results; the {run} run keeps it with `keep: [{policy_file}]`)",
        )
    metrics = _read_json(root / metrics_rel, metrics_rel)
    region = _read_json(root / coverage_rel, coverage_rel).get("polygon")
    if not (isinstance(region, list) and len(region) >= 3):
        raise UserError(
            coverage_rel,
            None,
            "has no `polygon` of at least 3 points; fix: make results",
        )
    contract = check_layout(policy, dev_policy or policy_rel)
    inputs = [
        policy,
        root / metrics_rel,
        root / coverage_rel,
        Path(pusht_env.XML_PATH),
        Path(pusht_env.__file__),
        Path(playground_poster.__file__),
        Path(playground_contract.__file__),
    ]
    if mode == "dagger":
        inputs += [
            Path(playground_expert.__file__),
            Path(playground_expert.scripted_expert.__file__),
            playground_expert.AGGREGATE,
        ]

    sim = PushTEnv()
    config_env = env_config(sim.model)
    episodes = metrics.get("episodes") or []
    starts = [
        {
            "seed": e["seed"],
            "start": start_pose(sim, e["seed"]),
            "python_success": bool(e["success"]),
        }
        for e in episodes
    ]
    if not starts:
        raise UserError(
            metrics_rel,
            None,
            "has no `episodes` (the evaluation starts); fix: make results",
        )
    # The poster's start: the one farthest from the target that the chapter's run
    # solved.
    solved = [e for e in episodes if e["success"]] or episodes
    poster_seed = max(solved, key=lambda e: e["start_distance"])["seed"]
    rollout = playground_poster.rollout(policy, poster_seed)
    caption = playground_poster.describe(rollout, poster_seed)
    svg = playground_poster.poster_svg(
        rollout, region, config_env["view_half"], caption
    )
    config = {
        "env": config_env,
        "model": "../pusht.xml",
        "policy": "policy.onnx",
        "coverage": {"polygon": region, "run": coverage_run},
        "starts": starts,
        "first_start": [s["seed"] for s in starts].index(poster_seed),
        "run": {"name": run, "success_rate": metrics.get("success_rate")},
        # a denoiser's plans: how many each time it plans, and the noise stream's seed
        "sampler": {
            "plans": playground_contract.PLANS,
            "seed": playground_contract.NOISE_SEED,
        },
        "record": {
            "schema": import_demos.SCHEMA,
            "version": import_demos.VERSION,
            "starts": [
                {"seed": seed, "start": start_pose(sim, seed)}
                for seed in import_demos.RECORD_SEEDS
            ],
        },
    }
    if mode == "dagger":  # the reader's corrections: from starts no evaluation plays
        config |= playground_expert.dagger_config(import_demos.model_sha256())
        config["starts"] = [
            {"seed": seed, "start": start_pose(sim, seed), "python_success": None}
            for seed in import_demos.RECORD_SEEDS
        ]
        config["first_start"] = 0
    modules = root / playground_assets.WEB / "node_modules"
    live_bytes = policy.stat().st_size + sum(
        (modules / playground_assets.VENDOR[name]).stat().st_size
        for name in playground_assets.LIVE_FILES
        if (modules / playground_assets.VENDOR[name]).is_file()
    )
    weight = playground_assets.start_weight(root, "policy", config, policy)
    starter = playground_html.start_button(live_bytes, weight, "live playground")
    page = playground_html.policy_html(
        root,
        chapter.slug,
        run,
        metrics,
        caption,
        svg,
        dev_policy,
        live_bytes,
        contract,
        starter,
        mode,
    )
    poster = {
        "seed": poster_seed,
        "start": start_pose(sim, poster_seed),
        "steps": rollout["steps"],
        "success": bool(rollout["info"]["success"]),
        "actions": [[float(a) for a in action] for action in rollout["actions"]],
    }
    return {
        "html": page,
        "config": config,
        "policy": policy,
        "inputs": inputs,
        "poster": poster,
    }


def _coverage(root, chapter, options, lineno) -> tuple[str, list, str]:
    """The `:coverage:` run's (RUN or SLUG/RUN) metrics.json and its polygon."""
    coverage_run = options.get("coverage", "")
    coverage_slug, _, coverage_name = coverage_run.rpartition("/")
    rel = f"{run_folder(coverage_slug or chapter.slug, coverage_name)}/metrics.json"
    if not coverage_name or not (root / rel).is_file():
        raise UserError(
            chapter.rel, lineno, f"playground: {rel} does not exist (fix: make results)"
        )
    region = _read_json(root / rel, rel).get("polygon")
    if not (isinstance(region, list) and len(region) >= 3):
        raise UserError(
            rel, None, "has no `polygon` of at least 3 points; fix: make results"
        )
    return coverage_run, region, rel


def render_teleop(root: Path, chapter, options: dict, lineno: int) -> dict:
    """render() for `:mode: teleop`: the reader drives, no policy runs."""
    if options.get("policy"):
        raise UserError(
            chapter.rel,
            lineno,
            "playground: :mode: teleop runs no policy; drop :policy:",
        )
    coverage_run, region, coverage_rel = _coverage(root, chapter, options, lineno)
    sim = PushTEnv()
    config_env = env_config(sim.model)
    seed = import_demos.RECORD_SEEDS[0]
    rollout = playground_poster.expert_rollout(seed)
    caption = playground_poster.describe_expert(rollout, seed)
    svg = playground_poster.poster_svg(
        rollout, region, config_env["view_half"], caption
    )
    config = {
        "mode": "teleop",
        "env": config_env,
        "model": "../pusht.xml",
        "coverage": {"polygon": region, "run": coverage_run},
        # evaluation.stalled and episode_measures.hesitation, which the page computes
        "measures": {"stall_fraction": STALL_FRACTION, "block_still_m": BLOCK_STILL_M},
        "record": {
            "schema": import_demos.SCHEMA,
            "version": TELEOP_VERSION,
            "model_sha256": import_demos.model_sha256(),
            "starts": [
                {"seed": s, "start": start_pose(sim, s)}
                for s in import_demos.RECORD_SEEDS
            ],
        },
    }
    modules = root / playground_assets.WEB / "node_modules"
    wasm = modules / playground_assets.VENDOR["mujoco.wasm"]
    live_bytes = wasm.stat().st_size if wasm.is_file() else 0
    inputs = [
        root / coverage_rel,
        Path(pusht_env.XML_PATH),
        Path(pusht_env.__file__),
        Path(playground_poster.__file__),
    ]
    weight = playground_assets.start_weight(root, "teleop", config, None)
    starter = playground_html.start_button(live_bytes, weight, "recorder")
    page = playground_html.teleop_html(
        chapter.slug, caption, svg, live_bytes, starter, config_env
    )
    return {"html": page, "config": config, "policy": None, "inputs": inputs}


def check_layout(policy: Path, rel: str) -> dict:
    """The ONNX file says which tensor contract (v1, v2 with its chunk metadata, or
    denoiser-v1 with its sampling metadata) and which observation layout it was
    exported for: PushTEnv's. Returns the contract; one line naming the file and what
    is wrong otherwise."""
    try:
        return playground_contract.policy_contract(policy)
    except ValueError as error:
        raise UserError(rel, None, f"{error}; re-export it") from None
    except Exception as error:  # noqa: BLE001 (onnx's parse errors have no common base)
        raise UserError(rel, None, f"is not a readable ONNX file ({error})") from None


def _purge(app, env, docname):
    env.__dict__.get("z2r_playgrounds", {}).pop(docname, None)


def _merge(app, env, docnames, other):
    env.__dict__.setdefault("z2r_playgrounds", {}).update(
        other.__dict__.get("z2r_playgrounds", {})
    )


def _page_context(app, pagename, templatename, context, doctree):
    if pagename in app.env.__dict__.get("z2r_playgrounds", {}):
        app.add_js_file("playground/playground.js", type="module")
        app.add_css_file("playground/playground.css")


def _copy_assets(app, exception):
    """Copy the page's code, the wasm builds, the model, each policy and its config into
    the site."""
    if exception is not None or app.builder.format != "html":
        return
    playgrounds = app.env.__dict__.get("z2r_playgrounds", {})
    if not playgrounds:
        return
    web = playground_assets.WEB
    missing = playground_assets.write_assets(
        directive_env.root(app.env), Path(app.outdir), playgrounds.values()
    )
    if missing:
        logger.error(
            f"{web}/node_modules lacks {', '.join(missing)}; fix: `make book` (it runs"
            f" npm ci in {web}/), or `cd {web} && npm ci`"
        )
        app.statuscode = 1


def setup(app):
    app.add_directive("playground", Playground)
    app.connect("env-purge-doc", _purge)
    app.connect("env-merge-info", _merge)
    app.connect("html-page-context", _page_context)
    app.connect("build-finished", _copy_assets)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
