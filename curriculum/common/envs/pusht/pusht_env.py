"""PushT in MuJoCo: push a T-shaped block onto a fixed target pose with a round pusher.

Observation, float32[10] (``PushTEnv.OBS_LAYOUT``): the pusher's own state first
(``STATE_LAYOUT``, LeRobot's ``observation.state``), then the scene's
(``ENV_STATE_LAYOUT``, LeRobot's ``observation.environment_state``)::

    0 pusher_x   1 pusher_y                        pusher centre, m
    2 block_x    3 block_y                         T's centre of mass, m
    4 sin(block_yaw)   5 cos(block_yaw)            T's orientation
    6 target_x   7 target_y                        0, 0 (constant)
    8 sin(target_yaw)  9 cos(target_yaw)           0, 1 (constant)

Action, float32[2]: the pusher's commanded velocity (vx, vy) as a fraction of
``MAX_SPEED`` (0.4 m/s), each in [-1, 1]. Out-of-range values are clipped; a
wrong shape, NaN or inf raises ValueError. One ``step`` lasts 1 / CONTROL_HZ = 0.1 s
(50 physics steps of 2 ms).

Success: the block's centre of mass is within ``POS_TOL`` (2 cm) of the target's
AND its yaw is within ``YAW_TOL`` (0.2 rad, about 11 deg) of the target's. The episode
ends (done=True) on success or after ``MAX_STEPS`` control steps (20 s). ``step`` before
the first ``reset`` and ``step`` after ``done`` both raise RuntimeError: an episode that
is over stays over until the next ``reset``.

Reward, each step: ``coverage - 1``, minus the fraction of the target T that the block
does not cover (in [-1, 0]). Finishing sooner and covering more both raise the return,
and a successful episode stops paying the penalty.

info: ``pos_err`` (m), ``yaw_err`` (rad, wrapped to [0, pi]), ``success`` (bool) and
``coverage``: area(block T intersected with target T) / area(target T), the same measure
diffusion_policy's PushT reports (there from shapely polygons; here computed exactly,
see ``_t_overlap_area``).

Start poses (``reset(seed)``): block centre uniform in [-0.16, 0.16]^2 m and yaw uniform
in [-pi, pi); pusher uniform over the table, at least 1 cm clear of the block; starts
that are already (nearly) solved are redrawn. Everything comes from
``numpy.random.default_rng(seed)``, so a seed gives the same start, and the same actions
the same trajectory, bit for bit, in any process.
"""

import os
from pathlib import Path

from .offscreen_gl import ensure_gl_context, mujoco_gl_for_import

# Physics needs no GL: unless the user chose a backend, `import mujoco` loads none, and
# the first render() picks one (offscreen_gl.py says how).
os.environ.setdefault("MUJOCO_GL", "disable")
_chosen_gl = os.environ["MUJOCO_GL"]
os.environ["MUJOCO_GL"] = mujoco_gl_for_import(_chosen_gl)
try:
    import mujoco
finally:
    os.environ["MUJOCO_GL"] = _chosen_gl  # the user's choice, for any child process
import numpy as np  # noqa: E402

XML_PATH = Path(__file__).with_name("pusht.xml")

# T geometry in the block's body frame (origin = centre of mass), as in pusht.xml:
# (centre x, centre y, half width, half height) of the bar and of the stem.
T_RECTS = ((0.0, 0.042857, 0.100, 0.025), (0.0, -0.057143, 0.025, 0.075))
T_AREA = sum(4 * hw * hh for _, _, hw, hh in T_RECTS)
# Each rectangle's corners in the body frame, counter-clockwise from the lower left:
# float64[4, 2] per rectangle, the one copy t_corners and batch.corners_batch rotate.
T_LOCAL_CORNERS = tuple(
    np.array(
        [[cx - hw, cy - hh], [cx + hw, cy - hh], [cx + hw, cy + hh], [cx - hw, cy + hh]]
    )
    for cx, cy, hw, hh in T_RECTS
)
# 0.1345 m: the stem-end corners
T_REACH = max(np.hypot(abs(cx) + hw, abs(cy) + hh) for cx, cy, hw, hh in T_RECTS)
PUSHER_RADIUS = 0.015


def wrap_angle(angle):
    """Angle wrapped to [-pi, pi)."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


def t_corners(x, y, yaw):
    """World corners of the T's two rectangles (each 4x2, counter-clockwise) at pose (x,
    y, yaw)."""
    c, s = np.cos(yaw), np.sin(yaw)
    rects = []
    for local in T_LOCAL_CORNERS:
        # Term by term, not with `@` (a matrix product may fuse multiply-adds): the
        # batch evaluator and the playground's tgeom.js repeat this arithmetic exactly.
        lx, ly = local[:, 0], local[:, 1]
        rects.append(np.stack([lx * c + ly * -s + x, lx * s + ly * c + y], axis=1))
    return rects


def _polygon_area(points):
    """Shoelace formula for a simple polygon given as a list of (x, y).

    A plain running sum, term by term (Python 3.12's ``sum`` of floats is compensated):
    the batch evaluator and the playground's tgeom.js add in the same order.
    """
    total = 0.0
    for (x0, y0), (x1, y1) in zip(points, points[1:] + points[:1], strict=True):
        total += x0 * y1 - x1 * y0
    return 0.5 * abs(total)


def _clip_convex(subject, clip):
    """Sutherland-Hodgman: the part of convex polygon `subject` inside convex CCW
    polygon `clip`.

    Both are lists of (x, y) tuples. Hand-written (and on plain floats, which beat numpy
    on 4-point polygons) rather than adding shapely to the pinned stack for one area.
    """
    output = subject
    for (ax, ay), (bx, by) in zip(clip, clip[1:] + clip[:1], strict=True):
        ex, ey = bx - ax, by - ay
        points, output = output, []
        for j, (px, py) in enumerate(points):
            qx, qy = points[j - 1]
            # >= 0: p is on the inner side of the edge
            side_p = ex * (py - ay) - ey * (px - ax)
            side_q = ex * (qy - ay) - ey * (qx - ax)
            if (side_p >= 0) != (side_q >= 0):  # the segment q -> p crosses the edge
                t = side_q / (side_q - side_p)
                output.append((qx + t * (px - qx), qy + t * (py - qy)))
            if side_p >= 0:
                output.append((px, py))
        if not output:
            break
    return output


def _t_overlap_area(pose_a, pose_b):
    """Exact overlap area of two T's. Each T is two disjoint rectangles, so the overlap
    is the sum of four convex-convex intersections: exact, and cheaper than a fine
    raster."""
    if np.hypot(pose_a[0] - pose_b[0], pose_a[1] - pose_b[1]) >= 2 * T_REACH:
        return 0.0  # too far apart to touch
    area = 0.0
    for rect_a in t_corners(*pose_a):
        for rect_b in t_corners(*pose_b):
            overlap = _clip_convex(
                [tuple(p) for p in rect_a.tolist()], [tuple(p) for p in rect_b.tolist()]
            )
            if len(overlap) >= 3:
                area += _polygon_area(overlap)
    return area


def coverage(block_pose, target_pose=(0.0, 0.0, 0.0)):
    """Fraction of the target T's area covered by the block T, in [0, 1]."""
    return min(1.0, _t_overlap_area(block_pose, target_pose) / T_AREA)


def distance_to_t(point, block_pose):
    """Distance (m) from a world point to the T's outline; 0 inside the T."""
    x, y, yaw = block_pose
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = point[0] - x, point[1] - y
    local = np.array([c * dx + s * dy, -s * dx + c * dy])
    gaps = []
    for cx, cy, hw, hh in T_RECTS:
        outside = np.maximum(np.abs(local - (cx, cy)) - (hw, hh), 0.0)
        gaps.append(np.hypot(*outside))
    return float(min(gaps))


class PushTEnv:
    """PushT as one episode: reset(seed) -> obs; step(action) -> (obs, reward, done,
    info)."""

    OBS_DIM = 10
    ACT_DIM = 2
    CONTROL_HZ = 10
    MAX_STEPS = 200
    MAX_SPEED = 0.4  # m/s at |action| = 1
    POS_TOL = 0.02  # m
    YAW_TOL = 0.20  # rad
    TARGET_POSE = (0.0, 0.0, 0.0)
    STATE_LAYOUT = ("pusher_x", "pusher_y")  # the robot's own state
    ENV_STATE_LAYOUT = (
        "block_x",
        "block_y",
        "block_sin_yaw",
        "block_cos_yaw",
        "target_x",
        "target_y",
        "target_sin_yaw",
        "target_cos_yaw",
    )
    # the one owner of the observation's order
    OBS_LAYOUT = STATE_LAYOUT + ENV_STATE_LAYOUT
    ACT_LAYOUT = ("pusher_vx", "pusher_vy")

    BLOCK_START_HALF_RANGE = 0.16  # m, block centre start in [-h, h]^2
    # m, pusher start in [-h, h]^2 (its joints stop at 0.34)
    PUSHER_START_HALF_RANGE = 0.32
    START_CLEARANCE = 0.01  # m between the pusher disk and the block at reset

    def __init__(self, render_size=96):
        self.model = mujoco.MjModel.from_xml_path(str(XML_PATH))
        self.data = mujoco.MjData(self.model)
        self.substeps = round(1.0 / (self.CONTROL_HZ * self.model.opt.timestep))
        self.render_size = render_size
        self._renderer = None
        self._steps = 0
        # "not started" -> "running" (reset) -> "over" (done)
        self._episode = "not started"
        self._qpos = {
            name: self.model.joint(name).qposadr[0]
            for name in ("pusher_x", "pusher_y", "block_x", "block_y", "block_yaw")
        }

    # ---- state -----------------------------------------------------------------------
    def block_pose(self):
        q = self.data.qpos
        return (
            float(q[self._qpos["block_x"]]),
            float(q[self._qpos["block_y"]]),
            float(q[self._qpos["block_yaw"]]),
        )

    def pusher_xy(self):
        q = self.data.qpos
        return float(q[self._qpos["pusher_x"]]), float(q[self._qpos["pusher_y"]])

    def observation(self):
        """float32[10]: the observation of the state the simulation is in now."""
        px, py = self.pusher_xy()
        bx, by, yaw = self.block_pose()
        tx, ty, tyaw = self.TARGET_POSE
        return np.array(
            [
                px,
                py,
                bx,
                by,
                np.sin(yaw),
                np.cos(yaw),
                tx,
                ty,
                np.sin(tyaw),
                np.cos(tyaw),
            ],
            dtype=np.float32,
        )

    def info(self):
        """``step``'s info for the state now: pos_err, yaw_err, success and coverage."""
        bx, by, yaw = self.block_pose()
        tx, ty, tyaw = self.TARGET_POSE
        pos_err = float(np.hypot(bx - tx, by - ty))
        yaw_err = float(abs(wrap_angle(yaw - tyaw)))
        return {
            "pos_err": pos_err,
            "yaw_err": yaw_err,
            "success": bool(pos_err < self.POS_TOL and yaw_err < self.YAW_TOL),
            "coverage": coverage((bx, by, yaw), self.TARGET_POSE),
        }

    @classmethod
    def split_obs(cls, obs):
        """(state, environment_state) of observation(s) float[..., 10]: LeRobot's two
        features."""
        obs = np.asarray(obs)
        return obs[..., : len(cls.STATE_LAYOUT)], obs[..., len(cls.STATE_LAYOUT) :]

    @staticmethod
    def block_target_distance(obs):
        """Block centre to target centre (m), read from observations float[..., 10].

        Works on one observation or an array of them (the last axis is OBS_LAYOUT), and
        keeps their dtype. The one place outside ``_obs`` that knows the layout's
        indices.
        """
        obs = np.asarray(obs)
        return np.hypot(obs[..., 2] - obs[..., 6], obs[..., 3] - obs[..., 7])

    # ---- episode ---------------------------------------------------------------------
    def sample_start(self, rng):
        """A start (block x, y, yaw, pusher x, y): not overlapping, not already
        near-solved."""
        while True:
            bx, by = rng.uniform(
                -self.BLOCK_START_HALF_RANGE, self.BLOCK_START_HALF_RANGE, size=2
            )
            yaw = rng.uniform(-np.pi, np.pi)
            px, py = rng.uniform(
                -self.PUSHER_START_HALF_RANGE, self.PUSHER_START_HALF_RANGE, size=2
            )
            # "Nearly solved" = inside twice the success tolerances: such a start
            # teaches nothing.
            near_solved = (
                np.hypot(bx, by) < 2 * self.POS_TOL
                and abs(wrap_angle(yaw)) < 2 * self.YAW_TOL
            )
            clear = (
                distance_to_t((px, py), (bx, by, yaw))
                > PUSHER_RADIUS + self.START_CLEARANCE
            )
            if clear and not near_solved:
                return float(bx), float(by), float(yaw), float(px), float(py)

    def reset(self, seed=None):
        """Start a new episode from the start pose drawn with `seed`; returns the
        observation."""
        rng = np.random.default_rng(seed)
        bx, by, yaw, px, py = self.sample_start(rng)
        # also clears warm-starts: no state leaks across episodes
        mujoco.mj_resetData(self.model, self.data)
        q = self.data.qpos
        (
            q[self._qpos["block_x"]],
            q[self._qpos["block_y"]],
            q[self._qpos["block_yaw"]],
        ) = (
            bx,
            by,
            yaw,
        )
        q[self._qpos["pusher_x"]], q[self._qpos["pusher_y"]] = px, py
        mujoco.mj_forward(self.model, self.data)
        self._steps = 0
        self._episode = "running"
        return self.observation()

    def step(self, action):
        """Apply a velocity command for 0.1 s; returns (obs, reward, done, info).

        Raises RuntimeError before the first ``reset`` and once an episode is done.
        """
        if self._episode != "running":
            what = (
                "before reset()"
                if self._episode == "not started"
                else "after done=True"
            )
            raise RuntimeError(
                f"PushTEnv.step: called {what}; call reset(seed) to start an episode"
            )
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (self.ACT_DIM,):
            raise ValueError(
                f"PushTEnv.step: action must have shape ({self.ACT_DIM},), got shape"
                f" {action.shape}"
            )
        if not np.all(np.isfinite(action)):
            raise ValueError(
                f"PushTEnv.step: action must be finite, got {action.tolist()}"
            )
        self.data.ctrl[:] = np.clip(action, -1.0, 1.0) * self.MAX_SPEED
        mujoco.mj_step(self.model, self.data, nstep=self.substeps)
        self._steps += 1
        info = self.info()
        reward = info["coverage"] - 1.0
        done = info["success"] or self._steps >= self.MAX_STEPS
        if done:
            self._episode = "over"
        return self.observation(), reward, done, info

    def displace_block(self, dx, dy):
        """Move the block by (dx, dy) m in world coordinates and leave it at rest.

        What a reader dragging the block does: its yaw stays, its velocities become zero
        and the derived state (contacts, positions of geoms) is recomputed, so the next
        observation and ``step`` see the block where it was put. The episode and its
        step count go on; nothing checks that the new place is on the table. Returns the
        new observation, the one the policy should see next.
        """
        if self._episode == "not started":
            raise RuntimeError("PushTEnv.displace_block: call reset(seed) first")
        q, v = self.data.qpos, self.data.qvel
        q[self._qpos["block_x"]] += dx
        q[self._qpos["block_y"]] += dy
        for name in ("block_x", "block_y", "block_yaw"):
            v[self.model.joint(name).dofadr[0]] = 0.0
        mujoco.mj_forward(self.model, self.data)
        return self.observation()

    def place(self, block_pose, pusher_xy):
        """Put the block at ``block_pose`` (x, y, yaw) and the pusher at ``pusher_xy``,
        both at rest, and recompute the derived state; return the new observation.

        For setting up a situation by hand (a test, an exercise, a figure) after
        ``reset``; like ``displace_block``, nothing checks that the place is free or on
        the table, and the episode and its step count go on.
        """
        if self._episode == "not started":
            raise RuntimeError("PushTEnv.place: call reset(seed) first")
        (bx, by, yaw), (px, py) = block_pose, pusher_xy  # a wrong shape changes nothing
        q = self.data.qpos
        q[self._qpos["block_x"]], q[self._qpos["block_y"]] = bx, by
        q[self._qpos["block_yaw"]] = yaw
        q[self._qpos["pusher_x"]], q[self._qpos["pusher_y"]] = px, py
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        return self.observation()

    # ---- drawing ---------------------------------------------------------------------
    def render(self):
        """Top-down RGB frame, uint8[render_size, render_size, 3].

        The one method that needs OpenGL: OSMesa (libosmesa6) unless MUJOCO_GL names
        another backend. Without one it raises ``NoGLError`` with a one-line message.
        """
        if self._renderer is None:
            ensure_gl_context()
            self._renderer = mujoco.Renderer(
                self.model, self.render_size, self.render_size
            )
        self._renderer.update_scene(self.data, camera="top")
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
