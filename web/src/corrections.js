// The dagger page's corrections (dagger.js records them) as a file and as the browser
// keeps them: pure functions, no DOM. The file is what aggregate_corrections.py reads
// (config.corrections names its schema and version, and the sha256 of the pusht.xml the
// page loaded); the copy in localStorage (kept.js) holds the same segments, so a reload
// gives them back, and a copy that does not parse, is cut or was recorded on another
// model is refused with one sentence.

import { keptText, readKept } from "./kept.js";
import { INPUTS } from "./session.js";

export const KEPT_FORMAT = "zero2robot/dagger-corrections-in-browser";
const WHAT = "the copy of the corrections this browser kept";

/** The corrections file: the segments, what the policy was, the task's layouts. */
export function correctionsFile(segments, config, policyName) {
  const { corrections, env } = config;
  return { schema: corrections.schema, version: corrections.version, model_sha256: corrections.model_sha256,
    control_hz: env.control_hz, obs_layout: env.obs_layout, act_layout: env.act_layout, policy: policyName,
    segments };
}

export function keptCorrections(segments, config) {
  return keptText(KEPT_FORMAT, config.corrections.model_sha256, { segments });
}

// N vectors of WIDTH finite numbers each
const vectors = (list, n, width) => Array.isArray(list) && list.length === n &&
  list.every((v) => Array.isArray(v) && v.length === width && v.every((x) => Number.isFinite(x)));

/** A kept segment is whole: every field the file has, its lists one entry per step. */
function wholeSegment(s, env) {
  const n = s && Array.isArray(s.actions) ? s.actions.length : 0;
  const width = env.obs_layout.length, act = env.act_layout.length;
  return n > 0 && vectors(s.observations, n, width) && vectors(s.actions, n, act) &&
    vectors(s.policy_actions, n, act) && vectors(s.expert_actions, n, act) &&
    Array.isArray(s.expert_pushing) && s.expert_pushing.length === n &&
    s.expert_pushing.every((p) => typeof p === "boolean") && Number.isInteger(s.seed) &&
    typeof s.placed === "boolean" && Number.isInteger(s.start_step) && [...INPUTS, "mixed"].includes(s.input);
}

/** A kept copy read back: {segments} (null: none kept) or {problem}, one sentence. */
export function readKeptCorrections(text, config) {
  const { data, problem } = readKept(text, { format: KEPT_FORMAT, model: config.corrections.model_sha256,
    what: WHAT, list: "segments", item: "segment", whole: (s) => wholeSegment(s, config.env) });
  if (problem) return { problem };
  return { segments: data ? data.segments : null };
}
