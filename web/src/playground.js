// The page's playground: the chapter's policy drives PushT on MuJoCo (wasm) at 10 Hz, drawn
// top-down on a canvas; the reader drags the block (mouse or touch) or nudges it with the keys.
// The page shows the poster the build drew from a Python rollout of the same policy; the live
// playground (the two wasm builds and the policy) loads only when the reader presses Start, with
// a progress bar over its bytes. An episode is PushTEnv's: it ends on success or after
// MAX_STEPS control steps, says how it ended and offers the next start. A chunk policy (tensor
// contract v2) runs its chunks as the chapter's evaluation did (chunks.js), and the canvas draws
// the plan it committed to ahead of the pusher.

import { controller, planPath } from "./chunks.js";
import { loadPolicy } from "./policy.js";
import { PushT } from "./pusht.js";
import { insidePolygon, insideT, tCorners } from "./tgeom.js";

const here = (path) => new URL(path, import.meta.url).href;
let ort = null; // onnxruntime-web, imported when the reader starts the playground
const NUDGE_M = 0.01; // arrow keys move the block 1 cm
const TURN_RAD = 0.1; // Q / E turn it 0.1 rad
const COMMAND_REACH_M = 0.05; // recording: the pointer this far from the pusher asks for full speed
const COLORS = { table: "#f4f3ee", target: "#3c9a48", block: "#d65a4a", pusher: "#3f66d6", region: "#6b6b6b", trail: "#3f66d6",
  plan: "#c05800" };

async function fetchOk(url, as) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
  return response[as]();
}

class Playground {
  constructor(root, config, sim, policy) {
    this.root = root;
    this.config = config;
    this.sim = sim;
    this.policy = policy;
    this.control = controller(policy); // how the running policy's actions are executed
    this.planLine = null; // v2: where the newest chunk would take the pusher, from where it was planned
    this.canvas = root.querySelector("canvas");
    this.ctx = this.canvas.getContext("2d");
    this.readout = root.querySelector(".z2r-pg-readout");
    this.startLabel = root.querySelector(".z2r-pg-start");
    this.pauseButton = root.querySelector("[data-action=pause]");
    this.policyLabel = root.querySelector(".z2r-pg-policy");
    this.recordPanel = root.querySelector(".z2r-pg-record");
    this.recordStatus = root.querySelector(".z2r-pg-record-status");
    this.status = root.querySelector(".z2r-pg-status");
    this.episodeLabel = root.querySelector(".z2r-pg-episode");
    this.legend = root.querySelector(".z2r-pg-legend");
    this.ended = null; // the policy's episode, once over: {success, steps}
    this.policyName = null; // the file name of the reader's own policy, while it runs
    this.referencePolicy = policy;
    this.mode = "policy"; // or "record": the reader drives the pusher
    this.pointerTarget = null; // recording: where the held pointer asks the pusher to go
    this.keysDown = new Set();
    this.episode = null; // recording: the episode under way, or finished and awaiting keep/discard
    this.kept = [];
    this.recordIndex = 0;
    this.paused = false;
    this.busy = false;
    this.grab = null;
    this.trail = [];
    this.tickTimes = [];
    this.startIndex = 0;
    this.firstFrameMs = null;
    this.lastTick = null;
    this.bindInput();
    this.updateLegend();
    this.resize();
    window.addEventListener("resize", () => this.resize());
    this.reset(config.first_start);
    this.updateStatus();
  }

  // ---- episode and control ---------------------------------------------------------------
  reset(index) {
    const starts = this.config.starts;
    this.startIndex = ((index % starts.length) + starts.length) % starts.length;
    const start = starts[this.startIndex];
    this.sim.reset(start.start);
    this.trail = [this.sim.pusherXY()];
    this.newPolicyEpisode();
    this.ended = null;
    this.episodeLabel.textContent = "";
    const outcome = start.python_success ? "solved" : "not solved";
    this.startLabel.textContent = `Start ${this.startIndex + 1} of ${starts.length}: evaluation seed ${start.seed} (${outcome} in the chapter's run)`;
    this.draw();
  }

  /** One control step: observation -> policy -> 50 physics steps -> draw. */
  async tick() {
    if (this.busy) return false;
    this.busy = true;
    try {
      const t0 = performance.now();
      if (this.mode === "record") {
        this.recordStep();
        return true;
      }
      if (this.ended) return false; // the episode is over: the reader picks the next start
      const from = this.sim.pusherXY(), planned = this.control.plannedAt;
      const action = await this.control.act(this.sim.obs());
      if (this.control.plannedAt !== planned) {
        const env = this.config.env;
        this.planLine = planPath(from, this.control.plan, env.max_speed, env.control_hz);
      }
      const { done, info } = this.sim.step(action);
      this.trail.push(this.sim.pusherXY());
      if (this.trail.length > 300) this.trail.shift();
      if (done) this.endPolicyEpisode(info);
      this.draw();
      this.tickTimes.push(performance.now() - t0);
      if (this.tickTimes.length > 2000) this.tickTimes.shift();
      return true;
    } finally {
      this.busy = false;
    }
  }

  run() {
    const period = 1000 / this.config.env.control_hz;
    const frame = (now) => {
      if (!this.paused && (this.lastTick === null || now - this.lastTick >= period)) {
        this.lastTick = now;
        this.tick().catch((error) => this.fail(error));
      }
      requestAnimationFrame(frame);
    };
    requestAnimationFrame(frame);
  }

  /** PushTEnv's episode is over (success, or MAX_STEPS): stop, say how it ended, offer the next start. */
  endPolicyEpisode(info) {
    const steps = this.sim.steps, seconds = (steps / this.config.env.control_hz).toFixed(1);
    this.ended = { success: info.success, steps };
    this.episodeLabel.textContent = info.success
      ? `Episode over: success after ${steps} control steps (${seconds} s), the block is on the target.`
      : `Episode over: the time limit, ${steps} control steps (${seconds} s), without success; ` +
        `the block is ${(info.pos_err * 100).toFixed(1)} cm from the target.`;
    this.episodeLabel.textContent += " Press Next start for the next one, or Reset to watch this one again.";
    this.episodeLabel.dataset.outcome = info.success ? "success" : "time-limit";
  }

  /** The status line says what is running: the chapter's policy, the reader's own, or the reader. */
  updateStatus() {
    const rate = this.status.dataset.live;
    if (this.mode === "record") {
      this.status.textContent = "Recording: you drive the pusher, and no policy is running. Each episode ends on " +
        `success or after ${this.config.env.max_steps / this.config.env.control_hz} s, as in PushTEnv.`;
      this.status.dataset.running = "recording";
    } else if (this.policy !== this.referencePolicy) {
      this.status.textContent = `Live: your own policy, ${this.policyName}, drives PushT on MuJoCo in your browser, ` +
        `${this.config.env.control_hz} times a second; the chapter's policy is not running.`;
      this.status.dataset.running = "reader";
    } else {
      this.status.textContent = rate;
      this.status.dataset.running = "reference";
    }
  }

  togglePause() {
    this.paused = !this.paused;
    this.pauseButton.textContent = this.paused ? "Resume" : "Pause";
    this.pauseButton.setAttribute("aria-pressed", String(this.paused));
    this.lastTick = null;
  }

  fail(error) {
    this.paused = true;
    this.readout.textContent = `The playground stopped: ${error.message}`;
  }

  // ---- recording the reader's own demonstrations ------------------------------------------
  setMode(mode) {
    this.mode = mode;
    this.pointerTarget = null;
    this.recordPanel.hidden = mode !== "record";
    this.root.querySelector("[data-action=record]").textContent = mode === "record" ? "Stop recording" : "Record demos";
    if (mode === "record") this.startEpisode();
    else this.reset(this.startIndex);
    this.updateRecordStatus();
    this.updateStatus();
    this.updateLegend();
  }

  startEpisode() {
    const starts = this.config.record.starts;
    const start = starts[this.recordIndex % starts.length];
    this.sim.reset(start.start);
    this.trail = [this.sim.pusherXY()];
    this.episode = { seed: start.seed, start: start.start, observations: [], actions: [], done: false };
    this.startLabel.textContent = `Recording from start seed ${start.seed}`;
    this.draw();
  }

  /** The command as PushTEnv applies it: each component clipped to [-1, 1]. */
  currentAction() {
    const keys = this.keysDown;
    const fromKeys = [(keys.has("ArrowRight") ? 1 : 0) - (keys.has("ArrowLeft") ? 1 : 0),
      (keys.has("ArrowUp") ? 1 : 0) - (keys.has("ArrowDown") ? 1 : 0)];
    let raw = [0, 0];
    if (keys.size) raw = fromKeys;
    else if (this.pointerTarget) {
      const [x, y] = this.pointerTarget, [px, py] = this.sim.pusherXY();
      raw = [(x - px) / COMMAND_REACH_M, (y - py) / COMMAND_REACH_M];
    }
    return raw.map((a) => Math.min(1, Math.max(-1, a)));
  }

  recordStep() {
    const episode = this.episode;
    if (!episode || episode.done) return;
    const action = this.currentAction();
    episode.observations.push(Array.from(this.sim.obs()));
    episode.actions.push(action);
    const { done, info } = this.sim.step(action);
    this.trail.push(this.sim.pusherXY());
    if (done) this.endEpisode(info);
    this.draw();
    this.updateRecordStatus();
  }

  endEpisode(info = this.sim.info()) {
    const episode = this.episode;
    if (!episode || episode.done) return;
    episode.done = true;
    episode.success = info.success;
    episode.final_coverage = info.coverage;
    episode.final_pos_err = info.pos_err;
    this.updateRecordStatus();
  }

  keepOrDiscard(keep) {
    const episode = this.episode;
    if (!episode) return;
    if (!episode.done) this.endEpisode();
    if (keep && episode.actions.length > 0) {
      const { done, ...kept } = episode;
      this.kept.push(kept);
    }
    this.recordIndex += 1;
    this.startEpisode();
    this.updateRecordStatus();
  }

  demosFile() {
    const { schema, version } = this.config.record;
    return { schema, version, control_hz: this.config.env.control_hz, obs_layout: this.config.env.obs_layout,
      act_layout: this.config.env.act_layout, episodes: this.kept };
  }

  download() {
    const blob = new Blob([JSON.stringify(this.demosFile())], { type: "application/json" });
    const link = document.createElement("a");
    link.href = URL.createObjectURL(blob);
    link.download = "zero2robot-pusht-demos.json";
    document.body.appendChild(link);
    link.click();
    link.remove();
    setTimeout(() => URL.revokeObjectURL(link.href), 1000);
  }

  updateRecordStatus() {
    if (this.mode !== "record" || !this.episode) return;
    const e = this.episode;
    const state = e.done ? `finished (${e.success ? "success" : "no success"}): keep it or discard it` : "recording";
    this.recordStatus.textContent = `Episode from seed ${e.seed}: ${e.actions.length} steps, ${state}. ` +
      `Kept so far: ${this.kept.length} episode(s), ${this.kept.reduce((n, k) => n + k.actions.length, 0)} steps.`;
    this.root.querySelector("[data-action=download]").disabled = this.kept.length === 0;
  }

  // ---- a policy file of the reader's ------------------------------------------------------
  async usePolicyFile(file) {
    const label = this.policyLabel;
    try {
      const policy = await loadPolicy(ort, new Uint8Array(await file.arrayBuffer()), this.config.env.obs_layout);
      const probe = await policy.run(this.sim.obs());
      if (!Array.from(probe).every(Number.isFinite)) {
        throw new Error(`for this table's observation it answered ${Array.from(probe)}, not finite numbers`);
      }
      this.setPolicy(policy);
      this.policyName = file.name;
      label.textContent = `Running your policy: ${file.name}${policy.contract.version === "v2" ? ` (${chunkWords(policy.contract)})` : ""}.`;
      label.dataset.policy = "reader";
    } catch (error) {
      label.textContent = `${file.name} is not a policy this page can run: ${error.message}. ` +
        `${this.policy === this.referencePolicy ? "The chapter's policy" : "The policy before it"} keeps running.`;
      label.dataset.policy = this.policy === this.referencePolicy ? "reference" : "reader";
    }
    this.updateStatus();
  }

  useReferencePolicy() {
    this.setPolicy(this.referencePolicy);
    this.policyLabel.textContent = this.policyLabel.dataset.reference;
    this.policyLabel.dataset.policy = "reference";
    this.updateStatus();
  }

  /** Another policy takes over: its chunks start afresh from this step. */
  setPolicy(policy) {
    this.policy = policy;
    this.control = controller(policy);
    this.planLine = null;
    this.updateLegend();
    this.draw();
  }

  /** A new episode (a reset, the reader's hand): a chunk policy plans again at its step 0. */
  newPolicyEpisode() {
    this.control.reset();
    this.planLine = null;
  }

  /** Under the canvas, for a chunk policy: what the dotted line ahead of the pusher is. */
  updateLegend() {
    const contract = this.policy.contract;
    this.legend.hidden = contract.version !== "v2" || this.mode === "record";
    if (this.legend.hidden) return;
    const hz = this.config.env.control_hz;
    const rule = contract.ensemble === null
      ? `It runs the first ${contract.nActionSteps} of them open loop, then plans again; the line changes when it does.`
      : `It plans again every step and runs the average of the last ${contract.chunkSize} chunks' entries for that step ` +
        `(temporal ensembling, rate m = ${contract.ensemble}); the line is the newest chunk.`;
    this.legend.textContent = `The orange dotted line ahead of the pusher is the plan: the ${contract.chunkSize} actions ` +
      `the policy predicted at once, drawn where they would take the pusher, one dot per control step ` +
      `(${1000 / hz} ms). ${rule}`;
  }

  // ---- the reader's hand -----------------------------------------------------------------
  bindInput() {
    const c = this.canvas;
    const steer = (event) => { this.pointerTarget = this.toWorld(event); }; // read again at every step
    c.addEventListener("pointerdown", (event) => {
      if (this.mode === "record") {
        this.grab = { steer: true, id: event.pointerId };
        c.setPointerCapture(event.pointerId);
        steer(event);
        event.preventDefault();
        return;
      }
      const [x, y] = this.toWorld(event);
      const pose = this.sim.blockPose();
      if (!insideT(this.config.env.t_rects, pose, x, y, 0.01)) return;
      this.grab = { dx: pose[0] - x, dy: pose[1] - y, id: event.pointerId };
      this.handPlaced();
      c.setPointerCapture(event.pointerId);
      event.preventDefault();
    });
    c.addEventListener("pointermove", (event) => {
      if (!this.grab || event.pointerId !== this.grab.id) return;
      if (this.grab.steer) { steer(event); return; }
      const [x, y] = this.toWorld(event);
      this.sim.placeBlock(x + this.grab.dx, y + this.grab.dy, this.sim.blockPose()[2]);
      this.draw();
    });
    const release = (event) => {
      if (this.grab && event.pointerId === this.grab.id) this.grab = null;
      this.pointerTarget = null;
    };
    c.addEventListener("pointerup", release);
    c.addEventListener("pointercancel", release);
    c.addEventListener("keyup", (event) => this.keysDown.delete(event.key));
    c.addEventListener("blur", () => this.keysDown.clear());
    c.addEventListener("keydown", (event) => {
      if (this.mode === "record") {
        if (event.key.startsWith("Arrow")) {
          this.keysDown.add(event.key);
          event.preventDefault();
        }
        return;
      }
      const moves = { ArrowLeft: [-NUDGE_M, 0, 0], ArrowRight: [NUDGE_M, 0, 0], ArrowUp: [0, NUDGE_M, 0],
        ArrowDown: [0, -NUDGE_M, 0], q: [0, 0, TURN_RAD], Q: [0, 0, TURN_RAD], e: [0, 0, -TURN_RAD], E: [0, 0, -TURN_RAD] };
      const move = moves[event.key];
      if (!move) return;
      event.preventDefault(); // the arrows would scroll the page
      const [x, y, yaw] = this.sim.blockPose();
      this.handPlaced();
      this.sim.placeBlock(x + move[0], y + move[1], yaw + move[2]);
      this.draw();
    });
    this.root.querySelector("[data-action=reset]").addEventListener("click", () =>
      (this.mode === "record" ? this.startEpisode() : this.reset(this.startIndex)));
    this.root.querySelector("[data-action=next]").addEventListener("click", () =>
      (this.mode === "record" ? this.keepOrDiscard(false) : this.reset(this.startIndex + 1)));
    this.pauseButton.addEventListener("click", () => this.togglePause());
    const on = (action, handler) => this.root.querySelector(`[data-action=${action}]`).addEventListener("click", handler);
    on("record", () => this.setMode(this.mode === "record" ? "policy" : "record"));
    on("end", () => this.endEpisode());
    on("keep", () => this.keepOrDiscard(true));
    on("discard", () => this.keepOrDiscard(false));
    on("download", () => this.download());
    on("reference", () => this.useReferencePolicy());
    this.root.querySelector(".z2r-pg-file").addEventListener("change", (event) => {
      const [file] = event.target.files;
      if (file) this.usePolicyFile(file);
    });
  }

  /** The reader's hand moved the block: a new episode starts from where it lies, as after a reset. */
  handPlaced() {
    this.sim.steps = 0;
    this.newPolicyEpisode();
    this.ended = null;
    this.episodeLabel.textContent = "";
  }

  // ---- drawing ---------------------------------------------------------------------------
  resize() {
    const css = this.canvas.getBoundingClientRect().width || 480;
    const ratio = window.devicePixelRatio || 1;
    this.canvas.width = Math.round(css * ratio);
    this.canvas.height = Math.round(css * ratio);
    this.draw();
  }

  // The drawn table is everywhere the physics can put the block (config.env.view_half).
  scale() { return this.canvas.width / (2 * this.config.env.view_half); }

  toCanvas([x, y]) {
    const h = this.config.env.view_half, s = this.scale();
    return [(x + h) * s, (h - y) * s];
  }

  toWorld(event) {
    const rect = this.canvas.getBoundingClientRect();
    const h = this.config.env.view_half, w = 2 * h;
    return [((event.clientX - rect.left) / rect.width) * w - h, h - ((event.clientY - rect.top) / rect.height) * w];
  }

  path(points, close = true) {
    const ctx = this.ctx;
    ctx.beginPath();
    points.forEach((p, i) => { const [u, v] = this.toCanvas(p); i ? ctx.lineTo(u, v) : ctx.moveTo(u, v); });
    if (close) ctx.closePath();
  }

  label(text, [x, y], color) {
    const ctx = this.ctx, [u, v] = this.toCanvas([x, y]);
    const ratio = window.devicePixelRatio || 1; // labels at least 12 CSS px, as on a phone
    ctx.font = `${Math.round(Math.max(this.canvas.width / 36, 12 * ratio))}px sans-serif`;
    ctx.textAlign = "center";
    ctx.lineWidth = Math.max(2, this.canvas.width / 160);
    ctx.strokeStyle = COLORS.table; // a halo keeps a label readable over the block
    ctx.strokeText(text, u, v);
    ctx.fillStyle = color;
    ctx.fillText(text, u, v);
  }

  draw() {
    const ctx = this.ctx, env = this.config.env, s = this.scale();
    ctx.fillStyle = COLORS.table;
    ctx.fillRect(0, 0, this.canvas.width, this.canvas.height);
    ctx.lineWidth = Math.max(1, s * 0.003);
    ctx.setLineDash([s * 0.012, s * 0.008]);
    ctx.strokeStyle = COLORS.region;
    this.path(this.config.coverage.polygon);
    ctx.stroke();
    ctx.setLineDash([]);
    for (const rect of tCorners(env.t_rects, ...env.target_pose)) {
      ctx.strokeStyle = COLORS.target;
      this.path(rect);
      ctx.stroke();
    }
    ctx.strokeStyle = COLORS.trail;
    ctx.globalAlpha = 0.35;
    this.path(this.trail, false);
    ctx.stroke();
    ctx.globalAlpha = 1;
    if (this.planLine && this.mode !== "record") this.drawPlan(s);
    const pose = this.sim.blockPose();
    ctx.fillStyle = COLORS.block;
    for (const rect of tCorners(env.t_rects, ...pose)) { this.path(rect); ctx.fill(); }
    const [px, py] = this.sim.pusherXY();
    const [u, v] = this.toCanvas([px, py]);
    ctx.fillStyle = COLORS.pusher;
    ctx.beginPath();
    ctx.arc(u, v, env.pusher_radius * s, 0, 2 * Math.PI);
    ctx.fill();
    this.label("target", [env.target_pose[0], env.target_pose[1] - 0.16], COLORS.target);
    this.label("T-block", [pose[0], pose[1] + 0.1], COLORS.block);
    this.label("pusher", [px, py + 0.03], COLORS.pusher);
    if (this.planLine && this.mode !== "record") {
      const [ex, ey] = this.planLine[this.planLine.length - 1];
      this.label("plan", [ex, ey - 0.035], COLORS.plan);
    }
    const regionTop = Math.max(...this.config.coverage.polygon.map(([, y]) => y));
    this.label("demonstrated region", [0, Math.min(regionTop + 0.02, env.view_half - 0.01)], COLORS.region);
    this.updateReadout(pose);
    if (this.firstFrameMs === null) this.firstFrameMs = performance.now();
  }

  /** The plan: a line from where the pusher was when it planned, a dot at each step's end. */
  drawPlan(s) {
    const ctx = this.ctx;
    ctx.strokeStyle = COLORS.plan;
    ctx.lineWidth = Math.max(1.5, s * 0.003);
    ctx.setLineDash([s * 0.006, s * 0.004]);
    this.path(this.planLine, false);
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = COLORS.plan;
    for (const point of this.planLine.slice(1)) {
      const [u, v] = this.toCanvas(point);
      ctx.beginPath();
      ctx.arc(u, v, Math.max(3, s * 0.005), 0, 2 * Math.PI);
      ctx.fill();
    }
  }

  updateReadout(pose) {
    const info = this.sim.info();
    const inside = insidePolygon(this.config.coverage.polygon, pose[0], pose[1]);
    this.readout.textContent = [
      `pos_err ${(info.pos_err * 100).toFixed(1)} cm`,
      `yaw_err ${info.yaw_err.toFixed(2)} rad`,
      `success ${info.success ? "yes" : "no"}`,
      `block ${inside ? "inside" : "outside"} the demonstrated region`,
      `t = ${(this.sim.steps / this.config.env.control_hz).toFixed(1)} s of ${this.config.env.max_steps / this.config.env.control_hz} s`,
    ].join(" · ");
  }

  /** What a test or benchmark reads. */
  snapshot() {
    const pose = this.sim.blockPose();
    return { block: pose, pusher: this.sim.pusherXY(), time: this.sim.data.time, paused: this.paused,
      info: this.sim.info(), firstFrameMs: this.firstFrameMs, tickTimes: [...this.tickTimes], mode: this.mode,
      kept: this.kept.length, policy: this.policy === this.referencePolicy ? "reference" : "reader",
      steps: this.sim.steps, ended: this.ended, running: this.status.dataset.running,
      contract: this.policy.contract, planLine: this.planLine, plannedAt: this.control.plannedAt };
  }
}

/** "K actions at a time, n run before replanning" or "... temporal ensembling" (contract v2). */
function chunkWords(contract) {
  return contract.ensemble === null
    ? `a chunk of ${contract.chunkSize} actions, ${contract.nActionSteps} run before it plans again`
    : `a chunk of ${contract.chunkSize} actions every step, temporally ensembled with m = ${contract.ensemble}`;
}

/** The bytes of URL, counting each chunk into onBytes as it arrives (the progress bar). */
async function fetchCounted(url, onBytes) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
  const reader = response.body.getReader();
  const chunks = [];
  for (;;) {
    const { done, value } = await reader.read();
    if (done) break;
    chunks.push(value);
    onBytes(value.length);
  }
  return new Uint8Array(await new Blob(chunks).arrayBuffer());
}

async function start(root) {
  const status = root.querySelector(".z2r-pg-status");
  const starter = root.querySelector(".z2r-pg-starter");
  const bar = starter.querySelector("progress"), words = starter.querySelector(".z2r-pg-progress");
  const startedAt = performance.now();
  starter.querySelector("[data-action=start]").disabled = true;
  bar.hidden = false;
  const total = Number(root.dataset.bytes);
  let loaded = 0;
  const count = (n) => {
    loaded += n;
    bar.value = loaded;
    bar.max = Math.max(total, loaded);
    words.textContent = `Loading the live playground: ${(loaded / 1e6).toFixed(1)} of ${(bar.max / 1e6).toFixed(1)} MB`;
  };
  try {
    const configUrl = here(`./${root.dataset.slug}/config.json`);
    const [{ default: loadMujoco }, ortModule, config] = await Promise.all([
      import("./vendor/mujoco.js"), import("./vendor/ort.wasm.min.mjs"), fetchOk(configUrl, "json")]);
    ort = ortModule;
    ort.env.wasm.numThreads = 1; // single thread: no cross-origin isolation needed
    ort.env.wasm.wasmPaths = here("./vendor/");
    const near = (path) => new URL(path, configUrl).href;
    // Each engine compiles as soon as its own bytes are in, while the other's still arrive; the
    // loaders get the bytes (wasmBinary), so nothing is fetched twice.
    const mujocoReady = fetchCounted(here("./vendor/mujoco.wasm"), count)
      .then((bytes) => loadMujoco({ wasmBinary: bytes }));
    const policyReady = Promise.all([fetchCounted(here("./vendor/ort-wasm-simd-threaded.wasm"), count),
      fetchCounted(near(config.policy), count)]).then(([wasm, policyBytes]) => {
      ort.env.wasm.wasmBinary = wasm;
      return loadPolicy(ort, policyBytes, config.env.obs_layout).catch((error) => {
        throw new Error(`the chapter's policy file is not one this page can run: ${error.message}`);
      });
    });
    const [mujoco, xml, policy] = await Promise.all([mujocoReady, fetchOk(near(config.model), "text"), policyReady]);
    const sim = new PushT(mujoco, xml, config.env);
    root.querySelector(".z2r-pg-live").hidden = false;
    root.querySelector(".z2r-pg-poster").hidden = true;
    starter.hidden = true;
    const playground = new Playground(root, config, sim, policy);
    playground.startedAt = startedAt;
    window.z2rPlayground = playground;
    playground.run();
    return playground;
  } catch (error) {
    status.textContent = `The live playground could not start (${error.message}); the poster above is a recorded rollout.`;
    throw error;
  }
}

function main() {
  const root = document.querySelector(".z2r-playground");
  if (!root) return;
  const starter = root.querySelector(".z2r-pg-starter");
  starter.hidden = false; // with JS off it stays hidden: the poster is the whole playground
  let started = null;
  // window.z2rPlaygroundStart() is what the button does; tests and the benchmark call it too.
  window.z2rPlaygroundStart = () => (started ??= start(root));
  starter.querySelector("[data-action=start]").addEventListener("click", () => {
    window.z2rPlaygroundStart().catch(() => {}); // the status line says what failed
  });
}

main();
