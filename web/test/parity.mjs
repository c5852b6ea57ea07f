// Parity with Python: run the playground's own modules (pusht.js, obs.js, policy.js) in Node on
// states Python hands over, and write what JavaScript computes, for tests/web/test_playground_parity.py.
//
//   node web/test/parity.mjs INPUT.json OUTPUT.json
//
// INPUT: {xml, env, policy, cases: [{state, action}], obs_inputs: [[10 floats]],
//         free_runs: [{start, actions}], resets: [start]} (state: mjSTATE_INTEGRATION numbers; xml, policy: paths).
// OUTPUT: {after: [state after one control step], obs: [obs of each case's state],
//          info: [info of each case's state], actions: [policy(obs_inputs[i])],
//          free_runs: [[state after each step]], resets: [state after reset(start)]}.
import fs from "node:fs";
import loadMujoco from "@mujoco/mujoco";
import * as ort from "onnxruntime-web";
import { loadPolicy } from "../src/policy.js";
import { PushT } from "../src/pusht.js";

const [inputPath, outputPath] = process.argv.slice(2);
const input = JSON.parse(fs.readFileSync(inputPath, "utf8"));
const mujoco = await loadMujoco();
const sim = new PushT(mujoco, fs.readFileSync(input.xml, "utf8"), input.env);

const after = [], obs = [], info = [];
for (const { state, action } of input.cases) {
  sim.setState(state);
  obs.push(Array.from(sim.obs()));
  info.push(sim.info());
  sim.step(action);
  after.push(Array.from(sim.getState()));
}

const freeRuns = input.free_runs.map(({ start, actions }) => {
  sim.reset(start);
  return actions.map((action) => { sim.step(action); return Array.from(sim.getState()); });
});

const resets = input.resets.map((start) => { sim.reset(start); return Array.from(sim.getState()); });

ort.env.wasm.numThreads = 1;
const policy = await loadPolicy(ort, fs.readFileSync(input.policy), input.env.obs_layout);
const actions = [];
for (const o of input.obs_inputs) actions.push(Array.from(await policy.run(Float32Array.from(o))));

fs.writeFileSync(outputPath, JSON.stringify({ after, obs, info, actions, free_runs: freeRuns, resets }));
sim.delete();
