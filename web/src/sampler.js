// Chapter 1.3's sampler in the page: a denoiser file (tensor contract denoiser-v1,
// curriculum/common/export_denoiser.py) holds one denoising step, (obs, x, t) -> velocity, and
// the page runs the loop as diffusion.py's `sample` does: x from Gaussian noise at t = 0, then
// `steps` Euler steps x += velocity(obs, x, i / steps) / steps, then x clipped to [-1, 1] and
// unscaled to raw actions, (x + 1) / 2 * act_range + act_min. Every operation is rounded to
// float32 (Math.fround), as torch computes it in float32, so the same noise gives the same
// chunk. The noise comes from gaussian(seed): a seeded stream, so a page session is
// reproducible; book/_ext/playground_contract.py's Gaussian is its twin in Python.

const MASK = 0x100000000; // 2 ** 32

/** murmur3's 32-bit finaliser: spreads a seed over all 32 bits (the generator's start). */
function mix32(value) {
  let z = value >>> 0;
  z = Math.imul(z ^ (z >>> 16), 0x85ebca6b);
  z = Math.imul(z ^ (z >>> 13), 0xc2b2ae35);
  return (z ^ (z >>> 16)) >>> 0;
}

/**
 * A stream of standard normal draws from a whole-number `seed`: Marsaglia's xorshift128 for
 * uniforms in (0, 1), (u + 0.5) / 2^32, and Box–Muller for pairs of normals,
 * sqrt(-2 ln u1) * (cos, sin)(2 pi u2), the first of each pair returned first.
 */
export function gaussian(seed) {
  const state = [1, 2, 3, 4].map((k) => mix32((seed >>> 0) + Math.imul(k, 0x9e3779b9)));
  if (state.every((word) => word === 0)) state[3] = 1; // xorshift128 never leaves all zeros
  let spare = null;
  const uniform = () => {
    const [x, , , w] = state;
    const t = (x ^ (x << 11)) >>> 0;
    state[0] = state[1];
    state[1] = state[2];
    state[2] = w;
    state[3] = (w ^ (w >>> 19) ^ t ^ (t >>> 8)) >>> 0;
    return (state[3] + 0.5) / MASK;
  };
  const next = () => {
    if (spare !== null) { const z = spare; spare = null; return z; }
    const radius = Math.sqrt(-2 * Math.log(uniform())), angle = 2 * Math.PI * uniform();
    spare = radius * Math.sin(angle);
    return radius * Math.cos(angle);
  };
  return {
    next,
    /** A Float32Array of `length` draws, in order (plan, step, axis for a batch of chunks). */
    draw(length) { return Float32Array.from({ length }, next); },
  };
}

/**
 * `count` plans for one observation: `velocity(obs, x, t, count)` is the denoiser on a batch
 * (obs repeated count times), `noise` a Float32Array of count * K * 2 draws, `contract` the
 * file's (onnx_meta.js: chunkSize, steps, actMin, actRange). One batched call per Euler step.
 * Returns the raw chunks, [[[a0, a1] x K] x count].
 */
export async function sampleChunks(velocity, contract, obs, noise, count) {
  const { chunkSize: K, steps, actMin, actRange } = contract;
  const f = Math.fround, width = K * 2;
  if (noise.length !== count * width) throw new Error(`${count} plans need ${count * width} noise draws, not ${noise.length}`);
  const batch = new Float32Array(count * obs.length);
  for (let b = 0; b < count; b++) batch.set(obs, b * obs.length);
  let x = Float32Array.from(noise);
  for (let i = 0; i < steps; i++) {
    const t = new Float32Array(count).fill(i / steps);
    const v = await velocity(batch, x, t, count);
    const next = new Float32Array(x.length);
    for (let j = 0; j < x.length; j++) next[j] = f(x[j] + f(v[j] / steps));
    x = next;
  }
  const unscale = (value, axis) => {
    const clipped = Math.min(1, Math.max(-1, value));
    return f(f(f(f(clipped + 1) / 2) * actRange[axis]) + actMin[axis]);
  };
  return Array.from({ length: count }, (_, b) =>
    Array.from({ length: K }, (_, k) => [0, 1].map((axis) => unscale(x[b * width + 2 * k + axis], axis))));
}
