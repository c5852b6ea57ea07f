// Chapter 1.4's playground (config mode "dagger"): the policy drives, and the scripted
// expert (expert.js) rides along as in dagger.py's `play`: one expert per episode, shown
// every state in order, afresh at each reset or hand placement. At each control step
// both actions are kept for the canvas (two arrows) and their distance, |a_expert -
// a_policy| (dagger.py's `disagreement`), for the readout.
//
// The reader can take over (HG-DAgger): T toggles it, or the pointer held on the pusher
// takes over until it is released. While taken over the reader's command drives the
// pusher, with the recorder's semantics (recorder.js: the arrow keys or WASD give full
// speed along an axis; a held pointer steers toward itself, full speed from
// COMMAND_REACH_M away), and each step records the observation, the reader's action,
// the policy's and the expert's. Each take-over is one segment; "Download corrections"
// writes them all as the file aggregate_corrections.py reads (config.corrections names
// its schema and version, and the sha256 of the pusht.xml the page loaded).

import { Expert } from "./expert.js";
import { COMMAND_REACH_M, MOVES, saveJson } from "./recorder.js";
import { inputOf } from "./session.js";

export const GRAB_PUSHER_M = 0.035; // a pointer this close to the pusher's centre takes it over
const clip = (v) => Math.min(1, Math.max(-1, v));

export class DaggerMode {
  /** `host`: the playground ({config, sim}). */
  constructor(host) {
    this.host = host;
    this.config = host.config;
    this.expert = new Expert(this.config.expert, this.config.env);
    this.segments = []; // finished take-overs, each a segment of the file
    this.segment = null; // the one being recorded
    this.taken = null; // null, "key" (T) or "pointer" (held on the pusher)
    this.keysDown = new Set();
    this.pointer = null; // {target: [x, y], kind, id}
    this.last = null; // this step's {from, policy, expert, reader, gap, pushing}
    this.gaps = []; // this episode's |a_expert - a_policy| per step
    this.seed = null;
    this.placed = false;
  }

  /** A new episode (a reset, the reader's hand): a fresh expert, as at PushTEnv.reset. */
  newEpisode(seed, placed) {
    this.endSegment();
    this.expert.reset();
    this.last = null;
    this.gaps = [];
    if (seed !== undefined) this.seed = seed;
    this.placed = placed;
  }

  /** The reader's command this step, and its device (the recorder's rule). */
  command() {
    const keys = [...this.keysDown].map((k) => MOVES[k]).filter(Boolean);
    if (keys.length) return { action: keys.reduce(([x, y], [u, v]) => [x + u, y + v], [0, 0]).map(clip), kind: "keys" };
    if (this.pointer) {
      const [x, y] = this.pointer.target, [px, py] = this.host.sim.pusherXY();
      return { action: [clip((x - px) / COMMAND_REACH_M), clip((y - py) / COMMAND_REACH_M)], kind: this.pointer.kind };
    }
    return { action: [0, 0], kind: null };
  }

  /** One control step at `obs`: the expert answers (its phase follows the state), and
   * the action run is the policy's, or the reader's while taken over (then recorded). */
  step(obs, policyAction) {
    const expertAction = this.expert.act(obs);
    const policy = Array.from(policyAction, Number);
    const gap = Math.sqrt((expertAction[0] - policy[0]) ** 2 + (expertAction[1] - policy[1]) ** 2);
    this.gaps.push(gap);
    let run = policy, reader = null;
    if (this.taken) {
      const { action, kind } = this.command();
      reader = action;
      run = action;
      if (!this.segment) {
        this.segment = { seed: this.seed, placed: this.placed, start_step: this.host.sim.steps, kinds: new Set(),
          observations: [], actions: [], policy_actions: [], expert_actions: [], expert_pushing: [] };
      }
      const s = this.segment;
      if (kind) s.kinds.add(kind);
      s.observations.push(Array.from(obs));
      s.actions.push(action);
      s.policy_actions.push(policy);
      s.expert_actions.push(expertAction);
      s.expert_pushing.push(this.expert.pushing);
    }
    this.last = { from: this.host.sim.pusherXY(), policy, expert: expertAction, reader, gap, pushing: this.expert.pushing };
    return run;
  }

  takeOver(by) {
    if (!this.taken) this.taken = by;
  }

  handBack() {
    this.taken = null;
    this.keysDown.clear();
    this.pointer = null;
    this.endSegment();
  }

  endSegment() {
    const s = this.segment;
    this.segment = null;
    if (!s || s.actions.length === 0) return;
    const { kinds, ...fields } = s;
    this.segments.push({ ...fields, input: inputOf(kinds, "keys") });
  }

  steps() { return this.segments.reduce((n, s) => n + s.actions.length, 0) + (this.segment ? this.segment.actions.length : 0); }

  // ---- input (the page forwards it) ------------------------------------------------------
  /** A keydown on the table: true if it was the take-over's (the page prevents the default). */
  keyDown(event) {
    const key = event.key.toLowerCase();
    if (key === "t") {
      if (!event.repeat) (this.taken ? this.handBack() : this.takeOver("key"));
      return true;
    }
    if (this.taken && key in MOVES) { this.keysDown.add(key); return true; }
    if (this.taken && (key === "q" || key === "e")) return true; // no turning the block while you drive
    return false;
  }

  keyUp(event) { this.keysDown.delete(event.key.toLowerCase()); }

  /** A pointer down at `target` (world): true if it steers (taken over, or on the pusher). */
  pointerDown(event, target) {
    const [px, py] = this.host.sim.pusherXY();
    const onPusher = Math.hypot(target[0] - px, target[1] - py) <= GRAB_PUSHER_M;
    if (!this.taken && !onPusher) return false;
    if (!this.taken) this.takeOver("pointer");
    this.pointer = { target, kind: event.pointerType === "touch" ? "touch" : "pointer", id: event.pointerId };
    return true;
  }

  pointerMove(event, target) {
    if (this.pointer && event.pointerId === this.pointer.id) this.pointer.target = target;
  }

  pointerUp(event) {
    if (!this.pointer || event.pointerId !== this.pointer.id) return;
    this.pointer = null;
    if (this.taken === "pointer") this.handBack();
  }

  // ---- the file -------------------------------------------------------------------------
  file(policyName) {
    const { corrections, env } = this.config;
    return { schema: corrections.schema, version: corrections.version, model_sha256: corrections.model_sha256,
      control_hz: env.control_hz, obs_layout: env.obs_layout, act_layout: env.act_layout, policy: policyName,
      segments: this.segments };
  }

  download(document, policyName) {
    this.endSegment();
    saveJson(document, "zero2robot-pusht-corrections.json", this.file(policyName));
  }

  clear() {
    this.segments = [];
    this.segment = null;
  }

  /** One sentence on what is recorded. */
  summary() {
    const n = this.segments.length + (this.segment && this.segment.actions.length ? 1 : 0);
    if (n === 0) return "No corrections recorded yet: take over (T, or hold the pointer on the pusher) to record some.";
    return `Corrections recorded: ${n} segment(s), ${this.steps()} steps of your actions` +
      `${this.taken ? " (recording now: release or press T to hand back)" : ""}. They stay in this page until ` +
      "you download them.";
  }

  /** The readout under the table: this step's disagreement and the episode's mean. */
  describe() {
    if (!this.last) return "Policy and expert: no step yet in this episode.";
    const mean = this.gaps.reduce((a, b) => a + b, 0) / this.gaps.length;
    const who = this.taken ? "You drive; the policy and the expert" : "The policy drives; it and the expert";
    return `${who} disagree by |a_expert - a_policy| = ${this.last.gap.toFixed(3)} at this state ` +
      `(this episode's mean ${mean.toFixed(3)} over ${this.gaps.length} steps); the expert is ` +
      `${this.last.pushing ? "pushing" : "approaching"}.`;
  }
}
