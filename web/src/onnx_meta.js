// The metadata_props of an ONNX file (ModelProto field 14: StringStringEntryProto key = 1,
// value = 2), read straight from the protobuf bytes. onnxruntime-web does not expose them, and
// a policy file must name its tensor contract (v1 or v2) and PushTEnv's observation layout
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
const DECIMAL = /^[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$/i; // Python's repr(float) of a finite rate

/**
 * What the page needs to run a policy, from its metadata; throws one sentence on anything else.
 * v1 (curriculum/common/export_onnx.py): {version: "v1"}, one action per observation.
 * v2 (curriculum/common/export_chunks.py): {version: "v2", chunkSize: K, nActionSteps: n,
 * ensemble: m or null}, a chunk of K actions per observation, run as chunks.js says.
 */
export function policyContract(meta, obsLayout) {
  const version = meta["zero2robot.tensor_contract"];
  if (version !== "v1" && version !== "v2") {
    const said = version === undefined ? "no tensor contract (zero2robot.tensor_contract)" : `tensor contract ${JSON.stringify(version)}`;
    throw new Error(`it declares ${said}; the playground runs v1 or v2`);
  }
  const layout = obsLayout.join(",");
  if (meta["zero2robot.obs_layout"] !== layout) {
    throw new Error(`its observation layout is ${JSON.stringify(meta["zero2robot.obs_layout"] ?? "not given")}, not ${layout}`);
  }
  if (version === "v1") return { version };
  const missing = V2_KEYS.filter((key) => !(key in meta));
  if (missing.length) throw new Error(`tensor contract v2 needs metadata ${missing.join(", ")}, which it lacks`);
  const whole = (key) => (/^\d+$/.test(meta[key]) ? Number(meta[key]) : NaN);
  const chunkSize = whole("zero2robot.chunk_size"), nActionSteps = whole("zero2robot.n_action_steps");
  if (!(chunkSize >= 1)) throw new Error(`its zero2robot.chunk_size ${JSON.stringify(meta["zero2robot.chunk_size"])} is not a whole number >= 1`);
  if (!(nActionSteps >= 1 && nActionSteps <= chunkSize)) {
    throw new Error(`its zero2robot.n_action_steps ${JSON.stringify(meta["zero2robot.n_action_steps"])} is not a whole number from 1 to its chunk size ${chunkSize}`);
  }
  const rate = meta["zero2robot.ensemble"];
  if (rate !== "off" && !(DECIMAL.test(rate) && Number.isFinite(Number(rate)))) {
    throw new Error(`its zero2robot.ensemble ${JSON.stringify(rate)} is neither "off" nor a finite number`);
  }
  return { version, chunkSize, nActionSteps, ensemble: rate === "off" ? null : Number(rate) };
}
