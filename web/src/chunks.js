// Running a policy step by step, exactly as the chapter's evaluation ran it.
// Tensor contract v1: one action per observation, every step.
// Tensor contract v2 (chunks of K actions), the rollout rule of chunking.py (its `rollout`
// region): without ensembling, plan when t % n == 0 and run the plan's entry t % n; with
// ensembling rate m, plan every step, keep the last K chunks, and run the weighted mean of each
// chunk's entry for step t, chunk j (0 the oldest) weighted exp(-m * j). t counts the control
// steps of the episode, from 0; reset() starts a new one.
// A denoiser (denoiser-v1, diffusion.py's receding horizon): plan when t % n == 0 as above, but
// a plan is sampled (sampler.js): `plans` chunks at once from the controller's noise stream
// (gaussian(seed), drawn from for the whole page session, so the same presses give the same
// plans), the first of them run and the others kept to be drawn beside it.

import { gaussian } from "./sampler.js";

/** A controller for `policy` (policy.js): act(obs) -> the action to send this step. A denoiser
 * samples `plans` plans each time it plans, its noise from gaussian(`seed`). */
export function controller(policy, { plans = 8, seed = 0 } = {}) {
  const { contract } = policy;
  const sampled = contract.version === "denoiser-v1";
  const noise = sampled ? gaussian(seed) : null;
  let t = 0, recent = [];
  const self = {
    contract,
    plan: null, // v2 and denoiser: the newest chunk (the one run), as [[a0, a1] x K]
    plans: null, // denoiser: every chunk sampled at that step, the one run first
    plannedAt: null, // the step it was planned at
    reset() { t = 0; recent = []; self.plan = null; self.plans = null; self.plannedAt = null; },
    async act(obs) {
      if (contract.version === "v1") { t += 1; return Array.from(await policy.run(obs)); }
      const { chunkSize: K, nActionSteps: n, ensemble: m } = contract;
      if (m !== null || t % n === 0) {
        let chunk;
        if (sampled) {
          self.plans = await policy.sample(obs, noise.draw(plans * K * 2), plans);
          chunk = self.plans[0];
        } else {
          const flat = await policy.run(obs);
          chunk = Array.from({ length: K }, (_, k) => [flat[2 * k], flat[2 * k + 1]]);
        }
        recent = [...recent, chunk].slice(-K);
        self.plan = chunk;
        self.plannedAt = t;
      }
      let action;
      if (m === null) action = [...recent[recent.length - 1][t % n]];
      else { // chunk j of L was planned L - 1 - j steps ago: its entry for step t
        const L = recent.length, sum = [0, 0];
        let total = 0;
        recent.forEach((chunk, j) => {
          const w = Math.exp(-m * j);
          sum[0] += w * chunk[L - 1 - j][0];
          sum[1] += w * chunk[L - 1 - j][1];
          total += w;
        });
        action = [sum[0] / total, sum[1] / total];
      }
      t += 1;
      return action;
    },
  };
  return self;
}

/** Where `chunk` would take the pusher from `from`: from, then from + reach * the running sum of
 * the actions, each clipped to [-1, 1] as PushTEnv clips it (reach: full speed for one step). */
export function planPath(from, chunk, maxSpeed, controlHz) {
  const reach = maxSpeed / controlHz, clip = (a) => Math.min(1, Math.max(-1, a));
  const path = [[from[0], from[1]]], sum = [0, 0];
  for (const [ax, ay] of chunk) {
    sum[0] += clip(ax);
    sum[1] += clip(ay);
    path.push([from[0] + reach * sum[0], from[1] + reach * sum[1]]);
  }
  return path;
}
