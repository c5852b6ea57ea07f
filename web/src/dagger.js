// Chapter 1.4's playground (config mode "dagger"): the policy drives, and the scripted
// expert (expert.js) rides along as in dagger.py's `play`: one expert per episode, shown
// every state in order, afresh at each reset or hand placement. At each control step
// both actions are kept for the canvas (two arrows) and their distance, |a_expert -
// a_policy| (dagger.py's `disagreement`), for the readout.
//
// The reader can take over (HG-DAgger): T toggles it, and so does a gamepad's A button
// (gamepad.js, polled at each control step), or the pointer held on the pusher takes
// over until it is released. While taken over the reader's command drives the pusher,
// with the recorder's semantics (recorder.js: the arrow keys or WASD give full speed
// along an axis; else a gamepad's left stick is the command; else a held pointer steers
// toward itself, full speed from COMMAND_REACH_M away), and each step records the
// observation, the reader's action, the policy's and the expert's. Each take-over is one
// segment; "Download corrections" writes them all as the file aggregate_corrections.py
// reads (corrections.js). The finished segments are kept in localStorage (kept.js) as
// each ends, and on leaving the page, so a reload gives them back; "Discard corrections"
// drops them from the page and the browser.

import { correctionsFile, keptCorrections, readKeptCorrections } from "./corrections.js";
import { Expert } from "./expert.js";
import { PadButtons, padStick } from "./gamepad.js";
import { Kept, browserStorage } from "./kept.js";
import { COMMAND_REACH_M, MOVES, saveJson } from "./recorder.js";
import { inputOf } from "./session.js";

export const GRAB_PUSHER_M = 0.035; // a pointer this close to the pusher's centre takes it over
export const PAD_TAKEOVER = 0; // the standard layout's bottom button (A, cross) toggles the take-over
const clip = (v) => Math.min(1, Math.max(-1, v));

export class DaggerMode {
  /**
   * `host`: the playground ({config, sim, root}); `storage`: window.localStorage, or null
   * where the browser refuses it.
   */
  constructor(host, storage = browserStorage()) {
    this.host = host;
    this.config = host.config;
    this.expert = new Expert(this.config.expert, this.config.env);
    this.segments = []; // finished take-overs, each a segment of the file
    this.segment = null; // the one being recorded
    this.taken = null; // null, "key" (T), "gamepad" (A) or "pointer" (held on the pusher)
    this.keysDown = new Set();
    this.padButtons = new PadButtons();
    this.storageKey = `zero2robot:dagger-corrections:${host.root.dataset.slug}`;
    this.kept = new Kept(storage, this.storageKey);
    this.message = ""; // one sentence about the kept copy (restored, dropped, refused)
    this.pointer = null; // {target: [x, y], kind, id}
    this.last = null; // this step's {from, policy, expert, reader, gap, pushing}
    this.gaps = []; // this episode's |a_expert - a_policy| per step
    this.seed = null;
    this.placed = false;
    this.restore();
    // a take-over still running when the reader leaves (or reloads) is kept too
    if (typeof window !== "undefined") window.addEventListener("pagehide", () => this.endSegment());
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
    const stick = padStick();
    if (stick) return { action: stick, kind: "gamepad" };
    if (this.pointer) {
      const [x, y] = this.pointer.target, [px, py] = this.host.sim.pusherXY();
      return { action: [clip((x - px) / COMMAND_REACH_M), clip((y - py) / COMMAND_REACH_M)], kind: this.pointer.kind };
    }
    return { action: [0, 0], kind: null };
  }

  /** One control step at `obs`: the gamepad's A toggles the take-over, the expert answers
   * (its phase follows the state), and the action run is the policy's, or the reader's
   * while taken over (then recorded). */
  step(obs, policyAction) {
    if (this.padButtons.poll().includes(PAD_TAKEOVER)) (this.taken ? this.handBack() : this.takeOver("gamepad"));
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
    this.save();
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

  // ---- the file, and the copy the browser keeps ----------------------------------------
  file(policyName) { return correctionsFile(this.segments, this.config, policyName); }

  save() {
    const refused = this.kept.write(this.segments.length ? keptCorrections(this.segments, this.config) : null);
    this.message = refused ? `This browser would not keep the corrections (${refused}): download them before you ` +
      "leave the page." : "";
  }

  /** The segments this browser kept, back in the page; a copy it cannot read is dropped. */
  restore() {
    const { text, refused } = this.kept.read();
    if (refused) {
      this.message = `This browser would not give back the corrections it kept (${refused}).`;
      return;
    }
    const { segments, problem } = readKeptCorrections(text, this.config);
    if (problem) {
      this.kept.write(null);
      this.message = `Not restored: ${problem}, so it was dropped.`;
    } else if (segments) {
      this.segments = segments;
      this.message = `Restored ${segments.length} segment(s), ${this.steps()} steps, that this browser kept.`;
    }
  }

  download(document, policyName) {
    this.endSegment();
    saveJson(document, "zero2robot-pusht-corrections.json", this.file(policyName));
  }

  /** "Discard corrections": none in the page, none kept by the browser. */
  clear() {
    this.segments = [];
    this.segment = null;
    this.save();
    if (!this.message) this.message = "Corrections discarded, in this page and in this browser.";
  }

  /** What is recorded, and what the browser keeps of it. */
  summary() {
    const n = this.segments.length + (this.segment && this.segment.actions.length ? 1 : 0);
    const note = this.message ? ` ${this.message}` : "";
    if (n === 0) {
      return "No corrections recorded yet: take over (T, A on a gamepad, or hold the pointer on the pusher) to " +
        `record some.${note}`;
    }
    const kept = this.kept.available ? "This browser keeps them across reloads until you discard them."
      : "This browser keeps no copy of them: download them before you leave the page.";
    return `Corrections recorded: ${n} segment(s), ${this.steps()} steps of your actions` +
      `${this.taken ? " (recording now: release, or press T or A, to hand back)" : ""}. ${kept}${note}`;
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
