"""A scripted PushT expert that sees only the observation.

Two phases, and the phase is the only memory it keeps:

- approach: drive the pusher to the funnel entry, where the push line leaves a detour
  circle (radius ``DETOUR_RADIUS``) around the block, orbiting that circle
  counter-clockwise whenever the straight path would cut through it;
- push: move along the push line into the block, by an amount that shrinks as the block
  nears its goal.

Everything else is recomputed from the observation every step, so the action is (almost)
a function of the observation: the phase itself is what the geometry says (push when the
pusher sits in the funnel behind the contact), with a little hysteresis so it does not
chatter on the funnel's edge. That keeps the demonstrations learnable by a memoryless
policy.

The contact is chosen in the block's body frame:

- translate (yaw error small): push through the centre of mass toward the target,
  shifted sideways by a steering offset proportional to the yaw error, so the push also
  turns the T;
- rotate (yaw error large, or still too large once the block is near the target): push a
  lever point (a bar tip or the stem's end) at right angles, picking the one whose push
  also moves the block most toward the target.
"""

import numpy as np

from .pusht_env import PUSHER_RADIUS, T_RECTS, PushTEnv, wrap_angle

DT = 1.0 / PushTEnv.CONTROL_HZ
# how far the pusher gets in one step at |action| = 1
STEP_REACH = PushTEnv.MAX_SPEED * DT

PUSHER_REACH = 0.335  # m: the pusher's joints stop its centre at +-0.34
# m, circle around the block the approach never enters: T reach 0.1345 + pusher 0.015 +
# 7.5 mm
DETOUR_RADIUS = 0.157
# rad of yaw error: above this, rotate at a lever point instead of steering
ROTATE_ABOVE = 0.55
# m: once the block is this close, fix the remaining yaw by rotating ...
ROTATE_NEAR = 0.035
ROTATE_NEAR_ABOVE = 0.75 * PushTEnv.YAW_TOL  # ... if it is more than this (rad)
STEER_GAIN = 0.05  # m of sideways contact offset per rad of yaw error
STEER_MAX = 0.04  # m
BACK_UP = 0.5  # rad: this far past the funnel entry, back up instead of going round
FUNNEL_ENTER = 0.008  # m off the push line: switch approach -> push
FUNNEL_LEAVE = 0.02  # m off the push line: push -> approach
PUSH_GAIN = 1.0  # push depth per m of remaining distance
PUSH_DEPTH_MAX = 0.04  # m
ROTATE_DEPTH_PER_RAD = 0.06  # m of push per rad of remaining yaw error
MIN_DEPTH = 0.006  # m: always push at least this hard, or the block stalls on friction

# Lever pushes in the block frame: (pusher-disk centre at contact, push direction).
# Torque sign = +1 turns the T counter-clockwise.
_BAR_TOP = T_RECTS[0][1] + T_RECTS[0][3]
_BAR_BOTTOM = T_RECTS[0][1] - T_RECTS[0][3]
_STEM_END = T_RECTS[1][1] - T_RECTS[1][3]
_TIP_X = T_RECTS[0][2] - 0.012
_STEM_SIDE = T_RECTS[1][2]
_LEVERS = {
    +1: [
        ((_TIP_X, _BAR_BOTTOM - PUSHER_RADIUS), (0.0, 1.0)),
        ((-_TIP_X, _BAR_TOP + PUSHER_RADIUS), (0.0, -1.0)),
        ((-_STEM_SIDE - PUSHER_RADIUS, _STEM_END + 0.012), (1.0, 0.0)),
    ],
    -1: [
        ((-_TIP_X, _BAR_BOTTOM - PUSHER_RADIUS), (0.0, 1.0)),
        ((_TIP_X, _BAR_TOP + PUSHER_RADIUS), (0.0, -1.0)),
        ((_STEM_SIDE + PUSHER_RADIUS, _STEM_END + 0.012), (-1.0, 0.0)),
    ],
}


def _distance_to_t_local(points):
    """Distances from block-frame points (N x 2) to the T (0 inside). Vectorised for the
    sweep."""
    gaps = []
    for cx, cy, hw, hh in T_RECTS:
        outside = np.maximum(np.abs(points - (cx, cy)) - (hw, hh), 0.0)
        gaps.append(np.hypot(outside[:, 0], outside[:, 1]))
    return np.min(gaps, axis=0)


_SWEEP = np.linspace(-DETOUR_RADIUS, DETOUR_RADIUS, 301)


def first_touch(line_point, line_dir):
    """Where the pusher disk, slid along a block-frame line from far behind, first
    touches the T.

    Sweeping the disk (not casting a ray) gives a contact the disk can really reach.
    Returns the disk centre, or None if the line misses the T.
    """
    centres = line_point + _SWEEP[:, None] * line_dir
    gaps = _distance_to_t_local(centres) - PUSHER_RADIUS
    hit = np.flatnonzero(gaps <= 0.0)
    if len(hit) == 0 or hit[0] == 0:
        return None
    i = hit[0]  # interpolate between the last free sample and the first touching one
    t = _SWEEP[i - 1] + (_SWEEP[i] - _SWEEP[i - 1]) * gaps[i - 1] / (
        gaps[i - 1] - gaps[i]
    )
    return line_point + t * line_dir


class ScriptedExpert:
    """act(obs) -> action in [-1, 1]^2. Keeps one bit of state: the phase."""

    def __init__(self):
        self.reset()

    def reset(self):
        self.pushing = False

    def plan(self, obs):
        """The push for this observation: (contact, direction, depth), all in world
        frame."""
        block = obs[2:4].astype(np.float64)
        yaw = float(np.arctan2(obs[4], obs[5]))
        target = obs[6:8].astype(np.float64)
        target_yaw = float(np.arctan2(obs[8], obs[9]))
        to_target = target - block
        distance = float(np.hypot(*to_target))
        turn = float(wrap_angle(target_yaw - yaw))  # signed rotation still to do
        c, s = np.cos(yaw), np.sin(yaw)
        to_world = np.array([[c, -s], [s, c]])

        if abs(turn) > ROTATE_ABOVE or (
            distance < ROTATE_NEAR and abs(turn) > ROTATE_NEAR_ABOVE
        ):
            # Rotate: of the lever pushes that turn the right way, take the one that
            # also helps most.
            levers = _LEVERS[1 if turn > 0 else -1]
            contact_local, dir_local = max(
                levers, key=lambda lever: np.dot(to_world @ lever[1], to_target)
            )
            contact = block + to_world @ np.array(contact_local)
            direction = to_world @ np.array(dir_local)
            depth = abs(turn) * ROTATE_DEPTH_PER_RAD
        else:
            # Translate toward the target; a sideways offset of the push line makes a
            # torque -offset * force, so offset = -gain * turn turns the block toward
            # target yaw.
            direction_world = to_target / distance
            sideways_world = np.array([-direction_world[1], direction_world[0]])
            offset = np.clip(-STEER_GAIN * turn, -STEER_MAX, STEER_MAX)
            to_local = to_world.T
            contact_local = first_touch(
                to_local @ (offset * sideways_world), to_local @ direction_world
            )
            # cannot happen for |offset| <= STEER_MAX; kept as a guard
            if contact_local is None:
                contact_local = first_touch(np.zeros(2), to_local @ direction_world)
            contact = block + to_world @ contact_local
            direction = direction_world
            depth = PUSH_GAIN * distance
        return contact, direction, float(np.clip(depth, MIN_DEPTH, PUSH_DEPTH_MAX))

    def act(self, obs):
        obs = np.asarray(obs, dtype=np.float64)
        pusher, block = obs[0:2], obs[2:4]
        contact, direction, depth = self.plan(obs)
        sideways = np.array([-direction[1], direction[0]])
        off_line = abs(float(np.dot(pusher - contact, sideways)))
        # not past the contact
        behind = float(np.dot(pusher - contact, direction)) < 0.01

        if self.pushing and (off_line > FUNNEL_LEAVE or not behind):
            self.pushing = False
        elif not self.pushing and off_line < FUNNEL_ENTER and behind:
            self.pushing = True

        if self.pushing:
            waypoint = contact + depth * direction
        else:
            waypoint = self._approach_waypoint(pusher, block, contact, direction)
        return self._velocity_toward(pusher, waypoint)

    @staticmethod
    def _approach_waypoint(pusher, block, contact, direction):
        """Next point on the way to the funnel entry, the point where the push line
        leaves the detour circle."""
        rel = contact - block
        lateral = np.dot(rel, [-direction[1], direction[0]])
        along = np.dot(rel, direction)
        # line parameter on the circle, behind
        back = -np.sqrt(max(DETOUR_RADIUS**2 - lateral**2, 0.0))
        funnel_entry = contact + (back - along) * direction
        pusher_rel = pusher - block
        entry_rel = funnel_entry - block
        if not _segment_cuts_circle(pusher_rel, entry_rel, DETOUR_RADIUS - 0.002):
            return funnel_entry
        # Detour: orbit the circle toward the entry (the waypoint lies on the circle, so
        # the pusher also steers back onto it), but never along an arc that leaves the
        # table: the pusher would pin itself against its joint limit.
        angle_now = np.arctan2(pusher_rel[1], pusher_rel[0])
        counter_clockwise = (np.arctan2(entry_rel[1], entry_rel[0]) - angle_now) % (
            2 * np.pi
        )
        clockwise = counter_clockwise - 2 * np.pi
        # One sense of rotation (counter-clockwise) everywhere except just past the
        # goal: a choice of "the shorter way" would flip at the far side of the circle,
        # and a clone averaging both there stalls.
        ways = (
            [clockwise, counter_clockwise]
            if clockwise > -BACK_UP
            else [counter_clockwise, clockwise]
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

    @staticmethod
    def _velocity_toward(pusher, waypoint):
        """Action that would reach `waypoint` in one control step, scaled into the unit
        disk."""
        action = (waypoint - pusher) / STEP_REACH
        norm = float(np.hypot(*action))
        if norm > 1.0:
            action = action / norm
        return action.astype(np.float32)


def _arc_on_table(block, start_angle, sweep):
    """Does the detour arc from start_angle through sweep (rad) stay where the pusher
    can go?"""
    angles = start_angle + np.linspace(0.0, sweep, 24)
    points = block + DETOUR_RADIUS * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return bool(np.all(np.abs(points) <= PUSHER_REACH))


def _segment_cuts_circle(a, b, radius):
    """Does the segment a->b (relative to the circle's centre) pass inside the
    circle?"""
    ab = b - a
    t = np.clip(-np.dot(a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0)
    closest = a + t * ab
    return float(np.hypot(*closest)) < radius
