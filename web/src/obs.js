// The policy's observation, built from MuJoCo's state exactly as PushTEnv._obs builds it
// (curriculum/common/envs/pusht/pusht_env.py). The layout is not restated here: the build
// writes PushTEnv.OBS_LAYOUT into the playground's config, and this module fills each named
// slot, refusing a name it does not know, so a change to the Python layout cannot pass silently.

const SLOTS = {
  pusher_x: (s) => s.pusherX,
  pusher_y: (s) => s.pusherY,
  block_x: (s) => s.blockX,
  block_y: (s) => s.blockY,
  block_sin_yaw: (s) => Math.sin(s.blockYaw),
  block_cos_yaw: (s) => Math.cos(s.blockYaw),
  target_x: (s) => s.targetX,
  target_y: (s) => s.targetY,
  target_sin_yaw: (s) => Math.sin(s.targetYaw),
  target_cos_yaw: (s) => Math.cos(s.targetYaw),
};

/** Check a layout (list of slot names) once; returns the slot readers in order. */
export function compileLayout(layout) {
  return layout.map((name) => {
    if (!(name in SLOTS)) throw new Error(`observation layout: unknown slot ${JSON.stringify(name)}`);
    return SLOTS[name];
  });
}

/**
 * Float32Array observation for `scene` = {pusherX, pusherY, blockX, blockY, blockYaw,
 * targetX, targetY, targetYaw} (metres, radians). Values are computed in float64 and
 * rounded to float32 once, as numpy does with dtype=float32.
 */
export function observation(readers, scene) {
  const obs = new Float32Array(readers.length);
  readers.forEach((read, i) => { obs[i] = read(scene); });
  return obs;
}
