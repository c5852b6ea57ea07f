// T-block geometry: corners, the exact T-on-T overlap (coverage) and hit testing.
// Ported line for line from pusht_env.py (t_corners, _clip_convex, _t_overlap_area,
// coverage); the T's rectangles come from the config the build writes from T_RECTS.

export function tCorners(rects, x, y, yaw) {
  const c = Math.cos(yaw), s = Math.sin(yaw);
  return rects.map(([cx, cy, hw, hh]) => [
    [cx - hw, cy - hh], [cx + hw, cy - hh], [cx + hw, cy + hh], [cx - hw, cy + hh],
  ].map(([lx, ly]) => [lx * c + ly * -s + x, lx * s + ly * c + y]));
}

function polygonArea(points) {
  let sum = 0;
  for (let i = 0; i < points.length; i++) {
    const [x0, y0] = points[i], [x1, y1] = points[(i + 1) % points.length];
    sum += x0 * y1 - x1 * y0;
  }
  return 0.5 * Math.abs(sum);
}

// Sutherland-Hodgman, as in pusht_env._clip_convex (hand-written there too, for one area).
function clipConvex(subject, clip) {
  let output = subject;
  for (let k = 0; k < clip.length; k++) {
    const [ax, ay] = clip[k], [bx, by] = clip[(k + 1) % clip.length];
    const ex = bx - ax, ey = by - ay;
    const points = output;
    output = [];
    for (let j = 0; j < points.length; j++) {
      const [px, py] = points[j];
      const [qx, qy] = points[(j - 1 + points.length) % points.length];
      const sideP = ex * (py - ay) - ey * (px - ax);
      const sideQ = ex * (qy - ay) - ey * (qx - ax);
      if ((sideP >= 0) !== (sideQ >= 0)) {
        const t = sideQ / (sideQ - sideP);
        output.push([qx + t * (px - qx), qy + t * (py - qy)]);
      }
      if (sideP >= 0) output.push([px, py]);
    }
    if (output.length === 0) break;
  }
  return output;
}

export function tReach(rects) {
  return Math.max(...rects.map(([cx, cy, hw, hh]) => Math.hypot(Math.abs(cx) + hw, Math.abs(cy) + hh)));
}

export function coverage(rects, tArea, block, target) {
  if (Math.hypot(block[0] - target[0], block[1] - target[1]) >= 2 * tReach(rects)) return 0;
  let area = 0;
  for (const a of tCorners(rects, ...block)) {
    for (const b of tCorners(rects, ...target)) {
      const overlap = clipConvex(a, b);
      if (overlap.length >= 3) area += polygonArea(overlap);
    }
  }
  return Math.min(1, area / tArea);
}

/** Is world point (x, y) inside the T at `pose`? (for grabbing the block) */
export function insideT(rects, pose, x, y, margin = 0) {
  const [bx, by, yaw] = pose;
  const c = Math.cos(yaw), s = Math.sin(yaw);
  const dx = x - bx, dy = y - by;
  const lx = c * dx + s * dy, ly = -s * dx + c * dy;
  return rects.some(([cx, cy, hw, hh]) => Math.abs(lx - cx) <= hw + margin && Math.abs(ly - cy) <= hh + margin);
}

/** Is (x, y) inside the polygon (list of [x, y])? Even-odd rule. */
export function insidePolygon(polygon, x, y) {
  let inside = false;
  for (let i = 0, j = polygon.length - 1; i < polygon.length; j = i++) {
    const [xi, yi] = polygon[i], [xj, yj] = polygon[j];
    if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) inside = !inside;
  }
  return inside;
}
