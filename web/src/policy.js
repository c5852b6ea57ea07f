// The chapter's exported policy on onnxruntime-web: tensor contract v1 of bc.py's export
// (input `obs` float32[batch, 10], raw observation; output `action` float32[batch, 2]).
// `ort` is passed in, so the page (wasm files served next to it) and the Node parity test
// (the same npm package) run this same code.

export async function loadPolicy(ort, modelBytesOrUrl) {
  const session = await ort.InferenceSession.create(modelBytesOrUrl, { executionProviders: ["wasm"] });
  for (const [names, name] of [[session.inputNames, "obs"], [session.outputNames, "action"]]) {
    if (!names.includes(name)) throw new Error(`policy: expected a tensor named ${name}, the model has ${names}`);
  }
  return {
    /** One observation (Float32Array) -> its action (Float32Array of 2). */
    async act(obs) {
      const result = await session.run({ obs: new ort.Tensor("float32", obs, [1, obs.length]) });
      return result.action.data;
    },
    release: () => session.release(),
  };
}
