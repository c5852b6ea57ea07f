// The page's playground: the chapter's policy drives PushT on MuJoCo (wasm) at 10 Hz, drawn
// top-down on a canvas; the reader drags the block (mouse or touch) or nudges it with the keys.
// The page shows the poster the build drew from a Python rollout of the same policy; the live
// playground (the two wasm builds and the policy) loads only when the reader presses Start, with
// a progress bar over its bytes. An episode is PushTEnv's: it ends on success or after
// MAX_STEPS control steps, says how it ended and offers the next start. A chunk policy (tensor
// contract v2) runs its chunks as the chapter's evaluation did (chunks.js), and the canvas draws
// the plan it committed to ahead of the pusher. A denoiser (denoiser-v1, chapter 1.3) samples
// several plans each time it plans (sampler.js): the canvas draws them all ahead of the pusher,
// faint, and the one it runs bold over them. In record mode, and on a teleop page (config
// mode "teleop": no policy at all, MuJoCo alone is loaded), the reader drives the pusher
// through recorder.js, and a teleop page measures the session as it grows (session_panel.js).
// On a dagger page (config mode "dagger", chapter 1.4) the scripted expert rides along the
// policy (dagger.js, expert.js): both actions are drawn as arrows from the pusher, their
// distance is read out, and the reader can take over and record corrections. Those
// modules load with the live table, and only on a dagger page.

import { controller, planPath } from "./chunks.js";
import { browserStorage } from "./kept.js";
import { loadPolicy } from "./policy.js";
import { PushT } from "./pusht.js";
import { Recorder } from "./recorder.js";
import { SessionPanel, currentFigures } from "./session_panel.js";
import { insidePolygon, insideT, tCorners } from "./tgeom.js";

const here = (path) => new URL(path, import.meta.url).href;
let ort = null; // onnxruntime-web, imported when the reader starts the playground
const NUDGE_M = 0.01; // arrow keys move the block 1 cm
const TURN_RAD = 0.1; // Q / E turn it 0.1 rad
const TICK_LOG = 5000;
const ARROW_STEPS = 2; // a dagger page's action arrows: as far as the action takes the pusher in 2 steps // control-step times kept for the loop's measurement (measure_loop.py)
const COLORS = { table: "#f4f3ee", target: "#3c9a48", block: "#d65a4a", pusher: "#3f66d6", region: "#6b6b6b", trail: "#3f66d6",
  plan: "#c05800", policyArrow: "#2e8b57", expertArrow: "#8a3ab9" };

async function fetchOk(url, as) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
  return response[as]();
}

class Playground {
  /** `Dagger`: dagger.js's DaggerMode on a dagger page, else null. */
  constructor(root, config, sim, policy, Dagger = null) {
    this.root = root;
    this.config = config;
    this.sim = sim;
    this.policy = policy;
    this.teleop = config.mode === "teleop"; // the reader drives; no policy is loaded
    this.dagger = Dagger && policy ? new Dagger(this) : null; // the expert rides along
    this.disagreement = root.querySelector(".z2r-pg-disagreement");
    this.correctionsLabel = root.querySelector(".z2r-pg-corrections");
    this.control = policy ? controller(policy, config.sampler) : null; // how the running policy's actions are executed
    this.planLine = null; // v2: where the newest chunk would take the pusher, from where it was planned
    this.planLines = null; // denoiser: where each chunk sampled with it would, the one run first
    this.drawnPlans = null; // what the last frame drew of them: {faint, bold}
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
    this.mode = this.teleop ? "record" : "policy"; // "record": the reader drives the pusher
    this.recorder = null; // recording: recorder.js, made when recording starts
    this.panel = this.teleop ? new SessionPanel(root, config) : null;
    this.tickStamps = []; // performance.now() at each control step (the loop's jitter)
    this.paused = false;
    this.busy = false;
    this.grab = null;
    this.trail = [];
    this.tickTimes = [];
    this.startIndex = 0;
    this.firstFrameMs = null;
    this.trace = null; // an array, while a test or measurement records each step's {obs, action}
    this.bindInput();
    this.updateLegend();
    this.resize();
    window.addEventListener("resize", () => this.resize());
    if (this.teleop) this.startRecording();
    else this.reset(config.first_start);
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
    this.startLabel.textContent = this.dagger
      ? `Start ${this.startIndex + 1} of ${starts.length}: reset seed ${start.seed} (a recording start, which no ` +
        "evaluation plays)"
      : `Start ${this.startIndex + 1} of ${starts.length}: evaluation seed ${start.seed} (${outcome} in the chapter's run)`;
    this.draw();
  }

  /** One control step: observation -> policy -> 50 physics steps -> draw. */
  async tick() {
    if (this.busy) return false;
    this.busy = true;
    try {
      const t0 = performance.now();
      if (this.mode === "record") {
        this.recorder.pollButtons(this);
        this.recorder.step();
        this.draw();
        return true;
      }
      if (this.ended) return false; // the episode is over: the reader picks the next start
      const from = this.sim.pusherXY(), planned = this.control.plannedAt, obs = this.sim.obs();
      let action = await this.control.act(obs);
      if (this.dagger) action = this.dagger.step(obs, action); // the reader's, while taken over
      if (this.trace) this.trace.push({ obs: Array.from(obs), action: Array.from(action) });
      if (this.control.plannedAt !== planned) {
        const env = this.config.env;
        this.planLine = planPath(from, this.control.plan, env.max_speed, env.control_hz);
        this.planLines = this.control.plans
          ? this.control.plans.map((chunk) => planPath(from, chunk, env.max_speed, env.control_hz)) : null;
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

  /** The control loop: one step every 1 / CONTROL_HZ s on a timer aimed at fixed times, so a late
   * step does not delay the ones after it (a step more than a period late starts the count anew). */
  run() {
    const period = 1000 / this.config.env.control_hz;
    let due = performance.now() + period;
    const loop = () => {
      const now = performance.now();
      if (this.paused && this.mode === "record") this.recorder.pollButtons(this); // Start resumes
      if (!this.paused) {
        this.tickStamps.push(now);
        if (this.tickStamps.length > TICK_LOG) this.tickStamps.shift();
        this.tick().catch((error) => this.fail(error));
      }
      due += period;
      if (due < now) due = now + period;
      this.timer = setTimeout(loop, Math.max(0, due - performance.now()));
    };
    this.timer = setTimeout(loop, period);
  }

  /** Stop the loop for good: a test then steps the table itself, one tick() at a time. */
  halt() {
    clearTimeout(this.timer);
    this.timer = null;
  }

  /** PushTEnv's episode is over (success, or MAX_STEPS): stop, say how it ended, offer the next start. */
  endPolicyEpisode(info) {
    const steps = this.sim.steps, seconds = (steps / this.config.env.control_hz).toFixed(1);
    this.ended = { success: info.success, steps };
    if (this.dagger) this.dagger.handBack(); // a take-over ends with its episode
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
    if (this.teleop) {
      this.status.textContent = this.status.dataset.live;
      this.status.dataset.running = "recording";
    } else if (this.mode === "record") {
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
    if (this.recorder) this.recorder.setPaused(this.paused);
    this.updateRecordStatus();
  }

  fail(error) {
    this.paused = true;
    this.readout.textContent = `The playground stopped: ${error.message}`;
  }

  // ---- recording the reader's own demonstrations ------------------------------------------
  setMode(mode) {
    this.mode = mode;
    this.recordPanel.hidden = mode !== "record";
    this.root.querySelector("[data-action=record]").textContent = mode === "record" ? "Stop recording" : "Record demos";
    if (mode === "record") this.startRecording();
    else {
      this.recorder.releaseAll();
      this.reset(this.startIndex);
    }
    this.updateRecordStatus();
    this.updateStatus();
    this.updateLegend();
  }

  /** The recorder (recorder.js) takes the table: its episode starts, a kept session is restored. */
  startRecording() {
    const host = { config: this.config, sim: this.sim, slug: this.root.dataset.slug,
      onChange: () => this.updateRecordStatus(), onTrail: (point) => this.trail.push(point) };
    if (this.recorder) this.recorder.startEpisode(this.recorder.startIndex);
    else this.recorder = new Recorder(host, browserStorage()); // null where refused: the recorder says so
    this.trail = [this.sim.pusherXY()];
    this.updateRecordStatus();
    this.draw();
  }

  updateRecordStatus() {
    const recorder = this.recorder;
    if (this.mode !== "record" || !recorder || !recorder.episode) return;
    const e = recorder.episode, env = this.config.env;
    if (e.actions.length === 0) this.trail = [this.sim.pusherXY()];
    this.startLabel.textContent = `Recording from start seed ${e.seed}`;
    const state = e.done ? `finished (${e.success ? "success" : "no success"}): keep it or discard it`
      : e.startedAt === null ? "waiting for your first command" : this.paused ? "paused" : "recording";
    const kept = recorder.session.episodes;
    let text = `Episode from seed ${e.seed}: ${e.actions.length} steps (${(e.actions.length / env.control_hz).toFixed(1)} ` +
      `of ${env.max_steps / env.control_hz} s), ${state}. `;
    if (this.teleop) {
      const m = currentFigures(recorder, this.config);
      text += `This episode so far: stall share ${m.stall_share.toFixed(3)}, pusher path ${m.pusher_path_m.toFixed(2)} m ` +
        `for a net ${m.pusher_net_m.toFixed(2)} m.`;
      this.panel.update(recorder);
    } else {
      text += `Kept so far: ${kept.length} episode(s), ${kept.reduce((n, k) => n + k.actions.length, 0)} steps.`;
      if (recorder.message) text += ` ${recorder.message}`;
      this.root.querySelector("[data-action=download]").disabled = kept.length === 0;
    }
    this.recordStatus.textContent = text;
    this.recordStatus.dataset.state = e.done ? "done" : e.startedAt === null ? "waiting" : "recording";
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
      const words = policy.contract.version === "v1" ? "" : ` (${chunkWords(policy.contract, this.config.sampler)})`;
      label.textContent = `Running your policy: ${file.name}${words}.`;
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
    this.control = controller(policy, this.config.sampler);
    this.planLine = null;
    this.planLines = null;
    this.updateLegend();
    this.draw();
  }

  /** A new episode (a reset, the reader's hand): a chunk policy plans again at its step 0. */
  newPolicyEpisode(placed = false) {
    if (!this.control) return;
    if (this.dagger) this.dagger.newEpisode(this.config.starts[this.startIndex].seed, placed);
    this.control.reset();
    this.planLine = null;
    this.planLines = null;
  }

  /** Under the canvas, for a chunk policy: what the dotted line ahead of the pusher is. */
  updateLegend() {
    if (!this.legend || !this.policy) return;
    const contract = this.policy.contract;
    this.legend.hidden = contract.version === "v1" || this.mode === "record";
    if (this.legend.hidden) return;
    const hz = this.config.env.control_hz;
    if (contract.version === "denoiser-v1") {
      const { plans, seed } = samplerOptions(this.config.sampler);
      this.legend.textContent = `Each time it plans, the policy samples ${plans} plans of ${contract.chunkSize} actions, ` +
        `each from its own Gaussian noise in ${contract.steps} Euler steps of the denoiser (one batched call per step). ` +
        `The faint orange lines are ${plans - 1} of them, drawn where they would take the pusher; the bold dotted one, a ` +
        `dot per control step (${1000 / hz} ms), is the one it runs: its first ${contract.nActionSteps} actions, then it ` +
        "plans again. Where the faint lines part around the block, the same observation drew plans that go both ways, as " +
        `the demonstrations did. The noise comes from a generator seeded with ${seed}: reload the page, make the same ` +
        "moves, and the same plans come back.";
      return;
    }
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
    const recording = () => this.mode === "record" && this.recorder;
    c.addEventListener("pointerdown", (event) => {
      if (recording()) {
        this.grab = { steer: true, id: event.pointerId };
        c.setPointerCapture(event.pointerId);
        c.focus({ preventScroll: true }); // the keys go on working after a click on the table
        this.recorder.pointerDown(event, this.toWorld(event));
        event.preventDefault();
        return;
      }
      if (this.dagger && this.mode === "policy" && this.dagger.pointerDown(event, this.toWorld(event))) {
        this.grab = { steer: true, dagger: true, id: event.pointerId }; // the reader drives the pusher
        c.setPointerCapture(event.pointerId);
        c.focus({ preventScroll: true });
        event.preventDefault();
        this.updateCorrections();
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
      if (this.grab.dagger) { this.dagger.pointerMove(event, this.toWorld(event)); return; }
      if (this.grab.steer) { if (recording()) this.recorder.pointerMove(event, this.toWorld(event)); return; }
      const [x, y] = this.toWorld(event);
      this.sim.placeBlock(x + this.grab.dx, y + this.grab.dy, this.sim.blockPose()[2]);
      this.draw();
    });
    const release = (event) => {
      if (this.grab && event.pointerId === this.grab.id) this.grab = null;
      if (recording()) this.recorder.pointerUp(event);
      else if (this.dagger) { this.dagger.pointerUp(event); this.updateCorrections(); }
    };
    c.addEventListener("pointerup", release);
    c.addEventListener("pointercancel", release);
    c.addEventListener("keyup", (event) => {
      if (recording()) this.recorder.keyUp(event);
      else if (this.dagger) this.dagger.keyUp(event);
    });
    c.addEventListener("blur", () => { if (recording()) this.recorder.releaseAll(); });
    c.addEventListener("keydown", (event) => {
      if (recording()) {
        if (this.recorder.keyDown(event, this)) event.preventDefault(); // Space and the arrows would scroll
        return;
      }
      if (this.dagger && this.dagger.keyDown(event)) { // T, and while taken over the pusher's keys
        event.preventDefault();
        this.updateCorrections();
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
    // A button the page lacks (a teleop page has no policy controls) is skipped; after a
    // recorder button the table takes the keys back.
    const on = (action, handler) => {
      const button = this.root.querySelector(`[data-action=${action}]`);
      if (button) button.addEventListener("click", handler);
    };
    const back = (handler) => () => { handler(); if (this.teleop) c.focus({ preventScroll: true }); };
    on("reset", () => (recording() ? this.recorder.retry() : this.reset(this.startIndex)));
    on("next", () => (recording() ? this.recorder.discard() : this.reset(this.startIndex + 1)));
    on("pause", back(() => this.togglePause()));
    on("record", () => this.setMode(this.mode === "record" ? "policy" : "record"));
    on("end", () => this.recorder.endEpisode());
    on("keep", back(() => this.recorder.keep()));
    on("discard", back(() => this.recorder.discard()));
    on("retry", back(() => this.recorder.retry()));
    on("download", () => this.recorder.download(document));
    on("clear", () => {
      const button = this.root.querySelector("[data-action=clear]");
      if (button.dataset.armed !== "true") { // a second press within the same view discards
        button.dataset.armed = "true";
        button.textContent = `Press again to discard ${this.recorder.session.episodes.length} episode(s)`;
        return;
      }
      button.dataset.armed = "false";
      button.textContent = "Discard session";
      this.recorder.clear();
    });
    const random = this.root.querySelector(".z2r-pg-random");
    if (random) random.addEventListener("change", () => { this.recorder.random = random.checked; });
    on("reference", () => this.useReferencePolicy());
    on("takeover", () => {
      if (this.dagger.taken) this.dagger.handBack();
      else this.dagger.takeOver("key");
      c.focus({ preventScroll: true }); // the keys drive the pusher now
      this.updateCorrections();
    });
    on("corrections", () => {
      this.dagger.download(document, this.policyName || `the chapter's policy (${this.config.run.name} run)`);
      this.updateCorrections();
    });
    on("clear-corrections", () => { this.dagger.clear(); this.updateCorrections(); });
    const file = this.root.querySelector(".z2r-pg-file");
    if (file) {
      file.addEventListener("change", (event) => {
        const [chosen] = event.target.files;
        if (chosen) this.usePolicyFile(chosen);
      });
    }
  }

  /** The reader's hand moved the block: a new episode starts from where it lies, as after a reset. */
  handPlaced() {
    this.sim.steps = 0;
    this.newPolicyEpisode(true);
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
    this.drawnPlans = null;
    this.drawnArrows = 0;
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
    if (this.dagger && this.dagger.last && this.mode === "policy") this.drawActions(s);
    if (this.planLine && this.mode !== "record") {
      const [ex, ey] = this.planLine[this.planLine.length - 1];
      this.label("plan", [ex, ey - 0.035], COLORS.plan);
    }
    const regionTop = Math.max(...this.config.coverage.polygon.map(([, y]) => y));
    this.label("demonstrated region", [0, Math.min(regionTop + 0.02, env.view_half - 0.01)], COLORS.region);
    this.updateReadout(pose);
    this.updateCorrections();
    if (this.firstFrameMs === null) this.firstFrameMs = performance.now();
  }

  /** The plan: a line from where the pusher was when it planned, a dot at each step's end; a
   * denoiser's other samples under it, faint, and the one it runs bold. */
  drawPlan(s) {
    const ctx = this.ctx, bold = this.planLines !== null;
    this.drawnPlans = { faint: 0, bold: 0 };
    if (bold) {
      ctx.strokeStyle = COLORS.plan;
      ctx.lineWidth = Math.max(1.5, s * 0.0025);
      ctx.globalAlpha = 0.4;
      for (const line of this.planLines.slice(1)) {
        this.path(line, false);
        ctx.stroke();
        this.drawnPlans.faint += 1;
      }
      ctx.globalAlpha = 1;
    }
    this.drawnPlans.bold = 1;
    ctx.strokeStyle = COLORS.plan;
    ctx.lineWidth = Math.max(bold ? 2.5 : 1.5, s * (bold ? 0.005 : 0.003));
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

  /** The policy's and the expert's action at the last state (and the reader's, taken over):
   * arrows from where the pusher was, each as far as that action takes it in ARROW_STEPS steps. */
  drawActions(s) {
    const { from, policy, expert, reader } = this.dagger.last, env = this.config.env;
    const reach = (ARROW_STEPS * env.max_speed) / env.control_hz, clip = (v) => Math.min(1, Math.max(-1, v));
    const arrows = [[policy, COLORS.policyArrow], [expert, COLORS.expertArrow]];
    if (reader) arrows.push([reader, COLORS.pusher]);
    const ctx = this.ctx;
    for (const [action, color] of arrows) {
      const to = [from[0] + reach * clip(action[0]), from[1] + reach * clip(action[1])];
      const [u0, v0] = this.toCanvas(from), [u1, v1] = this.toCanvas(to);
      ctx.strokeStyle = color;
      ctx.fillStyle = color;
      ctx.lineWidth = Math.max(2, s * 0.004);
      ctx.beginPath();
      ctx.moveTo(u0, v0);
      ctx.lineTo(u1, v1);
      ctx.stroke();
      const angle = Math.atan2(v1 - v0, u1 - u0), head = Math.max(6, s * 0.012);
      ctx.beginPath();
      ctx.moveTo(u1, v1);
      ctx.lineTo(u1 - head * Math.cos(angle - 0.45), v1 - head * Math.sin(angle - 0.45));
      ctx.lineTo(u1 - head * Math.cos(angle + 0.45), v1 - head * Math.sin(angle + 0.45));
      ctx.closePath();
      ctx.fill();
    }
    this.drawnArrows = arrows.length;
  }

  /** The dagger page's lines: the disagreement, what is recorded, the buttons' states. */
  updateCorrections() {
    if (!this.dagger) return;
    const d = this.dagger;
    if (this.disagreement) this.disagreement.textContent = d.describe();
    if (this.correctionsLabel) this.correctionsLabel.textContent = d.summary();
    const button = this.root.querySelector("[data-action=takeover]");
    if (button) {
      button.textContent = d.taken ? "Hand back (T)" : "Take over (T)";
      button.setAttribute("aria-pressed", String(Boolean(d.taken)));
    }
    const has = d.segments.length > 0 || (d.segment !== null && d.segment.actions.length > 0);
    for (const action of ["corrections", "clear-corrections"]) {
      const b = this.root.querySelector(`[data-action=${action}]`);
      if (b) b.disabled = !has;
    }
    this.status.dataset.taken = d.taken ? "reader" : "policy";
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
    const pose = this.sim.blockPose(), recorder = this.recorder;
    return { block: pose, pusher: this.sim.pusherXY(), time: this.sim.data.time, paused: this.paused,
      info: this.sim.info(), firstFrameMs: this.firstFrameMs, tickTimes: [...this.tickTimes], mode: this.mode,
      kept: recorder ? recorder.session.episodes.length : 0, discarded: recorder ? recorder.session.discarded : 0,
      policy: this.policy === null ? "none" : this.policy === this.referencePolicy ? "reference" : "reader",
      steps: this.sim.steps, ended: this.ended, running: this.status.dataset.running,
      contract: this.policy ? this.policy.contract : null, planLine: this.planLine, planLines: this.planLines,
      drawnPlans: this.drawnPlans,
      dagger: this.dagger ? { taken: this.dagger.taken, last: this.dagger.last, segments: this.dagger.segments.length,
        steps: this.dagger.steps(), pushing: this.dagger.expert.pushing, arrows: this.drawnArrows ?? 0 } : null,
      plannedAt: this.control ? this.control.plannedAt : null,
      episode: recorder && recorder.episode ? { seed: recorder.episode.seed, steps: recorder.episode.actions.length,
        done: recorder.episode.done, started: recorder.episode.startedAt !== null } : null };
  }
}

/** The sampler's options (config.sampler) with controller()'s defaults. */
function samplerOptions(options) {
  return { plans: 8, seed: 0, ...options };
}

/** "K actions at a time, n run before replanning" or "... temporal ensembling" (contract v2), or
 * how a denoiser plans (denoiser-v1). */
function chunkWords(contract, sampler) {
  if (contract.version === "denoiser-v1") {
    return `a denoiser: ${samplerOptions(sampler).plans} plans of ${contract.chunkSize} actions sampled in ` +
      `${contract.steps} Euler steps, ${contract.nActionSteps} actions of the first run before it plans again`;
  }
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
    // The bytes counted are the decoded ones (fetch unpacks what a compressing host sends), so
    // the words say "unpacked": the button's label is the compressed download.
    words.textContent = `Loading the live playground: ${Math.floor((100 * loaded) / bar.max)}%`
      + ` (${(loaded / 1e6).toFixed(1)} of ${(bar.max / 1e6).toFixed(1)} MB unpacked)`;
  };
  try {
    const configUrl = here(`./${root.dataset.slug}/config.json`);
    const teleop = root.classList.contains("z2r-pg-teleop"); // no policy: onnxruntime is not loaded
    const [{ default: loadMujoco }, ortModule, config] = await Promise.all([
      import("./vendor/mujoco.js"), teleop ? null : import("./vendor/ort.wasm.min.mjs"), fetchOk(configUrl, "json")]);
    const near = (path) => new URL(path, configUrl).href;
    if (teleop) {
      const mujocoReady = fetchCounted(here("./vendor/mujoco.wasm"), count).then((bytes) => loadMujoco({ wasmBinary: bytes }));
      const [mujoco, xmlBytes] = await Promise.all([mujocoReady, fetchCounted(near(config.model), () => {})]);
      await checkModel(xmlBytes, config.record.model_sha256);
      return show(root, config, new PushT(mujoco, new TextDecoder().decode(xmlBytes), config.env), null, startedAt);
    }
    ort = ortModule;
    ort.env.wasm.numThreads = 1; // single thread: no cross-origin isolation needed
    ort.env.wasm.wasmPaths = here("./vendor/");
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
    const daggerReady = config.mode === "dagger" ? import("./dagger.js").then((m) => m.DaggerMode) : null;
    const [mujoco, xml, policy, Dagger] = await Promise.all([mujocoReady, fetchOk(near(config.model), "text"), policyReady,
      daggerReady]);
    return show(root, config, new PushT(mujoco, xml, config.env), policy, startedAt, Dagger);
  } catch (error) {
    status.textContent = `The live playground could not start (${error.message}); the poster above is a recorded rollout.`;
    throw error;
  }
}

/** The live playground replaces the poster and its loop starts. */
function show(root, config, sim, policy, startedAt, Dagger = null) {
  root.querySelector(".z2r-pg-live").hidden = false;
  root.querySelector(".z2r-pg-poster").hidden = true;
  root.querySelector(".z2r-pg-starter").hidden = true;
  const playground = new Playground(root, config, sim, policy, Dagger);
  playground.startedAt = startedAt;
  window.z2rPlayground = playground;
  playground.run();
  return playground;
}

/** The session file names the model it was recorded on: the bytes loaded must be the build's. */
async function checkModel(bytes, expected) {
  if (!expected || !globalThis.crypto || !crypto.subtle) return; // no SubtleCrypto outside a secure context
  const digest = new Uint8Array(await crypto.subtle.digest("SHA-256", bytes));
  const hex = Array.from(digest, (b) => b.toString(16).padStart(2, "0")).join("");
  if (hex !== expected) throw new Error(`pusht.xml is not the model this page was built with (sha256 ${hex.slice(0, 12)}...)`);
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
