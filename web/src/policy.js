// The chapter's exported policy on onnxruntime-web, under its tensor contract (onnx_meta.js):
// input `obs` float32[batch, 10], the raw observation; output `action` float32[batch, 2] (v1,
// bc.py's export) or float32[batch, K, 2] (v2, a chunk of K actions, chunking.py's export).
// `ort` is passed in, so the page (wasm files served next to it) and the Node parity test
// (the same npm package) run this same code.

import { onnxMetadata, policyContract } from "./onnx_meta.js";

/** The policy in `bytes` (an ONNX file) with its contract; throws one sentence if the page cannot run it. */
export async function loadPolicy(ort, bytes, obsLayout) {
  const contract = policyContract(onnxMetadata(bytes), obsLayout);
  const session = await ort.InferenceSession.create(bytes, { executionProviders: ["wasm"] });
  for (const [names, name] of [[session.inputNames, "obs"], [session.outputNames, "action"]]) {
    if (!names.includes(name)) throw new Error(`policy: expected a tensor named ${name}, the model has ${names}`);
  }
  const expected = contract.version === "v1" ? [1, 2] : [1, contract.chunkSize, 2];
  const run = async (obs) => {
    const { action } = await session.run({ obs: new ort.Tensor("float32", obs, [1, obs.length]) });
    if (action.dims.join() !== expected.join()) {
      throw new Error(`it answers an action of shape [${action.dims}], not [${expected}] as tensor contract ${contract.version} says`);
    }
    return action.data;
  };
  return {
    contract,
    /** One observation (Float32Array) -> v1: its action (2 numbers); v2: its chunk (K x 2, row-major). */
    run,
    release: () => session.release(),
  };
}
