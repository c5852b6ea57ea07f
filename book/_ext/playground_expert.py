"""Chapter 1.4's playground (```{playground}``` with ``:mode: dagger``): the scripted
expert rides along the policy in the page, and the reader can take over (HG-DAgger).

The page runs web/src/expert.js, scripted_expert.py's logic in JavaScript; its constants
are not restated there but written here, from scripted_expert.py itself, into the
playground's config.json (``expert``). The reader's corrections download as the file
curriculum/phase1_imitation/ch1.4_dagger/aggregate_corrections.py reads; its schema
(name, version) comes from that script, so the page and the command cannot disagree.
"""

import html
import importlib.util
from pathlib import Path

import numpy as np

from curriculum.common.envs.pusht import scripted_expert

REPO_ROOT = Path(__file__).resolve().parents[2]
AGGREGATE = (
    REPO_ROOT
    / "curriculum"
    / "phase1_imitation"
    / "ch1.4_dagger"
    / "aggregate_corrections.py"
)


def aggregate_module():
    """aggregate_corrections.py as a module (its folder name is no package name)."""
    spec = importlib.util.spec_from_file_location("aggregate_corrections", AGGREGATE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def expert_config() -> dict:
    """Every constant of ScriptedExpert that expert.js needs, read from the module."""
    e = scripted_expert
    levers = {
        str(sign): [
            [list(map(float, point)), list(map(float, way))] for point, way in ls
        ]
        for sign, ls in e._LEVERS.items()
    }
    return {
        "step_reach": float(e.STEP_REACH),
        "pusher_reach": e.PUSHER_REACH,
        "detour_radius": e.DETOUR_RADIUS,
        "rotate_above": e.ROTATE_ABOVE,
        "rotate_near": e.ROTATE_NEAR,
        "rotate_near_above": float(e.ROTATE_NEAR_ABOVE),
        "steer_gain": e.STEER_GAIN,
        "steer_max": e.STEER_MAX,
        "back_up": e.BACK_UP,
        "funnel_enter": e.FUNNEL_ENTER,
        "funnel_leave": e.FUNNEL_LEAVE,
        "push_gain": e.PUSH_GAIN,
        "push_depth_max": e.PUSH_DEPTH_MAX,
        "rotate_depth_per_rad": e.ROTATE_DEPTH_PER_RAD,
        "min_depth": e.MIN_DEPTH,
        "levers": levers,
        # first_touch's samples, exactly numpy's (a repr round-trips a float64)
        "sweep": [float(v) for v in np.asarray(e._SWEEP, dtype=np.float64)],
    }


def dagger_config(model_sha256: str) -> dict:
    """What a dagger page adds to config.json: the expert and the corrections file."""
    aggregate = aggregate_module()
    return {
        "mode": "dagger",
        "expert": expert_config(),
        "corrections": {
            "schema": aggregate.SCHEMA,
            "version": aggregate.VERSION,
            "model_sha256": model_sha256,
        },
    }


LIVE = (
    " The green arrow from the pusher is the policy's action at this state, the purple"
    " one the scripted expert's (it rides along, as in dagger.py, shown every state in"
    " order); the number under the table is how far apart they are. Press T with the"
    " table focused (or A on a gamepad), or hold the pointer on the pusher, to take"
    " over: you drive the pusher, each step is recorded as a correction, and"
    " releasing hands it back. This browser keeps your corrections across reloads"
    " until you discard them."
)


def panel() -> str:
    """The dagger page's legend, disagreement readout and take-over controls."""
    legend = (
        '<p class="z2r-pg-dagger-legend"><span class="z2r-pg-key-policy">&#8594;'
        ' policy</span> <span class="z2r-pg-key-expert">&#8594; expert</span>'
        ' <span class="z2r-pg-key-reader">&#8594; you</span>: each arrow starts where'
        " the pusher was at the last control step and goes as far as that action would"
        " take it in two steps (0.2 s)."
        " T, a gamepad's A button or the pointer held on the pusher takes over; while"
        " you drive, the arrow keys or WASD, the gamepad's left stick or the pointer"
        " steer the pusher, as in the recorder.</p>"
    )
    return (
        f"{legend}\n"
        '<p class="z2r-pg-disagreement" aria-live="off"></p>\n'
        '<div class="z2r-pg-controls"><button type="button" data-action="takeover"'
        ' aria-pressed="false">Take over (T)</button>\n'
        '<button type="button" data-action="corrections" disabled>Download'
        " corrections</button>\n"
        '<button type="button" data-action="clear-corrections" disabled>Discard'
        " corrections</button></div>\n"
        '<p class="z2r-pg-corrections" aria-live="polite">'
        f"{html.escape('No corrections recorded yet.')}</p>"
    )
