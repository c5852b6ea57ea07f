"""The scripted expert with a second strategy: which way it circles the block.

`ScriptedExpert`'s approach orbits a detour circle around the block whenever the
straight path to the funnel entry would cut through it, and it orbits counter-clockwise
everywhere except just past the entry (scripted_expert.py says why: one sense everywhere
keeps the action a function of the observation). `TwoModeExpert` keeps that rule in one
of two mirrored senses, fixed for a whole episode:

- mode 0, ``"ccw"``: exactly `ScriptedExpert` (the same action on every observation);
- mode 1, ``"cw"``: the mirror rule, clockwise everywhere except just past the entry.

Everything else (the contact, the push, the phase) is the base expert's. A demo set that
mixes the two modes disagrees with itself: from the same observation on the far side of
the block, one demonstrator goes left around it and the other right, and the mean of the
two is to go neither way. Chapter 1.3 trains on such a set (gen_two_mode_demos.py).

The mode of each episode is a seeded draw (`draw_modes`), never a function of the start,
so the two modes share the same distribution of starts.
"""

import numpy as np

from .scripted_expert import (
    BACK_UP,
    DETOUR_RADIUS,
    PUSHER_REACH,
    STEP_REACH,
    ScriptedExpert,
    _arc_on_table,
    _segment_cuts_circle,
)

MODES = ("ccw", "cw")  # mode index -> name; 0 is the base expert's own sense


def draw_modes(episodes: int, seed: int) -> np.ndarray:
    """int[episodes]: each episode's mode (0 or 1), half and half in expectation, from a
    Generator of its own seeded by `seed` (so the starts' seeds are not touched)."""
    return np.random.default_rng([seed, 13]).integers(0, len(MODES), size=episodes)


class TwoModeExpert(ScriptedExpert):
    """act(obs) -> action in [-1, 1]^2, orbiting in the sense of ``self.mode``.

    ``mode`` (0 or 1, see MODES) is set by the caller before an episode and kept by
    `reset`, which, as the base expert's, only clears the phase.
    """

    def __init__(self, mode: int = 0):
        if mode not in range(len(MODES)):
            raise ValueError(
                f"mode must be 0 ({MODES[0]}) or 1 ({MODES[1]}), got {mode}"
            )
        self.mode = mode
        super().__init__()

    def _approach_waypoint(self, pusher, block, contact, direction):
        if self.mode == 0:
            return ScriptedExpert._approach_waypoint(pusher, block, contact, direction)
        return _mirrored_waypoint(pusher, block, contact, direction)


def _mirrored_waypoint(pusher, block, contact, direction):
    """ScriptedExpert._approach_waypoint with the two senses of rotation swapped."""
    rel = contact - block
    lateral = np.dot(rel, [-direction[1], direction[0]])
    along = np.dot(rel, direction)
    back = -np.sqrt(max(DETOUR_RADIUS**2 - lateral**2, 0.0))
    funnel_entry = contact + (back - along) * direction
    pusher_rel, entry_rel = pusher - block, funnel_entry - block
    if not _segment_cuts_circle(pusher_rel, entry_rel, DETOUR_RADIUS - 0.002):
        return funnel_entry
    angle_now = np.arctan2(pusher_rel[1], pusher_rel[0])
    counter_clockwise = (np.arctan2(entry_rel[1], entry_rel[0]) - angle_now) % (
        2 * np.pi
    )
    clockwise = counter_clockwise - 2 * np.pi
    # The mirror of the base rule: clockwise everywhere except just short of the entry
    # the other way, where a short counter-clockwise step backs up instead.
    ways = (
        [counter_clockwise, clockwise]
        if counter_clockwise < BACK_UP
        else [clockwise, counter_clockwise]
    )
    open_ways = [way for way in ways if _arc_on_table(block, angle_now, way)]
    sweep = (open_ways or ways)[0]
    next_angle = angle_now + np.sign(sweep) * min(
        abs(sweep), STEP_REACH / DETOUR_RADIUS
    )
    waypoint = block + DETOUR_RADIUS * np.array(
        [np.cos(next_angle), np.sin(next_angle)]
    )
    return np.clip(waypoint, -PUSHER_REACH, PUSHER_REACH)
