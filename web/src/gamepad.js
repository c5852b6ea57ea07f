// The Gamepad API as the pages read it, polled once per control step (the API sends no
// events for the stick or the buttons): the first connected pad's left stick as a
// command, and its buttons as presses, each acting once however long it is held. The
// recorder (recorder.js) and the dagger page's take-over (dagger.js) share them.

export const STICK_DEADZONE = 0.15; // a resting stick reads a few hundredths off zero

const clip = (v) => Math.min(1, Math.max(-1, v));

/** The Gamepad API's pads that are there (its list holds nulls for unplugged slots). */
export const connectedPads = () => {
  const pads = typeof navigator !== "undefined" && navigator.getGamepads ? navigator.getGamepads() : [];
  return [...(pads || [])].filter((pad) => pad && pad.connected !== false);
};

/**
 * The first gamepad's left stick as a command in [-1, 1]^2 (stick up is +y), or null
 * with no pad or inside the dead zone.
 */
export function padStick() {
  for (const pad of connectedPads()) {
    if (!pad.axes || pad.axes.length < 2) continue;
    const x = Number(pad.axes[0]), y = -Number(pad.axes[1]);
    if (!Number.isFinite(x) || !Number.isFinite(y) || Math.sqrt(x * x + y * y) < STICK_DEADZONE) return null;
    return [clip(x), clip(y)];
  }
  return null;
}

/** The first gamepad's buttons (the standard layout's indices), read as presses. */
export class PadButtons {
  constructor() {
    this.down = new Set(); // the buttons held at the last poll
  }

  /** The buttons that went down since the last poll. */
  poll() {
    const pad = connectedPads().find((p) => p.buttons);
    const down = new Set();
    for (const [index, button] of Array.from(pad ? pad.buttons : []).entries()) {
      if (button && button.pressed === true) down.add(index);
    }
    const pressed = [...down].filter((index) => !this.down.has(index));
    this.down = down;
    return pressed;
  }
}
