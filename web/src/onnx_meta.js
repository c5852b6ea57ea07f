// The metadata_props of an ONNX file (ModelProto field 14: StringStringEntryProto key = 1,
// value = 2), read straight from the protobuf bytes. onnxruntime-web does not expose them, and
// a reader's file must say it is tensor contract v1 with PushTEnv's observation layout before
// the page runs it. Hand-written: a top-level wire-format walk of about thirty lines, rather
// than shipping protobufjs and the ONNX schema to the page for four strings.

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
