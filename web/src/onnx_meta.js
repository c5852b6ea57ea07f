// The metadata_props of an ONNX file (ModelProto field 14: StringStringEntryProto key = 1,
// value = 2), read straight from the protobuf bytes. onnxruntime-web does not expose them, and
// a policy file must name its tensor contract (v1, v2 or denoiser-v1) and PushTEnv's observation layout
// before the page runs it (policyContract, below). Hand-written: a top-level wire-format walk
// of about thirty lines, rather than shipping protobufjs and the ONNX schema to the page for
// a few strings.

function varint(bytes, at) {
  let value = 0, shift = 0, byte;
  do {
    if (at >= bytes.length) throw new Error("truncated protobuf");
    byte = bytes[at++];
    value += (byte & 0x7f) * 2 ** shift;
    shift += 7;
  } while (byte & 0x80);
  return [value, at];
}

function fields(bytes) {
  const out = [];
  let at = 0;
  while (at < bytes.length) {
    let key;
    [key, at] = varint(bytes, at);
    const field = Math.floor(key / 8), wire = key & 7;
    if (wire === 0) { [, at] = varint(bytes, at); continue; }
    if (wire === 1) { at += 8; continue; }
    if (wire === 5) { at += 4; continue; }
    if (wire !== 2) throw new Error(`not an ONNX file (protobuf wire type ${wire})`);
    let length;
    [length, at] = varint(bytes, at);
    if (at + length > bytes.length) throw new Error("truncated protobuf");
    out.push([field, bytes.subarray(at, at + length)]);
    at += length;
  }
  return out;
}

/** {key: value} of an ONNX model's metadata_props; throws on bytes that are not protobuf. */
export function onnxMetadata(buffer) {
  const text = new TextDecoder();
  const props = {};
  for (const [field, body] of fields(new Uint8Array(buffer))) {
    if (field !== 14) continue;
    const entry = Object.fromEntries(fields(body).map(([f, b]) => [f, text.decode(b)]));
    props[entry[1] ?? ""] = entry[2] ?? "";
  }
  return props;
}

const V2_KEYS = ["zero2robot.chunk_size", "zero2robot.n_action_steps", "zero2robot.ensemble"];
const DENOISER = "denoiser-v1";
const DENOISER_KEYS = ["zero2robot.chunk_size", "zero2robot.steps", "zero2robot.n_action_steps", "zero2robot.act_min",
  "zero2robot.act_range"];
const CONTRACTS = ["v1", "v2", DENOISER];
const DECIMAL = /^[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$/i; // Python's repr(float) of a finite rate

/**
 * What the page needs to run a policy, from its metadata; throws one sentence on anything else.
 * v1 (curriculum/common/export_onnx.py): {version: "v1"}, one action per observation.
 * v2 (curriculum/common/export_chunks.py): {version: "v2", chunkSize: K, nActionSteps: n,
 * ensemble: m or null}, a chunk of K actions per observation, run as chunks.js says.
 * denoiser-v1 (curriculum/common/export_denoiser.py): {version: "denoiser-v1", chunkSize: K,
 * steps, nActionSteps: n, ensemble: null, actMin, actRange (2 float32 numbers each)}, one
 * denoising step, the loop run by sampler.js and its plans as chunks.js says.
 */
export function policyContract(meta, obsLayout) {
  const version = meta["zero2robot.tensor_contract"];
  if (!CONTRACTS.includes(version)) {
    const said = version === undefined ? "no tensor contract (zero2robot.tensor_contract)" : `tensor contract ${JSON.stringify(version)}`;
    throw new Error(`it declares ${said}; the playground runs v1, v2 or denoiser-v1`);
  }
  const layout = obsLayout.join(",");
  if (meta["zero2robot.obs_layout"] !== layout) {
    throw new Error(`its observation layout is ${JSON.stringify(meta["zero2robot.obs_layout"] ?? "not given")}, not ${layout}`);
  }
  if (version === "v1") return { version };
  const missing = (version === DENOISER ? DENOISER_KEYS : V2_KEYS).filter((key) => !(key in meta));
  if (missing.length) throw new Error(`tensor contract ${version} needs metadata ${missing.join(", ")}, which it lacks`);
  const whole = (key) => (/^\d+$/.test(meta[key]) ? Number(meta[key]) : NaN);
  const chunkSize = whole("zero2robot.chunk_size"), nActionSteps = whole("zero2robot.n_action_steps");
  if (!(chunkSize >= 1)) throw new Error(`its zero2robot.chunk_size ${JSON.stringify(meta["zero2robot.chunk_size"])} is not a whole number >= 1`);
  if (!(nActionSteps >= 1 && nActionSteps <= chunkSize)) {
    throw new Error(`its zero2robot.n_action_steps ${JSON.stringify(meta["zero2robot.n_action_steps"])} is not a whole number from 1 to its chunk size ${chunkSize}`);
  }
  if (version === DENOISER) return denoiserContract(meta, chunkSize, nActionSteps, whole("zero2robot.steps"));
  const rate = meta["zero2robot.ensemble"];
  if (rate !== "off" && !(DECIMAL.test(rate) && Number.isFinite(Number(rate)))) {
    throw new Error(`its zero2robot.ensemble ${JSON.stringify(rate)} is neither "off" nor a finite number`);
  }
  return { version, chunkSize, nActionSteps, ensemble: rate === "off" ? null : Number(rate) };
}

/** The rest of policyContract for denoiser-v1: the Euler steps and the two unscaling pairs. */
function denoiserContract(meta, chunkSize, nActionSteps, steps) {
  if (!(steps >= 1)) throw new Error(`its zero2robot.steps ${JSON.stringify(meta["zero2robot.steps"])} is not a whole number >= 1`);
  const pair = (key) => {
    const parts = meta[key].split(",");
    if (parts.length !== 2 || !parts.every((p) => DECIMAL.test(p.trim()) && Number.isFinite(Number(p)))) {
      throw new Error(`its ${key} ${JSON.stringify(meta[key])} is not two finite numbers, comma-separated`);
    }
    return parts.map((p) => Math.fround(Number(p))); // float32, as the program unscales
  };
  return { version: DENOISER, chunkSize, steps, nActionSteps, ensemble: null, actMin: pair("zero2robot.act_min"),
    actRange: pair("zero2robot.act_range") };
}
