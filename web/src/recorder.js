// The reader at the controls: records teleoperated episodes of PushT at the control
// rate, for chapter 1.1's "Record demos" and chapter 0.4's teleop playground alike.
// Each control step reads one command, PushTEnv's action (a velocity command in [-1,
// 1]^2, clipped per axis as PushTEnv.step clips it), from the first device that gives
// one: held keys (arrows or WASD, full speed along an axis), a gamepad's left stick
// (Gamepad API), or a held pointer or finger (toward it, full speed from
// COMMAND_REACH_M away). Keys as in Diffusion Policy's recorder: R retry (the same
// start again, the episode dropped), Space pause and resume, Backspace or Delete
// discard, Enter keep; on a gamepad (the Gamepad API's standard layout) A keeps, B
// discards, X retries and Start pauses. An episode's clock starts at its first command;
// it ends on success or at MAX_STEPS and then waits for keep or discard.
//
// The kept episodes are the session; it is kept in localStorage (kept.js) until it is
// downloaded or discarded, so a reload does not lose it. session.js measures it and
// writes the file. The gamepad is read through gamepad.js.

import { PadButtons, padStick } from "./gamepad.js";
import { Kept } from "./kept.js";
import { inputOf, readStored, sessionFile, storedText } from "./session.js";

// the pointer this far from the pusher asks for full speed
export const COMMAND_REACH_M = 0.05;
export const MOVES = { arrowright: [1, 0], arrowleft: [-1, 0], arrowup: [0, 1], arrowdown: [0, -1],
  d: [1, 0], a: [-1, 0], w: [0, 1], s: [0, -1] };
// latencies and control-step times kept for the measurement script
const LOG_LIMIT = 5000;
// the standard layout's buttons: 0 bottom (A, cross), 1 right (B, circle), 2 left (X,
// square), 9 Start; each acts once per press, as a key does
export const PAD_BUTTONS = { 0: "keep", 1: "discard", 2: "retry", 9: "pause" };

const clip = (v) => Math.min(1, Math.max(-1, v));
/** Hand DATA to the browser as a JSON file named NAME (the reader's download). */
export function saveJson(document, name, data) {
  const blob = new Blob([JSON.stringify(data)], { type: "application/json" });
  const link = document.createElement("a");
  link.href = URL.createObjectURL(blob);
  link.download = name;
  document.body.appendChild(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(link.href), 1000);
}

export class Recorder {
  /**
   * `host`: {config, sim, slug, onChange(), onTrail(point)}; `storage`:
   * window.localStorage, or null where the browser refuses it.
   */
  constructor(host, storage) {
    this.host = host;
    this.config = host.config;
    this.sim = host.sim;
    this.storageKey = `zero2robot:teleop-session:${host.slug}`;
    this.kept = new Kept(storage, this.storageKey);
    this.session = { episodes: [], discarded: 0, retries: 0 };
    this.keysDown = new Set();
    this.padButtons = new PadButtons();
    this.pointer = null; // {target: [x, y], kind: "pointer" | "touch", id}
    this.lastKind = "keys"; // the device of the reader's last input of any kind
    // the oldest input event not yet applied by a control step
    this.pendingInputAt = null;
    this.latencies = []; // ms from an input event to the control step that applied it
    this.latencyKinds = []; // the device of each: "keys", "pointer" or "touch"
    this.pendingKind = null;
    this.paused = false;
    this.startIndex = 0; // which of config.record.starts the episode started from
    this.random = false;
    // one sentence about the stored session (restored, not restored, ...)
    this.message = "";
    this.downloaded = false;
    this.episode = null;
    this.restore();
    this.startEpisode(this.session.episodes.length + this.session.discarded);
  }

  now() { return performance.now(); }

  // ---- episodes
  // --------------------------------------------------------------------------
  startEpisode(index = this.startIndex) {
    const starts = this.config.record.starts;
    this.startIndex = ((index % starts.length) + starts.length) % starts.length;
    const start = starts[this.startIndex];
    this.sim.reset(start.start);
    this.episode = { seed: start.seed, start: start.start, observations: [], actions: [], pusher: [this.sim.pusherXY()],
      block: [this.sim.blockPose().slice(0, 2)], kinds: new Set(), done: false, startedAt: null, endedAt: null,
      pausedMs: 0, pauseSince: null };
    this.host.onChange();
  }

  nextIndex() {
    const n = this.config.record.starts.length;
    return this.random ? Math.floor(Math.random() * n) : this.startIndex + 1;
  }

  /** The command of this control step and the device that gave it (null: none did). */
  command() {
    const keys = [...this.keysDown].map((k) => MOVES[k]).filter(Boolean);
    if (keys.length) {
      const sum = keys.reduce(([x, y], [u, v]) => [x + u, y + v], [0, 0]);
      return { action: sum.map(clip), kind: "keys" };
    }
    const pad = this.gamepad();
    if (pad) return { action: pad, kind: "gamepad" };
    if (this.pointer) {
      const [x, y] = this.pointer.target, [px, py] = this.sim.pusherXY();
      return { action: [clip((x - px) / COMMAND_REACH_M), clip((y - py) / COMMAND_REACH_M)], kind: this.pointer.kind };
    }
    return { action: [0, 0], kind: null };
  }

  /**
   * The first gamepad's left stick as a command (stick up is +y), or null inside the
   * dead zone.
   */
  gamepad() {
    const stick = padStick();
    if (stick) this.lastKind = "gamepad";
    return stick;
  }

  /**
   * The first gamepad's buttons, acted on as they go down (PAD_BUTTONS); the page polls
   * them every control period, paused or not, since Start must also resume.
   */
  pollButtons(actions) {
    for (const index of this.padButtons.poll()) {
      const name = PAD_BUTTONS[index];
      if (!name) continue;
      this.lastKind = "gamepad";
      if (name === "pause") actions.togglePause();
      else this[name]();
    }
  }

  /**
   * One control step: the command, recorded with the observation it answered, then
   * PushTEnv.step.
   */
  step() {
    const episode = this.episode;
    if (!episode || episode.done || this.paused) return;
    const { action, kind } = this.command();
    const now = this.now();
    if (this.pendingInputAt !== null) {
      this.latencies.push(now - this.pendingInputAt);
      this.latencyKinds.push(this.pendingKind);
      if (this.latencies.length > LOG_LIMIT) { this.latencies.shift(); this.latencyKinds.shift(); }
      this.pendingInputAt = null;
    }
    if (episode.startedAt === null) {
      if (kind === null) return; // the clock starts at the reader's first command
      episode.startedAt = now;
    }
    if (kind !== null) episode.kinds.add(kind);
    episode.observations.push(Array.from(this.sim.obs()));
    episode.actions.push(action);
    const { done, info } = this.sim.step(action);
    episode.pusher.push(this.sim.pusherXY());
    episode.block.push(this.sim.blockPose().slice(0, 2));
    this.host.onTrail(this.sim.pusherXY());
    if (done) this.endEpisode(info);
    this.host.onChange();
  }

  endEpisode(info = this.sim.info()) {
    const episode = this.episode;
    if (!episode || episode.done) return;
    const now = this.now();
    if (episode.pauseSince !== null) episode.pausedMs += now - episode.pauseSince;
    episode.pauseSince = null;
    episode.done = true;
    episode.endedAt = now;
    episode.success = info.success;
    episode.final_coverage = info.coverage;
    episode.final_pos_err = info.pos_err;
    this.host.onChange();
  }

  /**
   * Enter: keep the episode (ended here if still running) and go on to the next start.
   */
  keep() {
    const episode = this.episode;
    if (!episode || episode.actions.length === 0) {
      this.message = "Nothing recorded yet: give a command first (keys, pointer, finger or stick).";
      this.host.onChange();
      return;
    }
    this.endEpisode();
    const started = episode.startedAt ?? episode.endedAt;
    this.session.episodes.push({
      seed: episode.seed, start: episode.start, observations: episode.observations, actions: episode.actions,
      success: episode.success, final_coverage: episode.final_coverage, final_pos_err: episode.final_pos_err,
      paused_s: episode.pausedMs / 1000,
      duration_s: Math.max(0, episode.endedAt - started - episode.pausedMs) / 1000,
      input: inputOf(episode.kinds, this.lastKind), pusher: episode.pusher, block: episode.block,
    });
    this.message = "";
    this.save();
    this.startEpisode(this.nextIndex());
  }

  /**
   * Backspace or Delete: drop the episode (counted as discarded) and go on to the next
   * start.
   */
  discard() {
    if (this.episode && this.episode.actions.length > 0) {
      this.session.discarded += 1;
      this.save();
    }
    this.message = "";
    this.startEpisode(this.nextIndex());
  }

  /** R: drop the episode and start the same start again. */
  retry() {
    if (this.episode && this.episode.actions.length > 0) {
      this.session.retries += 1;
      this.save();
    }
    this.message = "";
    this.startEpisode(this.startIndex);
  }

  /**
   * Space (through the page's Pause button): the time paused is counted, not recorded.
   */
  setPaused(paused) {
    const episode = this.episode, now = this.now();
    this.paused = paused;
    if (!episode || episode.done || episode.startedAt === null) return;
    if (paused && episode.pauseSince === null) episode.pauseSince = now;
    if (!paused && episode.pauseSince !== null) {
      episode.pausedMs += now - episode.pauseSince;
      episode.pauseSince = null;
    }
  }

  // ---- input events (the page forwards them while recording)
  // ----------------------------
  /**
   * A keydown on the table: true if it was the recorder's (the page then prevents the
   * default).
   */
  keyDown(event, actions) {
    const key = event.key.toLowerCase();
    this.lastKind = "keys";
    if (key in MOVES) {
      if (!this.keysDown.has(key) && !event.repeat) this.noteInput(event);
      this.keysDown.add(key);
      return true;
    }
    if (event.repeat) return key === " " || key === "enter" || key === "backspace" || key === "delete" || key === "r";
    if (key === "r") this.retry();
    else if (key === " ") actions.togglePause();
    else if (key === "backspace" || key === "delete") this.discard();
    else if (key === "enter") this.keep();
    else return false;
    return true;
  }

  keyUp(event) {
    const key = event.key.toLowerCase();
    if (this.keysDown.delete(key)) this.noteInput(event);
  }

  releaseAll() {
    this.keysDown.clear();
    this.pointer = null;
  }

  pointerDown(event, target) {
    this.lastKind = event.pointerType === "touch" ? "touch" : "pointer";
    this.pointer = { target, kind: this.lastKind, id: event.pointerId };
    this.noteInput(event);
  }

  pointerMove(event, target) {
    if (!this.pointer || event.pointerId !== this.pointer.id) return;
    this.pointer.target = target;
    this.noteInput(event);
  }

  pointerUp(event) {
    if (this.pointer && event.pointerId === this.pointer.id) {
      this.pointer = null;
      this.noteInput(event);
    }
  }

  /**
   * The input-to-actuation clock starts at the event's own time stamp
   * (performance.now's clock).
   */
  noteInput(event) {
    if (this.pendingInputAt !== null) return;
    this.pendingKind = event.pointerType ? (event.pointerType === "touch" ? "touch" : "pointer") : "keys";
    const stamp = event && Number.isFinite(event.timeStamp) && event.timeStamp > 0 ? event.timeStamp : this.now();
    this.pendingInputAt = Math.min(stamp, this.now());
  }

  // ---- the session in the browser and as a file
  // ------------------------------------------
  save() {
    this.downloaded = false;
    const empty = this.session.episodes.length === 0 && this.session.discarded === 0;
    const refused = this.kept.write(empty ? null : storedText(this.session, this.config));
    if (refused) this.message = `This browser would not keep the session (${refused}): download it before you leave the page.`;
  }

  restore() {
    if (!this.kept.available) {
      this.message = "This browser keeps no session for this page: download it before you leave the page.";
      return;
    }
    const { text, refused } = this.kept.read();
    if (refused) {
      this.message = `This browser would not give back a kept session (${refused}).`;
      return;
    }
    const { session, problem } = readStored(text, this.config);
    if (problem) this.message = `Not restored: ${problem}; it stays in the browser until you keep or discard an episode.`;
    else if (session) {
      this.session = session;
      this.message = `Restored the session this browser kept: ${session.episodes.length} episode(s).`;
    }
  }

  file() { return sessionFile(this.session, this.config); }

  download(document) {
    saveJson(document, "zero2robot-pusht-demos.json", this.file());
    this.kept.write(null); // nothing kept, nothing to drop: either way the file has it
    this.downloaded = true;
    this.message = `Downloaded ${this.session.episodes.length} episode(s); this browser no longer keeps them ` +
      "(keep another episode and it keeps the whole session again).";
    this.host.onChange();
  }

  /**
   * "Discard session": every kept episode and the counts go, in the page and in the
   * browser.
   */
  clear() {
    this.session = { episodes: [], discarded: 0, retries: 0 };
    this.save();
    this.message = "Session discarded.";
    this.startEpisode(this.startIndex);
  }
}
