// Parity with Python: run web/src/expert.js on observation sequences Python recorded, for
// tests/web/test_expert_parity.py.
//
//   node web/test/expert.mjs INPUT.json OUTPUT.json
//
// INPUT: {expert, env (config.json's), episodes: [[obs, ...]], perturb?: {flip_at?: t,
//         expert?: {name: value}}}: each episode's observations in order, one expert per
//         episode, reset at its start (as dagger.py's play). perturb (the test's negative
//         controls): memoryless (the phase reset before every step, a wrong phase
//         wherever the memory matters), or constants overridden.
// OUTPUT: {actions: [[[a0, a1], ...]], pushing: [[bool, ...]], plans: [[{contact,
//          direction, depth}]], ms_per_act}.
import fs from "node:fs";
import { Expert } from "../src/expert.js";

const [inputPath, outputPath] = process.argv.slice(2);
const input = JSON.parse(fs.readFileSync(inputPath, "utf8"));
const perturb = input.perturb || {};
const expert = new Expert({ ...input.expert, ...(perturb.expert || {}) }, input.env);
const actions = [], pushing = [], plans = [];
let count = 0;
const t0 = performance.now();
for (const episode of input.episodes) {
  expert.reset();
  const a = [], p = [], q = [];
  episode.forEach((o) => {
    const obs = Float32Array.from(o);
    if (perturb.memoryless) expert.reset();
    q.push(expert.plan(obs));
    a.push(expert.act(obs));
    p.push(expert.pushing);
    count += 1;
  });
  actions.push(a); pushing.push(p); plans.push(q);
}
const ms = (performance.now() - t0) / count; // plan() and act() both: the page calls act() alone
fs.writeFileSync(outputPath, JSON.stringify({ actions, pushing, plans, ms_per_act: ms }));
