"""The playground's poster: an SVG drawn at build time from a real Python rollout of the
policy.

The rollout is PushTEnv driven by the exported ONNX policy in onnxruntime (one thread),
from one of the chapter's evaluation starts. The SVG shows what the live canvas shows
(table, dashed demonstrated region, target outline, T-block, pusher, with the same
labels) plus the paths the block's centre and the pusher took, so a reader with JS off
still sees the policy at work.

A chunk policy (tensor contract v2, playground_contract.py) runs by chunking.py's rule,
as in the page, and the poster draws some of the plans it committed to. A denoiser
(denoiser-v1) samples PLANS plans each time it plans, from the page's own noise stream
(playground_contract.Gaussian, seeded as the page seeds it), and runs the first; the
poster also draws, faint, every plan sampled at the step where they spread the most.
"""

import html

import numpy as np
from playground_contract import (
    DENOISER,
    NOISE_SEED,
    PLANS,
    Chunks,
    Gaussian,
    plan_path,
    policy_contract,
    sample_plans,
)

from curriculum.common.envs.pusht.pusht_env import PUSHER_RADIUS, PushTEnv, t_corners

MM = 1000.0  # SVG user units are millimetres: integers read well and scale cleanly
COLORS = {
    "table": "#f4f3ee",
    "target": "#3c9a48",
    "block": "#d65a4a",
    "pusher": "#3f66d6",
    "region": "#6b6b6b",
    "plan": "#c05800",
}


def rollout(policy_path, seed):
    """Run the ONNX policy from reset seed `seed` until PushTEnv says done.

    Returns the block poses and pusher positions at every control step (start included),
    the actions sent, the last step's info, the policy's contract and, for a chunk
    policy (v2 or a denoiser), its plans as [(step, the path plan_path draws)]; for a
    denoiser, also "samples": {step: [the path of each plan sampled there, the one run
    first]}."""
    import onnxruntime  # imported here: only pages with a playground pay for it

    contract = policy_contract(policy_path)
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = 1
    session = onnxruntime.InferenceSession(
        str(policy_path), options, providers=["CPUExecutionProvider"]
    )

    samples, sampled = {}, []
    if contract["version"] == DENOISER:  # a plan is sampled, PLANS at a time
        noise, k = Gaussian(NOISE_SEED), contract["chunk_size"]

        def velocity(obs, x, t):
            return session.run(["velocity"], {"obs": obs, "x": x, "t": t})[0]

        def policy(obs):
            chunks = sample_plans(velocity, contract, obs, noise.draw((PLANS, k, 2)))
            sampled.append(chunks)
            return chunks[0]

    else:

        def policy(obs):
            return session.run(["action"], {"obs": obs[None, :]})[0][0]

    chunks = Chunks(policy, contract) if contract["version"] != "v1" else None
    env = PushTEnv()
    obs, done, info = env.reset(seed), False, None
    blocks, pushers, actions, plans = [env.block_pose()], [env.pusher_xy()], [], []
    while not done:
        if chunks is None:
            action = policy(obs)
        else:
            action, planned = chunks.act(obs)
            if planned is not None:
                plans.append((len(actions), plan_path(env.pusher_xy(), planned)))
                if sampled:
                    samples[len(actions)] = [
                        plan_path(env.pusher_xy(), c) for c in sampled.pop()
                    ]
        actions.append(action)
        obs, _, done, info = env.step(action)
        blocks.append(env.block_pose())
        pushers.append(env.pusher_xy())
    return {
        "blocks": blocks,
        "pushers": pushers,
        "actions": actions,
        "info": info,
        "steps": len(blocks) - 1,
        "contract": contract,
        "plans": plans,
        "samples": samples,
    }


def expert_rollout(seed):
    """The scripted expert from reset seed `seed` until PushTEnv says done, in
    rollout()'s form: what a teleoperation page's poster shows before the reader drives
    (the expert's command clipped to [-1, 1], as PushTEnv.step clips it)."""
    from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert

    env, expert = PushTEnv(), ScriptedExpert()
    obs, done, info = env.reset(seed), False, None
    blocks, pushers, actions = [env.block_pose()], [env.pusher_xy()], []
    while not done:
        action = np.clip(expert.act(obs), -1.0, 1.0)
        actions.append(action)
        obs, _, done, info = env.step(action)
        blocks.append(env.block_pose())
        pushers.append(env.pusher_xy())
    return {
        "blocks": blocks,
        "pushers": pushers,
        "actions": actions,
        "info": info,
        "steps": len(blocks) - 1,
        "contract": {},
        "plans": [],
    }


def describe_expert(run, seed):
    """One sentence saying what a teleoperation poster shows, from the rollout."""
    info, steps = run["info"], run["steps"]
    outcome = (
        f"it succeeded after {steps} control steps ({steps / PushTEnv.CONTROL_HZ:.1f} s)"
        if info["success"]
        else f"it had not succeeded after {steps} control steps"
    )
    return (
        "The poster is the book's scripted expert in Python (PushTEnv) from record"
        f" start seed {seed}, the first start the recorder offers: {outcome}. The lines"
        " are the paths of the block's centre (red) and of the pusher (blue); live, you"
        " drive the pusher yourself."
    )


def _pt(x, y):
    return f"{x * MM:.1f},{-y * MM:.1f}"  # SVG's y grows downwards


def _polygon(points, **attrs):
    extra = " ".join(f'{k.replace("_", "-")}="{v}"' for k, v in attrs.items())
    return f'<polygon points="{" ".join(_pt(x, y) for x, y in points)}" {extra}/>'


def _polyline(points, **attrs):
    extra = " ".join(f'{k.replace("_", "-")}="{v}"' for k, v in attrs.items())
    return (
        f'<polyline points="{" ".join(_pt(x, y) for x, y in points)}" fill="none"'
        f" {extra}/>"
    )


PHONE_WIDTH_PX = 350  # the poster's width in a 390 px phone's content column
# the smallest label a phone shows: at PHONE_WIDTH_PX the labels are this tall
LABEL_PX = 12


def _label(text, x, y, color, size):
    return (
        f'<text x="{x * MM:.1f}" y="{-y * MM:.1f}" fill="{color}"'
        f' font-size="{size:.0f}" text-anchor="middle" font-family="sans-serif"'
        f' stroke="{COLORS["table"]}" stroke-width="{size / 4:.0f}"'
        f' paint-order="stroke">{html.escape(text)}</text>'
    )


def poster_svg(run, region, table_half, title):
    """The SVG markup for rollout `run` over the demonstrated `region` (list of [x,
    y])."""
    half = table_half * MM
    # viewBox units that scale to LABEL_PX on a phone
    size = 2 * half * LABEL_PX / PHONE_WIDTH_PX
    start, end = run["blocks"][0], run["blocks"][-1]
    target = PushTEnv.TARGET_POSE
    parts = [
        (
            f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{-half:.0f} {-half:.0f}'
            f' {2 * half:.0f} {2 * half:.0f}" role="img"'
            ' aria-labelledby="z2r-poster-title" class="z2r-pg-poster-svg">'
        ),
        f'<title id="z2r-poster-title">{html.escape(title)}</title>',
        (
            f'<rect x="{-half:.0f}" y="{-half:.0f}" width="{2 * half:.0f}"'
            f' height="{2 * half:.0f}" fill="{COLORS["table"]}"/>'
        ),
        _polygon(
            region,
            fill="none",
            stroke=COLORS["region"],
            stroke_width=2,
            stroke_dasharray="10 7",
        ),
    ]
    parts += [
        _polygon(rect.tolist(), fill="none", stroke=COLORS["target"], stroke_width=3)
        for rect in t_corners(*target)
    ]
    parts += [
        _polygon(
            rect.tolist(),
            fill=COLORS["block"],
            fill_opacity=0.25,
            stroke=COLORS["block"],
            stroke_dasharray="6 4",
        )
        for rect in t_corners(*start)
    ]
    spread = widest_samples(run)
    for path in spread[1][1:] if spread else []:  # the plans it did not run, faint
        parts.append(
            _polyline(path, stroke=COLORS["plan"], stroke_width=2, stroke_opacity=0.35)
        )
    for _, path in drawn_plans(run):  # under the paths taken, so those stay readable
        parts.append(
            _polyline(
                path,
                stroke=COLORS["plan"],
                stroke_width=3,
                stroke_opacity=0.85,
                stroke_dasharray="8 5",
            )
        )
        parts += [
            f'<circle cx="{x * MM:.1f}" cy="{-y * MM:.1f}" r="5"'
            f' fill="{COLORS["plan"]}"/>'
            for x, y in path[1:]
        ]
    parts.append(
        _polyline(
            [b[:2] for b in run["blocks"]], stroke=COLORS["block"], stroke_width=2
        )
    )
    parts.append(
        _polyline(
            run["pushers"], stroke=COLORS["pusher"], stroke_width=2, stroke_opacity=0.6
        )
    )
    parts += [_polygon(rect.tolist(), fill=COLORS["block"]) for rect in t_corners(*end)]
    px, py = run["pushers"][-1]
    parts.append(
        f'<circle cx="{px * MM:.1f}" cy="{-py * MM:.1f}" r="{PUSHER_RADIUS * MM:.1f}"'
        f' fill="{COLORS["pusher"]}"/>'
    )
    region_top = max(y for _, y in region)
    parts += [
        _label("target", target[0], target[1] - 0.16, COLORS["target"], size),
        _label("T-block at the start", start[0], start[1] + 0.1, COLORS["block"], size),
        # Below the target the "target" label sits; an end near it is labelled above
        # instead.
        _label(
            "T-block at the end",
            end[0],
            end[1] + 0.12 if np.hypot(*end[:2]) < 0.08 else end[1] - 0.16,
            COLORS["block"],
            size,
        ),
        _label("pusher", px, py + 0.03, COLORS["pusher"], size),
        _label(
            "demonstrated region",
            0.0,
            min(region_top + 0.02, table_half - 0.01),
            COLORS["region"],
            size,
        ),
        "</svg>",
    ]
    return "\n".join(parts)


# more overlapping plans hide the paths taken (a 200-step episode has 50)
POSTER_PLANS = 6


def drawn_plans(run):
    """The plans the poster draws, [(step, path)]: at most POSTER_PLANS of those a chunk
    policy committed to, evenly spaced over the episode (none for a v1 policy); for a
    denoiser, the plan of widest_samples's step among them."""
    if run.get("contract", {}).get("version") not in ("v2", DENOISER):
        return []
    plans = run["plans"]
    if len(plans) <= POSTER_PLANS:
        return plans
    picked = np.unique(np.linspace(0, len(plans) - 1, POSTER_PLANS).round().astype(int))
    spread = widest_samples(run)
    if spread:
        at = [t for t, _ in plans].index(spread[0])
        if at not in picked:  # it takes the place of the nearest even pick
            picked[np.argmin(np.abs(picked - at))] = at
            picked = np.unique(picked)
    return [plans[i] for i in picked]


def widest_samples(run):
    """A denoiser's (step, [path of each plan sampled there]) at the step where the
    plans' ends lie farthest apart; None for any other policy."""
    samples = run.get("samples") or {}
    if not samples:
        return None

    def width(paths):
        ends = np.array([p[-1] for p in paths])
        return float(np.max(np.linalg.norm(ends[:, None] - ends[None, :], axis=-1)))

    step = max(samples, key=lambda t: (width(samples[t]), -t))
    return step, samples[step]


def describe(run, seed):
    """One sentence saying what the poster shows, from the rollout itself."""
    info, steps = run["info"], run["steps"]
    seconds = steps / PushTEnv.CONTROL_HZ
    start = np.hypot(*run["blocks"][0][:2])
    outcome = (
        f"it succeeded after {steps} control steps ({seconds:.1f} s)"
        if info["success"]
        else f"it had not succeeded when the episode ended after {seconds:.0f} s"
    )
    return (
        "The poster is a rollout of this policy in Python (onnxruntime, on PushTEnv)"
        f" from evaluation seed {seed}, with the block's centre {start * 100:.0f} cm"
        f" from the target: {outcome}, {info['pos_err'] * 100:.1f} cm and"
        f" {info['yaw_err']:.2f} rad from the target. The lines are the paths of the"
        " block's centre (red) and of the pusher (blue)." + _plans_sentence(run)
    )


def _plans_sentence(run):
    contract = run.get("contract", {})
    if contract.get("version") == DENOISER:
        return _samples_sentence(run, contract)
    if contract.get("version") != "v2":
        return ""
    k, n, made = contract["chunk_size"], contract["n_action_steps"], len(run["plans"])
    drawn = len(drawn_plans(run))
    which = (
        f"its {made} plans"
        if drawn == made
        else f"{drawn} of its {made} plans, evenly spaced"
    )
    if contract["ensemble"] is None:
        rule = f"it ran {n} of each chunk's {k} actions, then planned again"
    else:
        rule = (
            f"it planned every step and ran the temporal ensemble of the last {k}"
            f" chunks, rate m = {contract['ensemble']:g}"
        )
    return (
        f" The orange dotted lines are {which} ({rule}): where the chunk of {k} actions"
        " would take the pusher from where it stood when it planned, one dot per"
        " control step."
    )


def _samples_sentence(run, contract):
    k, n, made = contract["chunk_size"], contract["n_action_steps"], len(run["plans"])
    step, paths = widest_samples(run)
    drawn = len(drawn_plans(run))
    which = (
        f"its {made} plans"
        if drawn == made
        else f"{drawn} of the {made} plans it ran, evenly spaced"
    )
    return (
        f" Each time it planned, it sampled {len(paths)} plans of {k} actions from"
        f" noise in {contract['steps']} Euler steps, ran {n} actions of the first, then"
        f" planned again. The orange dotted lines are {which}: where the chunk would"
        " take the pusher from where it stood when it planned, one dot per control"
        f" step. The faint lines are the {len(paths) - 1} other plans it sampled at"
        f" step {step}, where the samples spread the most; the page's first episode"
        " draws the same noise."
    )
