// The teleop page's session panel, redrawn after every control step and every keep,
// discard or retry: the totals, one row per kept episode, and a small map of where the
// kept episodes took the block, drawn over the expert demonstrations' region (the
// dashed outline, chapter 1.1's demo-coverage result). Every figure is session.js's,
// the Python definitions.

import { episodeMeasures, sessionTotals } from "./session.js";
import { tCorners } from "./tgeom.js";

const COLORS = { table: "#f4f3ee", region: "#6b6b6b", target: "#3c9a48", solved: "#d65a4a", failed: "#8a6d3b",
  current: "#3f66d6" };

const fixed = (v, n) => (Number.isFinite(v) ? v.toFixed(n) : "?");

export class SessionPanel {
  constructor(root, config) {
    this.root = root;
    this.config = config;
    this.summary = root.querySelector(".z2r-pg-session-summary");
    this.body = root.querySelector(".z2r-pg-episodes tbody");
    this.map = root.querySelector(".z2r-pg-map");
    this.download = root.querySelector("[data-action=download]");
    this.clear = root.querySelector("[data-action=clear]");
    this.shownRows = -1;
    this.totals = null;
  }

  /** The figures the panel shows, as numbers (what a test reads). */
  figures(recorder) {
    return sessionTotals(recorder.session, this.config.env, this.config.measures);
  }

  update(recorder) {
    const totals = this.figures(recorder);
    this.totals = totals;
    const { kept, successes, discarded, retries } = totals;
    this.summary.textContent = `Session: ${kept} episode(s) kept, ${successes} of them solved; ${discarded} ` +
      `discarded, ${retries} retried. Recording time ${fixed(totals.duration_s, 1)} s, paused ` +
      `${fixed(totals.paused_s, 1)} s. Over the ${totals.steps} kept steps: stall share ${fixed(totals.stall_share, 3)}, ` +
      `no-progress share ${fixed(totals.no_progress_share, 3)}; the pusher travelled ${fixed(totals.pusher_path_m, 2)} m ` +
      `for a net ${fixed(totals.pusher_net_m, 2)} m.` + (recorder.message ? ` ${recorder.message}` : "");
    this.summary.dataset.kept = String(kept);
    if (this.download) this.download.disabled = kept === 0;
    if (this.clear) this.clear.disabled = kept === 0 && discarded === 0;
    if (this.shownRows !== kept) this.rows(recorder.session.episodes, totals.episodes);
    this.drawMap(recorder);
  }

  rows(episodes, measures) {
    const doc = this.body.ownerDocument;
    this.body.replaceChildren(...episodes.map((e, i) => {
      const m = measures[i], row = doc.createElement("tr");
      const cells = [i + 1, e.seed, m.steps, e.success ? "solved" : "not solved", fixed(e.duration_s, 1),
        fixed(e.paused_s, 1), fixed(m.pusher_path_m, 2), fixed(m.pusher_net_m, 2), fixed(m.stall_share, 3),
        fixed(m.no_progress_share, 3), e.input];
      for (const value of cells) {
        const cell = doc.createElement("td");
        cell.textContent = String(value);
        row.appendChild(cell);
      }
      return row;
    }));
    this.shownRows = episodes.length;
  }

  drawMap(recorder) {
    const canvas = this.map;
    if (!canvas) return;
    const css = canvas.getBoundingClientRect().width || 240;
    const ratio = (typeof window !== "undefined" && window.devicePixelRatio) || 1;
    const size = Math.round(css * ratio);
    if (canvas.width !== size) { canvas.width = size; canvas.height = size; }
    const ctx = canvas.getContext("2d"), env = this.config.env, half = env.view_half, s = size / (2 * half);
    const at = ([x, y]) => [(x + half) * s, (half - y) * s];
    const line = (points, close) => {
      ctx.beginPath();
      points.forEach((p, i) => { const [u, v] = at(p); i ? ctx.lineTo(u, v) : ctx.moveTo(u, v); });
      if (close) ctx.closePath();
      ctx.stroke();
    };
    ctx.fillStyle = COLORS.table;
    ctx.fillRect(0, 0, size, size);
    ctx.lineWidth = Math.max(1, size / 240);
    ctx.setLineDash([size / 60, size / 90]);
    ctx.strokeStyle = COLORS.region;
    line(this.config.coverage.polygon, true);
    ctx.setLineDash([]);
    ctx.strokeStyle = COLORS.target;
    for (const rect of tCorners(env.t_rects, ...env.target_pose)) line(rect, true);
    const paths = recorder.session.episodes.map((e) => [e.block, e.success ? COLORS.solved : COLORS.failed]);
    if (recorder.episode && recorder.episode.actions.length) paths.push([recorder.episode.block, COLORS.current]);
    for (const [points, color] of paths) {
      ctx.strokeStyle = color;
      ctx.lineWidth = Math.max(1.5, size / 160);
      line(points, false);
      const [u, v] = at(points[0]);
      ctx.fillStyle = color;
      ctx.beginPath();
      ctx.arc(u, v, Math.max(2, size / 100), 0, 2 * Math.PI);
      ctx.fill();
    }
  }
}

/** The running episode's own figures, for the status line under the table. */
export function currentFigures(recorder, config) {
  const e = recorder.episode;
  if (!e) return null;
  return episodeMeasures(e.pusher, e.block, e.actions.length, config.env, config.measures);
}
