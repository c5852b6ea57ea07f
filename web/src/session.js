// A teleoperation session, measured as it is recorded: pure functions, no DOM, so Node
// and the page run the same code. Each figure is the Python definition, operation by
// operation: a stall is curriculum/common/evaluation.py's `stalled` (a step in which
// the pusher moves under STALL_FRACTION * MAX_SPEED / CONTROL_HZ), the no-progress
// share, the pusher's path and its net displacement are
// curriculum/common/episode_measures.py's `hesitation`. The constants come from the
// build's config (read from those modules), never restated here.
//
// An episode here holds `pusher` and `block`: the positions before the first step and
// after every step (T + 1 points of [x, y], float64 from MuJoCo's qpos), as the Python
// functions take them. They stay in the browser; the session file carries the schema's
// fields only.

import { keptText, readKept } from "./kept.js";

/** numpy's norm of a 2-vector: sqrt(x * x + y * y), in that order (not Math.hypot). */
function norm(dx, dy) {
  return Math.sqrt(dx * dx + dy * dy);
}

function stepLengths(points) {
  const out = [];
  for (let t = 1; t < points.length; t++) {
    out.push(norm(points[t][0] - points[t - 1][0], points[t][1] - points[t - 1][1]));
  }
  return out;
}

/**
 * The stall threshold, evaluated as Python does: STALL_FRACTION * MAX_SPEED /
 * CONTROL_HZ.
 */
export function stallThreshold(env, measures) {
  return (measures.stall_fraction * env.max_speed) / env.control_hz;
}

/**
 * One episode's figures: steps, stalls, stall_share, no_progress steps and share,
 * pusher_path_m, pusher_net_m. `pusher`, `block`: T + 1 points; `steps`: T.
 */
export function episodeMeasures(pusher, block, steps, env, measures) {
  if (pusher.length !== steps + 1 || block.length !== steps + 1) {
    throw new Error(`episodeMeasures: ${steps} steps need ${steps + 1} positions, got ${pusher.length} and ${block.length}`);
  }
  const threshold = stallThreshold(env, measures);
  const moved = stepLengths(pusher), blockMoved = stepLengths(block);
  let stalls = 0, noProgress = 0, path = 0;
  for (let t = 0; t < steps; t++) {
    if (moved[t] < threshold) stalls += 1;
    // moving, pushing nothing
    else if (blockMoved[t] < measures.block_still_m) noProgress += 1;
    path += moved[t];
  }
  const end = pusher[steps], start = pusher[0];
  const denominator = Math.max(steps, 1);
  return {
    steps,
    stalls,
    stall_share: stalls / denominator,
    no_progress_steps: noProgress,
    no_progress_share: noProgress / denominator,
    pusher_path_m: path,
    pusher_net_m: norm(end[0] - start[0], end[1] - start[1]),
  };
}

/**
 * The session's totals over its kept episodes: counts, times, and the shares pooled
 * over steps.
 */
export function sessionTotals(session, env, measures) {
  const per = session.episodes.map((e) => episodeMeasures(e.pusher, e.block, e.actions.length, env, measures));
  const sum = (values) => values.reduce((a, b) => a + b, 0);
  const steps = sum(per.map((m) => m.steps));
  return {
    kept: session.episodes.length,
    successes: session.episodes.filter((e) => e.success).length,
    discarded: session.discarded,
    retries: session.retries || 0,
    steps,
    stalls: sum(per.map((m) => m.stalls)),
    no_progress_steps: sum(per.map((m) => m.no_progress_steps)),
    stall_share: steps ? sum(per.map((m) => m.stalls)) / steps : 0,
    no_progress_share: steps ? sum(per.map((m) => m.no_progress_steps)) / steps : 0,
    pusher_path_m: sum(per.map((m) => m.pusher_path_m)),
    pusher_net_m: sum(per.map((m) => m.pusher_net_m)),
    duration_s: sum(session.episodes.map((e) => e.duration_s)),
    paused_s: sum(session.episodes.map((e) => e.paused_s)),
    episodes: per,
  };
}

export const INPUTS = ["keys", "pointer", "touch", "gamepad"];

/** The episode's `input`: the one device that drove it, or "mixed". */
export function inputOf(kinds, fallback = "keys") {
  const used = INPUTS.filter((k) => kinds.has(k));
  if (used.length === 0) return INPUTS.includes(fallback) ? fallback : "keys";
  return used.length === 1 ? used[0] : "mixed";
}

const FILE_FIELDS = ["seed", "start", "observations", "actions", "success", "final_coverage", "final_pos_err"];
const V2_FIELDS = ["paused_s", "duration_s", "input"];

/**
 * The session file (import_demos.py's schema): version 1 as chapter 1.1 writes it, or
 * the teleop page's version 2, which adds model_sha256, discarded and each episode's
 * paused_s, duration_s and input.
 */
export function sessionFile(session, config) {
  const { schema, version } = config.record;
  const fields = version >= 2 ? [...FILE_FIELDS, ...V2_FIELDS] : FILE_FIELDS;
  const episodes = session.episodes.map((e) => Object.fromEntries(fields.map((k) => [k, e[k]])));
  const file = { schema, version };
  if (version >= 2) {
    file.model_sha256 = config.record.model_sha256;
    file.discarded = session.discarded;
  }
  return { ...file, control_hz: config.env.control_hz, obs_layout: config.env.obs_layout,
    act_layout: config.env.act_layout, episodes };
}

export const STORED_FORMAT = "zero2robot/teleop-session-in-browser";

/**
 * The session as the browser keeps it (localStorage), with the positions the measures
 * need.
 */
export function storedText(session, config) {
  return keptText(STORED_FORMAT, config.record.model_sha256,
    { discarded: session.discarded, retries: session.retries || 0, episodes: session.episodes });
}

/** A kept episode is whole: its steps, observations, positions and timings agree. */
function wholeEpisode(e, width) {
  const steps = e && Array.isArray(e.actions) ? e.actions.length : -1;
  return steps > 0 && Array.isArray(e.observations) && e.observations.length === steps &&
    e.observations.every((o) => Array.isArray(o) && o.length === width) &&
    Array.isArray(e.pusher) && e.pusher.length === steps + 1 && Array.isArray(e.block) && e.block.length === steps + 1 &&
    typeof e.success === "boolean" && Number.isFinite(e.duration_s) && Number.isFinite(e.paused_s);
}

/**
 * A stored session read back: {session} or {problem}, one sentence on why it was not
 * restored.
 */
export function readStored(text, config) {
  const width = config.env.obs_layout.length;
  const { data, problem } = readKept(text, { format: STORED_FORMAT, model: config.record.model_sha256,
    what: "the session kept in this browser", list: "episodes", item: "episode", whole: (e) => wholeEpisode(e, width) });
  if (problem) return { problem };
  if (!data) return { session: null };
  const count = (n) => (Number.isInteger(n) && n >= 0 ? n : 0);
  return { session: { episodes: data.episodes, discarded: count(data.discarded), retries: count(data.retries) } };
}
