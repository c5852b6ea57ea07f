// The chapter's exported policy on onnxruntime-web, under its tensor contract (onnx_meta.js):
// input `obs` float32[batch, 10], the raw observation; output `action` float32[batch, 2] (v1,
// bc.py's export) or float32[batch, K, 2] (v2, a chunk of K actions, chunking.py's export).
// A denoiser (denoiser-v1, diffusion.py's export) takes `obs`, the noisy chunk `x`
// float32[batch, K, 2] and the time `t` float32[batch], and answers `velocity`
// float32[batch, K, 2]; sampler.js runs its loop. `ort` is passed in, so the page (wasm files
// served next to it) and the Node parity test (the same npm package) run this same code.

import { onnxMetadata, policyContract } from "./onnx_meta.js";
import { gaussian, sampleChunks } from "./sampler.js";

const TENSORS = { // the contract's input and output names
  v1: [["obs"], ["action"]], v2: [["obs"], ["action"]], "denoiser-v1": [["obs", "x", "t"], ["velocity"]] };

/** The policy in `bytes` (an ONNX file) with its contract; throws one sentence if the page cannot run it. */
export async function loadPolicy(ort, bytes, obsLayout) {
  const contract = policyContract(onnxMetadata(bytes), obsLayout);
  const session = await ort.InferenceSession.create(bytes, { executionProviders: ["wasm"] });
  const [inputs, outputs] = TENSORS[contract.version];
  for (const [names, wanted] of [[session.inputNames, inputs], [session.outputNames, outputs]]) {
    for (const name of wanted) {
      if (!names.includes(name)) throw new Error(`policy: expected a tensor named ${name}, the model has ${names}`);
    }
  }
  const shapeCheck = (tensor, expected, what) => {
    if (tensor.dims.join() !== expected.join()) {
      throw new Error(`it answers ${what} of shape [${tensor.dims}], not [${expected}] as tensor contract ${contract.version} says`);
    }
    return tensor.data;
  };
  if (contract.version === "denoiser-v1") return denoiser(ort, session, contract, shapeCheck);
  const expected = contract.version === "v1" ? [1, 2] : [1, contract.chunkSize, 2];
  const run = async (obs) => {
    const { action } = await session.run({ obs: new ort.Tensor("float32", obs, [1, obs.length]) });
    return shapeCheck(action, expected, "an action");
  };
  return {
    contract,
    /** One observation (Float32Array) -> v1: its action (2 numbers); v2: its chunk (K x 2, row-major). */
    run,
    release: () => session.release(),
  };
}

function denoiser(ort, session, contract, shapeCheck) {
  const K = contract.chunkSize;
  /** The denoising step on a batch of `count`: obs (count x 10), x (count x K x 2), t (count). */
  const velocity = async (obs, x, t, count) => {
    const { velocity: v } = await session.run({
      obs: new ort.Tensor("float32", obs, [count, obs.length / count]),
      x: new ort.Tensor("float32", x, [count, K, 2]),
      t: new ort.Tensor("float32", t, [count]) });
    return shapeCheck(v, [count, K, 2], "a velocity");
  };
  const sample = (obs, noise, count) => sampleChunks(velocity, contract, obs, noise, count);
  return {
    contract,
    velocity,
    /** `count` plans for one observation from `noise` (count x K x 2 draws): [[[a0, a1] x K] x count]. */
    sample,
    /** One plan from the first draws of gaussian(0), flat (K x 2): what a check of the file runs. */
    run: async (obs) => Float32Array.from((await sample(obs, gaussian(0).draw(K * 2), 1))[0].flat()),
    release: () => session.release(),
  };
}
