// The page's playground: the chapter's policy drives PushT on MuJoCo (wasm) at 10 Hz, drawn
// top-down on a canvas; the reader drags the block (mouse or touch) or nudges it with the keys.
// Until everything has loaded (and with JS off) the page shows the poster the build drew from
// a Python rollout of the same policy.

import loadMujoco from "./vendor/mujoco.js";
import * as ort from "./vendor/ort.wasm.min.mjs";
import { loadPolicy } from "./policy.js";
import { PushT } from "./pusht.js";
import { insidePolygon, insideT, tCorners } from "./tgeom.js";

const here = (path) => new URL(path, import.meta.url).href;
const NUDGE_M = 0.01; // arrow keys move the block 1 cm
const TURN_RAD = 0.1; // Q / E turn it 0.1 rad
const COLORS = { table: "#f4f3ee", target: "#3c9a48", block: "#d65a4a", pusher: "#3f66d6", region: "#6b6b6b", trail: "#3f66d6" };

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
    this.canvas = root.querySelector("canvas");
    this.ctx = this.canvas.getContext("2d");
    this.readout = root.querySelector(".z2r-pg-readout");
    this.startLabel = root.querySelector(".z2r-pg-start");
    this.pauseButton = root.querySelector("[data-action=pause]");
    this.paused = false;
    this.busy = false;
    this.grab = null;
    this.trail = [];
    this.tickTimes = [];
    this.startIndex = 0;
    this.firstFrameMs = null;
    this.lastTick = null;
    this.bindInput();
    this.resize();
    window.addEventListener("resize", () => this.resize());
    this.reset(config.first_start);
  }

  // ---- episode and control ---------------------------------------------------------------
  reset(index) {
    const starts = this.config.starts;
    this.startIndex = ((index % starts.length) + starts.length) % starts.length;
    const start = starts[this.startIndex];
    this.sim.reset(start.start);
    this.trail = [this.sim.pusherXY()];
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
      const action = await this.policy.act(this.sim.obs());
      this.sim.step(action);
      this.trail.push(this.sim.pusherXY());
      if (this.trail.length > 300) this.trail.shift();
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

  // ---- the reader's hand -----------------------------------------------------------------
  bindInput() {
    const c = this.canvas;
    c.addEventListener("pointerdown", (event) => {
      const [x, y] = this.toWorld(event);
      const pose = this.sim.blockPose();
      if (!insideT(this.config.env.t_rects, pose, x, y, 0.01)) return;
      this.grab = { dx: pose[0] - x, dy: pose[1] - y, id: event.pointerId };
      c.setPointerCapture(event.pointerId);
      event.preventDefault();
    });
    c.addEventListener("pointermove", (event) => {
      if (!this.grab || event.pointerId !== this.grab.id) return;
      const [x, y] = this.toWorld(event);
      this.sim.placeBlock(x + this.grab.dx, y + this.grab.dy, this.sim.blockPose()[2]);
      this.draw();
    });
    const release = (event) => {
      if (this.grab && event.pointerId === this.grab.id) this.grab = null;
    };
    c.addEventListener("pointerup", release);
    c.addEventListener("pointercancel", release);
    c.addEventListener("keydown", (event) => {
      const moves = { ArrowLeft: [-NUDGE_M, 0, 0], ArrowRight: [NUDGE_M, 0, 0], ArrowUp: [0, NUDGE_M, 0],
        ArrowDown: [0, -NUDGE_M, 0], q: [0, 0, TURN_RAD], Q: [0, 0, TURN_RAD], e: [0, 0, -TURN_RAD], E: [0, 0, -TURN_RAD] };
      const move = moves[event.key];
      if (!move) return;
      event.preventDefault(); // the arrows would scroll the page
      const [x, y, yaw] = this.sim.blockPose();
      this.sim.placeBlock(x + move[0], y + move[1], yaw + move[2]);
      this.draw();
    });
    this.root.querySelector("[data-action=reset]").addEventListener("click", () => this.reset(this.startIndex));
    this.root.querySelector("[data-action=next]").addEventListener("click", () => this.reset(this.startIndex + 1));
    this.pauseButton.addEventListener("click", () => this.togglePause());
  }

  // ---- drawing ---------------------------------------------------------------------------
  resize() {
    const css = this.canvas.getBoundingClientRect().width || 480;
    const ratio = window.devicePixelRatio || 1;
    this.canvas.width = Math.round(css * ratio);
    this.canvas.height = Math.round(css * ratio);
    this.draw();
  }

  scale() { return this.canvas.width / (2 * this.config.env.table_half); }

  toCanvas([x, y]) {
    const h = this.config.env.table_half, s = this.scale();
    return [(x + h) * s, (h - y) * s];
  }

  toWorld(event) {
    const rect = this.canvas.getBoundingClientRect();
    const h = this.config.env.table_half, w = 2 * h;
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
    ctx.font = `${Math.round(this.canvas.width / 36)}px sans-serif`;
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
    const regionTop = Math.max(...this.config.coverage.polygon.map(([, y]) => y));
    this.label("demonstrated region", [0, Math.min(regionTop + 0.02, env.table_half - 0.01)], COLORS.region);
    this.updateReadout(pose);
    if (this.firstFrameMs === null) this.firstFrameMs = performance.now();
  }

  updateReadout(pose) {
    const info = this.sim.info();
    const inside = insidePolygon(this.config.coverage.polygon, pose[0], pose[1]);
    this.readout.textContent = [
      `pos_err ${(info.pos_err * 100).toFixed(1)} cm`,
      `yaw_err ${info.yaw_err.toFixed(2)} rad`,
      `success ${info.success ? "yes" : "no"}`,
      `block ${inside ? "inside" : "outside"} the demonstrated region`,
      `t = ${this.sim.data.time.toFixed(1)} s`,
    ].join(" · ");
  }

  /** What a test or benchmark reads. */
  snapshot() {
    const pose = this.sim.blockPose();
    return { block: pose, pusher: this.sim.pusherXY(), time: this.sim.data.time, paused: this.paused,
      info: this.sim.info(), firstFrameMs: this.firstFrameMs, tickTimes: [...this.tickTimes] };
  }
}

async function main() {
  const root = document.querySelector(".z2r-playground");
  if (!root) return;
  const status = root.querySelector(".z2r-pg-status");
  try {
    ort.env.wasm.numThreads = 1; // single thread: no cross-origin isolation needed
    ort.env.wasm.wasmPaths = here("./vendor/");
    const configUrl = here(`./${root.dataset.slug}/config.json`);
    const mujocoLoading = loadMujoco(); // the two wasm builds download and compile side by side
    const config = await fetchOk(configUrl, "json");
    const near = (path) => new URL(path, configUrl).href;
    const policyLoading = loadPolicy(ort, near(config.policy));
    const [mujoco, xml] = await Promise.all([mujocoLoading, fetchOk(near(config.model), "text")]);
    const sim = new PushT(mujoco, xml, config.env);
    const policy = await policyLoading;
    root.querySelector(".z2r-pg-live").hidden = false;
    root.querySelector(".z2r-pg-poster").hidden = true;
    status.textContent = status.dataset.live;
    const playground = new Playground(root, config, sim, policy);
    window.z2rPlayground = playground;
    playground.run();
  } catch (error) {
    status.textContent = `The live playground could not start (${error.message}); the poster above is a recorded rollout.`;
    throw error;
  }
}

window.z2rPlaygroundReady = main();
