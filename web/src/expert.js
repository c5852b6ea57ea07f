// The scripted PushT expert (curriculum/common/envs/pusht/scripted_expert.py), operation
// by operation in float64, its action rounded to float32 once as the Python one is. Its
// one bit of memory is the phase (approaching or pushing); as in chapter 1.4's dagger.py
// (its `play` region), one expert rides along one episode, is shown every state the
// episode visits, in order, whoever drives, and starts afresh (approaching) at the
// episode's reset. Its constants are not restated here: the book build writes them from
// scripted_expert.py into config.json (`expert`), with PushTEnv's T geometry (`env`).
// Pure functions and one class, no DOM: the page and the Node parity test run this code.

/** numpy's (a + pi) % (2 pi) - pi: fmod, then the divisor added once to a negative remainder. */
function wrapAngle(a) {
  const period = 2 * Math.PI;
  let m = (a + Math.PI) % period;
  if (m < 0) m += period;
  return m - Math.PI;
}

/** numpy's float64 `a % b` for b > 0 (np.remainder): fmod, plus b if the sign differs. */
function remainder(a, b) {
  let m = a % b;
  if (m !== 0 && m < 0) m += b;
  return m;
}

const dot = (a, b) => a[0] * b[0] + a[1] * b[1];
const clip = (v, lo, hi) => Math.min(hi, Math.max(lo, v));

/** np.linspace(0, stop, num): i * (stop / (num - 1)), the last sample exactly stop. */
function linspace0(stop, num) {
  const step = stop / (num - 1), out = new Array(num);
  for (let i = 0; i < num; i++) out[i] = step === 0 ? (i / (num - 1)) * stop : i * step;
  out[num - 1] = stop;
  return out;
}

export class Expert {
  /** `expert`: config.json's `expert` (scripted_expert.py's constants); `env`: its `env`. */
  constructor(expert, env) {
    this.k = expert;
    this.rects = env.t_rects;
    this.radius = env.pusher_radius;
    this.reset();
  }

  reset() { this.pushing = false; }

  /** Distance from block-frame point p to the T (0 inside), as _distance_to_t_local. */
  distanceToT(px, py) {
    let best = Infinity;
    for (const [cx, cy, hw, hh] of this.rects) {
      const ox = Math.max(Math.abs(px - cx) - hw, 0), oy = Math.max(Math.abs(py - cy) - hh, 0);
      best = Math.min(best, Math.hypot(ox, oy));
    }
    return best;
  }

  /** first_touch: where the disk slid along the block-frame line first touches the T, or null. */
  firstTouch(point, dir) {
    const sweep = this.k.sweep;
    let previous = null;
    for (let i = 0; i < sweep.length; i++) {
      const gap = this.distanceToT(point[0] + sweep[i] * dir[0], point[1] + sweep[i] * dir[1]) - this.radius;
      if (gap <= 0) {
        if (i === 0) return null;
        const t = sweep[i - 1] + ((sweep[i] - sweep[i - 1]) * previous) / (previous - gap);
        return [point[0] + t * dir[0], point[1] + t * dir[1]];
      }
      previous = gap;
    }
    return null;
  }

  /** ScriptedExpert.plan: {contact, direction, depth, rotate}, world frame. */
  plan(obs) {
    const k = this.k;
    const block = [obs[2], obs[3]], yaw = Math.atan2(obs[4], obs[5]);
    const target = [obs[6], obs[7]], targetYaw = Math.atan2(obs[8], obs[9]);
    const toTarget = [target[0] - block[0], target[1] - block[1]];
    const distance = Math.hypot(toTarget[0], toTarget[1]);
    const turn = wrapAngle(targetYaw - yaw);
    const c = Math.cos(yaw), s = Math.sin(yaw);
    const toWorld = (v) => [c * v[0] - s * v[1], s * v[0] + c * v[1]];
    const toLocal = (v) => [c * v[0] + s * v[1], -s * v[0] + c * v[1]];
    let contact, direction, depth;
    const rotate = Math.abs(turn) > k.rotate_above || (distance < k.rotate_near && Math.abs(turn) > k.rotate_near_above);
    if (rotate) {
      const levers = k.levers[turn > 0 ? "1" : "-1"];
      let chosen = levers[0], bestScore = dot(toWorld(levers[0][1]), toTarget);
      for (const lever of levers.slice(1)) { // Python's max: the first of equal scores
        const score = dot(toWorld(lever[1]), toTarget);
        if (score > bestScore) { chosen = lever; bestScore = score; }
      }
      const offset = toWorld(chosen[0]);
      contact = [block[0] + offset[0], block[1] + offset[1]];
      direction = toWorld(chosen[1]);
      depth = Math.abs(turn) * k.rotate_depth_per_rad;
    } else {
      const dw = [toTarget[0] / distance, toTarget[1] / distance];
      const sideways = [-dw[1], dw[0]];
      const offset = clip(-k.steer_gain * turn, -k.steer_max, k.steer_max);
      const lineDir = toLocal(dw);
      let local = this.firstTouch(toLocal([offset * sideways[0], offset * sideways[1]]), lineDir);
      if (local === null) local = this.firstTouch([0, 0], lineDir);
      const world = toWorld(local);
      contact = [block[0] + world[0], block[1] + world[1]];
      direction = dw;
      depth = k.push_gain * distance;
    }
    return { contact, direction, depth: clip(depth, k.min_depth, k.push_depth_max), rotate };
  }

  /** ScriptedExpert.act: the action (2 numbers, float32 values) for obs; updates the phase. */
  act(obs) {
    const k = this.k;
    const pusher = [obs[0], obs[1]], block = [obs[2], obs[3]];
    const { contact, direction, depth } = this.plan(obs);
    const sideways = [-direction[1], direction[0]];
    const rel = [pusher[0] - contact[0], pusher[1] - contact[1]];
    const offLine = Math.abs(dot(rel, sideways));
    const behind = dot(rel, direction) < 0.01;
    if (this.pushing && (offLine > k.funnel_leave || !behind)) this.pushing = false;
    else if (!this.pushing && offLine < k.funnel_enter && behind) this.pushing = true;
    const waypoint = this.pushing
      ? [contact[0] + depth * direction[0], contact[1] + depth * direction[1]]
      : this.approachWaypoint(pusher, block, contact, direction);
    return this.velocityToward(pusher, waypoint);
  }

  approachWaypoint(pusher, block, contact, direction) {
    const k = this.k, R = k.detour_radius;
    const rel = [contact[0] - block[0], contact[1] - block[1]];
    const lateral = dot(rel, [-direction[1], direction[0]]);
    const along = dot(rel, direction);
    const back = -Math.sqrt(Math.max(R * R - lateral * lateral, 0));
    const entry = [contact[0] + (back - along) * direction[0], contact[1] + (back - along) * direction[1]];
    const pusherRel = [pusher[0] - block[0], pusher[1] - block[1]];
    const entryRel = [entry[0] - block[0], entry[1] - block[1]];
    if (!segmentCutsCircle(pusherRel, entryRel, R - 0.002)) return entry;
    const angleNow = Math.atan2(pusherRel[1], pusherRel[0]);
    const ccw = remainder(Math.atan2(entryRel[1], entryRel[0]) - angleNow, 2 * Math.PI);
    const cw = ccw - 2 * Math.PI;
    const ways = cw > -k.back_up ? [cw, ccw] : [ccw, cw];
    const open = ways.filter((way) => this.arcOnTable(block, angleNow, way));
    const sweep = (open.length ? open : ways)[0];
    const next = angleNow + Math.sign(sweep) * Math.min(Math.abs(sweep), k.step_reach / R);
    const lim = k.pusher_reach;
    return [clip(block[0] + R * Math.cos(next), -lim, lim), clip(block[1] + R * Math.sin(next), -lim, lim)];
  }

  arcOnTable(block, start, sweep) {
    const R = this.k.detour_radius, lim = this.k.pusher_reach;
    return linspace0(sweep, 24).every((d) => {
      const angle = start + d;
      return Math.abs(block[0] + R * Math.cos(angle)) <= lim && Math.abs(block[1] + R * Math.sin(angle)) <= lim;
    });
  }

  velocityToward(pusher, waypoint) {
    const reach = this.k.step_reach;
    let a = [(waypoint[0] - pusher[0]) / reach, (waypoint[1] - pusher[1]) / reach];
    const norm = Math.hypot(a[0], a[1]);
    if (norm > 1) a = [a[0] / norm, a[1] / norm];
    return [Math.fround(a[0]), Math.fround(a[1])];
  }
}

/** _segment_cuts_circle: does the segment a -> b (relative to the centre) pass inside? */
function segmentCutsCircle(a, b, radius) {
  const ab = [b[0] - a[0], b[1] - a[1]];
  const t = clip(-dot(a, ab) / Math.max(dot(ab, ab), 1e-12), 0, 1);
  return Math.hypot(a[0] + t * ab[0], a[1] + t * ab[1]) < radius;
}
