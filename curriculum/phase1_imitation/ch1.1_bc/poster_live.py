"""Measure how far each playground's live run is from its poster: the same exported ONNX
policy from the same start, in Python (the poster: native MuJoCo, onnxruntime) and in
headless Chromium (the page: MuJoCo compiled to wasm, onnxruntime-web).

    python curriculum/phase1_imitation/ch1.1_bc/poster_live.py --out OUT

It builds nothing: each chapter page whose playground runs a policy is assembled in a
temporary folder by the book's own extension (book/_ext/playground.py's `render`, which
rolls the poster out, and `write_assets`), served on 127.0.0.1 and opened in Debian's
chromium through web/'s playwright-core (web/bench/poster_live.mjs). There the page's
own code plays the poster's start twice, and each of the first `--starts` held-out
starts (the poster's own aside) once; Python plays the same starts as a poster does
(playground_poster.rollout).

For the poster's start it also says where the two first part: the first step whose
action differs, whether the observations that step were still identical (then the
policy's arithmetic differs first) or not (then the physics did), and two open-loop
checks on Python's own trajectory: the page's controller fed Python's observations in
order (the policy on the same observations), and the page's PushT stepped from each of
Python's MuJoCo states with Python's action (the physics on the same action).

Writes OUT/metrics.json: per page (`pages.SLUG`) the poster's and the live run's steps
and outcome, the divergence figures, and each start's steps and outcome in both; and
over all pages the starts that ended alike. A missing chromium, node or
web/node_modules is one line and a non-zero exit.
"""

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from curriculum.common.browser import missing, run_browser, serve

REPO = Path(__file__).resolve().parents[3]
SCRIPT = REPO / "web" / "bench" / "poster_live.mjs"
WEB_PACKAGES = ("@mujoco/mujoco", "onnxruntime-web")
APART_M = 1e-3  # the live run's positions "part" from the poster's once 1 mm away


def problem() -> str | None:
    """Why the measurement cannot run, in one line, or None."""
    lacking = missing(REPO)
    if lacking:
        return lacking
    return None


def extension():
    """book/_ext/playground.py, playground_assets.py and playground_poster.py, as the
    book loads them."""
    folder = str(REPO / "book" / "_ext")
    if folder not in sys.path:
        sys.path.insert(0, folder)
    import playground  # noqa: PLC0415 (Sphinx's extension: only this script needs it)
    import playground_assets  # noqa: PLC0415
    import playground_poster  # noqa: PLC0415

    return playground, playground_assets, playground_poster


def policy_pages() -> list:
    """(chapter, the playground block's options, its line) for each chapter page whose
    playground runs a policy (a teleop page's poster is the scripted expert, and no
    policy runs live), in slug order."""
    from tools import directives  # noqa: PLC0415
    from tools.chapter import parse_chapter  # noqa: PLC0415

    found = []
    for source in sorted((REPO / "chapters").rglob("*.md")):
        chapter = parse_chapter(source, REPO)
        for block, parsed, _ in directives.walk("".join(chapter.lines), chapter.rel):
            if block.name == "playground" and parsed.options.get("policy"):
                found.append((chapter, dict(parsed.options), block.line))
    return sorted(found, key=lambda item: item[0].slug)


def assemble(site: Path, chapter, options: dict, line: int) -> tuple[str, dict]:
    """The chapter's playground as the site serves it, under SITE at the built page's
    path (the extension's HTML in a bare page; its page code, engines, model, policy
    and config.json): (the page's path under SITE, what `render` returned)."""
    playground, playground_assets, _ = extension()
    shown = playground.render(REPO, chapter, options, line)
    info = {"slug": chapter.slug, "config": shown["config"], "policy": shown["policy"]}
    missing = playground_assets.write_assets(REPO, site, [info])
    if missing:
        raise RuntimeError(f"web/node_modules lacks {', '.join(missing)} (npm ci)")
    rel = Path(chapter.rel).with_suffix(".html").as_posix()
    static = "../../_static/playground"
    (site / rel).parent.mkdir(parents=True, exist_ok=True)
    (site / rel).write_text(
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>{chapter.slug}</title>"
        f"<link rel='stylesheet' href='{static}/playground.css'>"
        f"<script type='module' src='{static}/playground.js'></script></head>"
        f"<body><main>{shown['html']}</main></body></html>",
        encoding="utf-8",
    )
    return rel, shown


def python_trace(poster: dict) -> dict:
    """The poster's episode replayed action by action in PushTEnv (deterministic, so
    the very trajectory the poster drew): the observation before each step, the
    actions, and MuJoCo's integration state at the start and after each step."""
    import mujoco  # noqa: PLC0415

    from curriculum.common.envs.pusht.pusht_env import PushTEnv  # noqa: PLC0415

    env, spec = PushTEnv(), mujoco.mjtState.mjSTATE_INTEGRATION

    def state():
        out = np.empty(mujoco.mj_stateSize(env.model, spec))
        mujoco.mj_getState(env.model, env.data, out, spec)
        return out.tolist()

    obs, observations, states = env.reset(poster["seed"]), [], [state()]
    for action in poster["actions"]:
        observations.append(obs.tolist())
        obs, _, done, info = env.step(np.asarray(action))
        states.append(state())
    if not done or info["success"] != poster["success"]:
        raise RuntimeError(
            f"seed {poster['seed']}: the poster's replay ended otherwise"
        )
    contact = []  # whether the pusher touches the block in any substep of each step
    for state_before, action in zip(states, poster["actions"], strict=False):
        mujoco.mj_setState(env.model, env.data, np.asarray(state_before), spec)
        env.data.ctrl[:] = np.clip(np.asarray(action), -1.0, 1.0) * env.MAX_SPEED
        touched = False
        for _ in range(env.substeps):
            mujoco.mj_step(env.model, env.data)
            touched |= env.data.ncon > 0
        contact.append(bool(touched))
    return {
        "seed": poster["seed"],
        "start": poster["start"],
        "obs": observations,
        "actions": poster["actions"],
        "states": states,
        "contact": contact,
    }


def held_out_starts(run_metrics: Path, count: int, env) -> list[dict]:
    """The first COUNT of the run's evaluation starts: {seed, start}."""
    from curriculum.common.evaluation import held_out_seeds  # noqa: PLC0415

    playground, _, _ = extension()
    seeds = held_out_seeds(count) if count else []
    graded = {e["seed"] for e in json.loads(run_metrics.read_text())["episodes"]}
    if not set(seeds) <= graded:
        raise RuntimeError(f"{run_metrics} does not grade every held-out start asked")
    return [{"seed": s, "start": playground.start_pose(env, s)} for s in seeds]


def first(flags) -> int | None:
    """The index of the first true entry, or None."""
    hits = np.flatnonzero(flags)
    return int(hits[0]) if len(hits) else None


def divergence(trace: dict, live: dict, policy_on_python, physics_on_python) -> dict:
    """Where the live run first parts from the poster's, and the two open-loop gaps."""
    n = min(len(trace["actions"]), len(live["actions"]))
    obs_py, obs_js = np.float32(trace["obs"][:n]), np.float32(live["obs"][:n])
    act_py, act_js = np.float32(trace["actions"][:n]), np.float32(live["actions"][:n])
    s_py, s_js = np.asarray(trace["states"]), np.asarray(live["states"])
    nq = 5  # the state is time, then qpos (pusher x, y; block x, y, yaw), then qvel...
    m = min(len(s_py), len(s_js))
    apart = np.abs(s_py[:m, 1 : 1 + nq] - s_js[:m, 1 : 1 + nq]).max(axis=1)
    action_step = first(np.any(act_py != act_js, axis=1))
    apart_step = first(apart > APART_M)
    contact_step = first(trace["contact"])
    policy_gap = np.abs(np.float32(policy_on_python) - np.float32(trace["actions"]))
    policy_gap = policy_gap.max(axis=1)
    physics = np.abs(np.asarray(physics_on_python) - s_py[1:])
    return {
        "first_action_gap_step": action_step,
        "first_action_gap": (
            None
            if action_step is None
            else float(np.abs(act_py[action_step] - act_js[action_step]).max())
        ),
        # identical observations where the actions first differ: the policy parted first
        "policy_parts_first": bool(
            action_step is not None
            and np.array_equal(obs_py[action_step], obs_js[action_step])
            and np.array_equal(s_py[action_step], s_js[action_step])
        ),
        "first_state_gap_step": first(np.any(s_py[:m] != s_js[:m], axis=1)),
        # after how many steps the positions are first over 1 mm apart, how far apart
        # they were until then and then; and the step (counted from 1) in which the
        # poster's pusher first touches the block
        "apart_1mm_step": apart_step,
        "gap_before_apart_m": (
            None if apart_step is None else float(apart[:apart_step].max())
        ),
        "gap_at_apart_m": None if apart_step is None else float(apart[apart_step]),
        "first_contact_step": None if contact_step is None else contact_step + 1,
        "max_position_gap_m": float(apart.max()),
        "policy_on_python_obs": {
            "steps": int(len(policy_gap)),
            "steps_differing": int((policy_gap > 0).sum()),
            "max_gap": float(policy_gap.max()),
            "median_gap": float(np.median(policy_gap)),
        },
        "physics_on_python_states": {
            "steps": int(len(physics)),
            "steps_bit_identical": int((physics.max(axis=1) == 0).sum()),
            "max_position_gap_m": float(physics[:, 1 : 1 + nq].max()),
            "max_state_gap": float(physics.max()),
        },
    }


def summarize(pages: list, report: dict) -> dict:
    """metrics.json from Python's rollouts (PAGES) and the browser's REPORT."""
    keys = (
        "starts",
        "same_steps",
        "same_outcome",
        "python_successes",
        "live_successes",
    )
    out, totals = {}, dict.fromkeys(keys, 0)
    for page, js in zip(pages, report["pages"], strict=True):
        if js["consoleErrors"]:
            raise RuntimeError(f"{page['slug']}: the page logged {js['consoleErrors']}")
        poster, live, again = page["poster"], js["live"][0], js["live"][1]
        starts = [
            {
                "seed": py["seed"],
                "python_steps": py["steps"],
                "python_success": py["success"],
                "live_steps": live_run["steps"],
                "live_success": live_run["success"],
            }
            for py, live_run in zip(
                [poster, *page["python_starts"]], [live, *js["starts"]], strict=True
            )
        ]
        same_steps = sum(s["python_steps"] == s["live_steps"] for s in starts)
        same_outcome = sum(s["python_success"] == s["live_success"] for s in starts)
        gaps = [abs(s["python_steps"] - s["live_steps"]) for s in starts]
        out[page["slug"]] = {
            "policy": page["policy"],
            "contract": page["contract"],
            "poster_seed": poster["seed"],
            "poster_steps": poster["steps"],
            "poster_success": poster["success"],
            "live_steps": live["steps"],
            "live_success": live["success"],
            "live_repeat_steps": again["steps"],
            "live_repeats_agree": live["actions"] == again["actions"],
            "poster_step_gap": abs(poster["steps"] - live["steps"]),
            **divergence(
                page["trace"], live, js["policyOnPython"], js["physicsOnPython"]
            ),
            "starts": len(starts),
            "same_steps": same_steps,
            "same_outcome": same_outcome,
            "outcome_differs": len(starts) - same_outcome,
            "python_successes": sum(s["python_success"] for s in starts),
            "live_successes": sum(s["live_success"] for s in starts),
            "max_step_gap": max(gaps),
            "mean_step_gap": round(float(np.mean(gaps)), 3),
            "episodes_compared": starts,
        }
        for key in totals:
            totals[key] += out[page["slug"]][key]
    totals["outcome_differs"] = totals["starts"] - totals["same_outcome"]
    totals["same_steps_share"] = round(totals["same_steps"] / totals["starts"], 6)
    return {"browser": report["browser"], **totals, "pages": out}


def web_versions() -> dict:
    modules = REPO / "web" / "node_modules"
    return {
        name: json.loads((modules / name / "package.json").read_text())["version"]
        for name in WEB_PACKAGES
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--out", type=Path, required=True, help="writes OUT/metrics.json"
    )
    parser.add_argument(
        "--starts",
        type=int,
        default=50,
        help="the first N held-out starts, played on each page besides the poster's",
    )
    args = parser.parse_args(argv)
    found = problem()
    if found:
        print(f"poster_live: error: {found}", file=sys.stderr)
        return 2
    from curriculum.common.envs.pusht.pusht_env import PushTEnv  # noqa: PLC0415
    from tools.provenance import run_folder  # noqa: PLC0415

    _, _, playground_poster = extension()
    env, pages = PushTEnv(), []
    with tempfile.TemporaryDirectory(prefix="poster-live-") as tmp:
        site = Path(tmp)
        for chapter, options, line in policy_pages():
            rel, shown = assemble(site, chapter, options, line)
            poster = shown["poster"]
            run, _ = options["policy"].split("/")
            run_metrics = REPO / run_folder(chapter.slug, run) / "metrics.json"
            starts = [
                s
                for s in held_out_starts(run_metrics, args.starts, env)
                if s["seed"] != poster["seed"]
            ]
            python_starts = []
            for s in starts:
                rollout = playground_poster.rollout(shown["policy"], s["seed"])
                python_starts.append(
                    {
                        "seed": s["seed"],
                        "steps": rollout["steps"],
                        "success": bool(rollout["info"]["success"]),
                    }
                )
            pages.append(
                {
                    "slug": chapter.slug,
                    "url": rel,
                    "policy": Path(shown["policy"]).relative_to(REPO).as_posix(),
                    "contract": shown["config"].get("mode", "policy")
                    + "/"
                    + playground_poster.policy_contract(shown["policy"])["version"],
                    "poster": poster,
                    "trace": python_trace(poster),
                    "starts": starts,
                    "python_starts": python_starts,
                }
            )
        server, base = serve(site)
        try:
            payload = {
                "pages": [
                    {
                        "slug": p["slug"],
                        "url": f"{base}/{p['url']}",
                        "poster": p["trace"],
                        "starts": p["starts"],
                    }
                    for p in pages
                ]
            }
            (site / "input.json").write_text(json.dumps(payload), encoding="utf-8")
            stdout, stderr, code = run_browser(
                ["node", str(SCRIPT), str(site / "input.json")],
                timeout=300 + 20 * len(pages) * (args.starts + 2),
                cwd=REPO,
            )
        finally:
            server.shutdown()
    try:
        report = json.loads(stdout)
    except json.JSONDecodeError:
        report = {"error": (stderr.strip().splitlines() or ["no report"])[-1]}
    if code != 0 or report.get("error"):
        print(
            f"poster_live: error: the page run failed: {report.get('error')}",
            file=sys.stderr,
        )
        return 1
    metrics = {
        **summarize(pages, report),
        "held_out_starts": args.starts,
        "web_packages": web_versions(),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "metrics.json").write_text(
        json.dumps(metrics, indent=2, sort_keys=True) + "\n", encoding="utf-8"
    )
    brief = {
        slug: {
            k: page[k] for k in ("poster_steps", "live_steps", "same_outcome", "starts")
        }
        for slug, page in metrics["pages"].items()
    }
    print(json.dumps(brief))
    return 0


if __name__ == "__main__":
    sys.exit(main())
