"""N PushT episodes stepped together: the evaluator's environment.

``PushTBatch`` is ``PushTEnv`` over a batch: ``reset(seeds)`` starts one episode per
seed and returns float32[N, 10]; ``step(actions)`` takes float32[N, 2] and returns
``(obs[N, 10], reward[N], done[N], info)`` whose info fields are arrays of N. Each
episode follows ``PushTEnv``'s rules exactly: it starts from ``PushTEnv.reset(seed)``'s
state, ends (``done``) on success or after ``MAX_STEPS`` control steps, and then stops:
a finished episode is not stepped again, its observation and info stay as they were when
it ended, and its reward is 0, so summing rewards never counts an episode twice.
``done`` stays True.

Bit for bit the same as ``PushTEnv`` (tests/curriculum/common/envs/pusht/test_batch.py
holds it): the physics is MuJoCo's own ``mj_step`` on one ``MjData`` per episode, with
the solver's warm start carried from step to step as ``PushTEnv`` carries it, fanned out
over a thread pool (``mj_step`` releases the GIL). ``mujoco.rollout`` also steps states
in C threads, but it starts the solver cold on every call, which changes the
trajectories after contact (17 of 20 expert episodes diverged when we tried). The
observation, coverage and success are the vectorized twins of ``PushTEnv``'s, with the
same float operations in the same order.
"""

from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from .pusht_env import T_AREA, T_LOCAL_CORNERS, T_REACH, T_RECTS, PushTEnv, wrap_angle


class PushTBatch:
    """``PushTEnv`` for N episodes at once; see the module docstring."""

    def __init__(self, threads: int = 2):
        self._env = PushTEnv()  # the one model, and the one reset rule
        self.model = self._env.model
        self.substeps = self._env.substeps
        self._threads = ThreadPoolExecutor(threads) if threads > 1 else None
        self._nthreads = threads
        self._data: list = []
        self.seeds = np.zeros(0, dtype=np.int64)
        q = self._env._qpos
        self._columns = [
            q[name] for name in ("pusher_x", "pusher_y", "block_x", "block_y")
        ]
        self._yaw = q["block_yaw"]

    def __len__(self):
        return len(self._data)

    # ---- episodes --------------------------------------------------------------------
    def reset(self, seeds) -> np.ndarray:
        """Start one episode per seed, as ``PushTEnv().reset(seed)`` would; float32[N,
        10]."""
        self.seeds = np.asarray(seeds, dtype=np.int64).reshape(-1)
        self._data = []
        for seed in self.seeds.tolist():
            self._env.reset(seed=seed)
            data = mujoco.MjData(self.model)
            mujoco.mj_copyData(data, self.model, self._env.data)
            self._data.append(data)
        n = len(self._data)
        self.steps = np.zeros(n, dtype=np.int64)  # control steps each episode has taken
        self.done = np.zeros(n, dtype=bool)
        q = self.qpos(np.arange(n))
        self._obs, self._info = self._observe(q), self._measure(q)
        return self._obs.copy()

    def step(self, actions):
        """One control step (0.1 s) for every episode still running.

        ``actions``: float[N, 2], one row per episode; rows of finished episodes are
        ignored. Raises ValueError for a wrong shape, or naming the seed of the first
        running episode whose action is NaN or inf; RuntimeError before ``reset`` or
        when every episode is over.
        """
        if not self._data:
            raise RuntimeError("PushTBatch.step: call reset(seeds) first")
        if self.done.all():
            raise RuntimeError(
                "PushTBatch.step: every episode is over; call reset(seeds)"
            )
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (len(self), PushTEnv.ACT_DIM):
            raise ValueError(
                f"PushTBatch.step: actions must have shape ({len(self)},"
                f" {PushTEnv.ACT_DIM}), got {actions.shape}"
            )
        running = np.flatnonzero(~self.done)
        bad = running[~np.isfinite(actions[running]).all(axis=1)]
        if len(bad):
            raise ValueError(
                f"PushTBatch.step: the action for seed {self.seeds[bad[0]]} is "
                f"{actions[bad[0]].tolist()}, not finite ({len(bad)} such rows)"
            )
        controls = np.clip(actions, -1.0, 1.0) * PushTEnv.MAX_SPEED
        self._physics(running, controls)
        self.steps[running] += 1
        # Only the episodes that ran are measured again: a finished one stays as it
        # ended.
        q = self.qpos(running)
        self._obs[running] = self._observe(q)
        info = self._measure(q)
        for key, values in info.items():
            self._info[key][running] = values
        reward = np.zeros(len(self))
        reward[running] = info["coverage"] - 1.0
        self.done[running] = info["success"] | (
            self.steps[running] >= PushTEnv.MAX_STEPS
        )
        return (
            self._obs.copy(),
            reward,
            self.done.copy(),
            {k: v.copy() for k, v in self._info.items()},
        )

    def displace_block(self, rows, dx, dy) -> np.ndarray:
        """``PushTEnv.displace_block`` for the episodes in `rows`, each by its (dx, dy)
        m.

        Returns the new observations float32[N, 10] (rows not displaced are unchanged).
        """
        rows = np.asarray(rows, dtype=np.int64).reshape(-1)
        dx, dy = np.broadcast_to(dx, rows.shape), np.broadcast_to(dy, rows.shape)
        for i, row in enumerate(rows.tolist()):
            data = self._data[row]
            mujoco.mj_copyData(self._env.data, self.model, data)
            self._env.displace_block(float(dx[i]), float(dy[i]))  # the one rule for it
            mujoco.mj_copyData(data, self.model, self._env.data)
        self._obs[rows] = self._observe(self.qpos(rows))
        return self._obs.copy()

    def _physics(self, rows, controls):
        def advance(part):
            for i in part:
                data = self._data[i]
                data.ctrl[:] = controls[i]
                mujoco.mj_step(self.model, data, nstep=self.substeps)

        if self._threads is None or len(rows) < 2 * self._nthreads:
            advance(rows)
        else:  # contiguous parts, one per thread: mj_step releases the GIL
            list(self._threads.map(advance, np.array_split(rows, self._nthreads)))

    def close(self):
        if self._threads is not None:
            self._threads.shutdown()
        self._env.close()

    # ---- what PushTEnv._obs and PushTEnv._info compute, over the batch ---------------
    def qpos(self, rows) -> np.ndarray:
        """float64[len(rows), 5]: pusher x, y, block x, y, yaw of the episodes in
        rows."""
        columns = [*self._columns, self._yaw]
        return np.array([self._data[i].qpos[columns] for i in rows]).reshape(-1, 5)

    def _observe(self, q) -> np.ndarray:
        tx, ty, tyaw = PushTEnv.TARGET_POSE
        n = len(q)
        obs = np.empty((n, PushTEnv.OBS_DIM), dtype=np.float64)
        obs[:, :4] = q[:, :4]
        obs[:, 4], obs[:, 5] = np.sin(q[:, 4]), np.cos(q[:, 4])
        obs[:, 6:] = (tx, ty, np.sin(tyaw), np.cos(tyaw))
        return obs.astype(np.float32)

    def _measure(self, q) -> dict:
        tx, ty, tyaw = PushTEnv.TARGET_POSE
        pos_err = np.hypot(q[:, 2] - tx, q[:, 3] - ty)
        yaw_err = np.abs(wrap_angle(q[:, 4] - tyaw))
        return {
            "pos_err": pos_err,
            "yaw_err": yaw_err,
            "success": (pos_err < PushTEnv.POS_TOL) & (yaw_err < PushTEnv.YAW_TOL),
            "coverage": coverage_batch(q[:, 2:5], PushTEnv.TARGET_POSE),
        }


def corners_batch(poses: np.ndarray) -> np.ndarray:
    """float64[N, 2, 4, 2]: ``t_corners`` for N poses (x, y, yaw), the same
    arithmetic."""
    x, y, yaw = (poses[:, k, None] for k in range(3))
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.empty((len(poses), len(T_RECTS), 4, 2))
    for r, local in enumerate(T_LOCAL_CORNERS):
        lx, ly = local[:, 0], local[:, 1]
        out[:, r, :, 0] = lx * c + ly * -s + x
        out[:, r, :, 1] = lx * s + ly * c + y
    return out


def coverage_batch(block_poses: np.ndarray, target_pose=(0.0, 0.0, 0.0)) -> np.ndarray:
    """float64[N]: ``coverage`` of N block poses, bit for bit.

    Sutherland-Hodgman as in ``pusht_env._clip_convex``, run in lockstep over every
    (block rectangle, target rectangle) pair of every pose: a polygon is a padded array
    of up to 8 vertices plus its vertex count, and each operation is the scalar one, in
    the same order, on a column of floats.
    """
    poses = np.asarray(block_poses, dtype=np.float64).reshape(-1, 3)
    n, pairs = len(poses), len(T_RECTS) ** 2
    far = (
        np.hypot(poses[:, 0] - target_pose[0], poses[:, 1] - target_pose[1])
        >= 2 * T_REACH
    )
    near = np.flatnonzero(~far)  # a far block covers nothing: the scalar code returns 0
    area = np.zeros(n)
    if len(near):
        blocks = corners_batch(poses[near])  # [M, rect, 4, 2]
        target = corners_batch(np.array([target_pose], dtype=np.float64))[0]
        # Pair p = (block rect a, target rect b), a-major as the scalar loops run.
        subjects = np.repeat(blocks, len(T_RECTS), axis=1).reshape(-1, 4, 2)
        clips = np.tile(target, (len(near) * len(T_RECTS), 1, 1))  # b0, b1, b0, b1, ...
        points, count = _clip_batch(subjects, clips)
        pair_area = np.where(count >= 3, _area_batch(points, count), 0.0).reshape(
            -1, pairs
        )
        total = np.zeros(len(near))
        for p in range(pairs):  # the scalar `area += ...`, pair after pair
            total = total + pair_area[:, p]
        area[near] = total
    return np.minimum(1.0, area / T_AREA)


def _clip_batch(subject: np.ndarray, clip: np.ndarray):
    """Clip convex quads subject[N, 4, 2] by convex CCW quads clip[N, 4, 2], row by
    row."""
    n, rows = len(subject), np.arange(len(subject))
    points = np.zeros((n, 8, 2))
    points[:, :4] = subject
    count = np.full(n, 4)
    for edge in range(4):
        ax, ay = clip[:, edge, 0], clip[:, edge, 1]
        bx, by = clip[:, (edge + 1) % 4, 0], clip[:, (edge + 1) % 4, 1]
        ex, ey = bx - ax, by - ay
        out, out_count = np.zeros_like(points), np.zeros(n, dtype=np.int64)
        for j in range(int(count.max(initial=0))):
            live = j < count
            p = points[:, j]
            q = points[rows, (j - 1) % np.maximum(count, 1)]
            side_p = ex * (p[:, 1] - ay) - ey * (p[:, 0] - ax)
            side_q = ex * (q[:, 1] - ay) - ey * (q[:, 0] - ax)
            cross = live & ((side_p >= 0) != (side_q >= 0))
            # rows that do not cross
            with np.errstate(divide="ignore", invalid="ignore"):
                t = side_q / (side_q - side_p)
                hit = np.stack(
                    [
                        q[:, 0] + t * (p[:, 0] - q[:, 0]),
                        q[:, 1] + t * (p[:, 1] - q[:, 1]),
                    ],
                    axis=1,
                )
            out[rows[cross], out_count[cross]] = hit[cross]
            out_count += cross
            keep = live & (side_p >= 0)
            out[rows[keep], out_count[keep]] = p[keep]
            out_count += keep
        points, count = out, out_count
    return points, count


def _area_batch(points: np.ndarray, count: np.ndarray) -> np.ndarray:
    """``_polygon_area`` of N padded polygons: the shoelace sum, term by term in
    order."""
    rows, total = np.arange(len(points)), np.zeros(len(points))
    for j in range(points.shape[1]):
        live = j < count
        p, q = points[:, j], points[rows, (j + 1) % np.maximum(count, 1)]
        term = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
        total = np.where(live, total + term, total)
    return 0.5 * np.abs(total)
