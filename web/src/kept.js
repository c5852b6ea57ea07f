// What the browser keeps for a page across reloads (localStorage): one JSON text per key,
// tagged with its format and the sha256 of the pusht.xml it was recorded on, so a text
// this page did not write, or wrote on another model, is refused with one sentence. The
// teleop session (recorder.js, session.js) and the dagger page's corrections (dagger.js,
// corrections.js) are kept this way. No DOM but the storage handed in: Node runs it too.

/** window.localStorage, or null where the browser refuses it (a sandboxed frame, say). */
export function browserStorage() {
  try {
    return window.localStorage;
  } catch {
    return null;
  }
}

/** One key of `storage` (null: a browser that keeps nothing). */
export class Kept {
  constructor(storage, key) {
    this.storage = storage;
    this.key = key;
  }

  get available() { return this.storage !== null; }

  /** {text} (null: nothing kept), or {refused: the error's name} where the browser would not say. */
  read() {
    if (!this.storage) return { text: null };
    try {
      return { text: this.storage.getItem(this.key) };
    } catch (error) {
      return { refused: error.name };
    }
  }

  /** Keep TEXT (null: drop what is kept). Null, or the error's name if the browser refused. */
  write(text) {
    if (!this.storage) return null;
    try {
      if (text === null) this.storage.removeItem(this.key);
      else this.storage.setItem(this.key, text);
      return null;
    } catch (error) {
      return error.name;
    }
  }
}

/** The text kept of FIELDS, in FORMAT, recorded on the model whose sha256 is MODEL. */
export function keptText(format, model, fields) {
  return JSON.stringify({ format, model_sha256: model ?? null, ...fields });
}

/**
 * A kept text read back: {data} (null when nothing was kept) or {problem}, one sentence on
 * why it is refused. `what` names it as the subject of "is" ("the session kept in this
 * browser"); data[list] must be an array whose every entry passes `whole`, and the first
 * that does not is named as `${item} ${i}`.
 */
export function readKept(text, { format, model, what, list, item, whole }) {
  if (text === null || text === undefined) return { data: null };
  let data;
  try {
    data = JSON.parse(text);
  } catch {
    return { problem: `${what} is not readable JSON` };
  }
  if (!data || data.format !== format || !Array.isArray(data[list])) {
    return { problem: `${what} is not one this page wrote` };
  }
  if ((data.model_sha256 ?? null) !== (model ?? null)) {
    return { problem: `${what} was recorded on another version of pusht.xml` };
  }
  const bad = data[list].findIndex((entry) => !whole(entry));
  if (bad >= 0) return { problem: `${item} ${bad} of ${what} is damaged` };
  return { data };
}
