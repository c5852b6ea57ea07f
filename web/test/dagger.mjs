// Chapter 1.4's dagger page in headless Chromium, for tests/web/test_playground_dagger.py.
//
//   node web/test/dagger.mjs URL CORRECTIONS_OUT.json ARTIFACT_DIR > report.json
//
// The live table is started and its loop stopped; the script steps it one tick() at a
// time. Reported: TICKS policy steps from the first start (each step's observation, the
// policy's and the expert's action, the expert's phase, the disagreement drawn and read
// out, the arrows drawn); a take-over with T and the arrow key (the pusher's moves, the
// segment), another with the pointer held on the pusher, each handed back; the downloaded
// corrections file. Then what the browser keeps: a reload (taken over at the time) gives
// the corrections back; a synthetic gamepad (navigator.getGamepads overridden in the
// page) takes over with its A button, steers with its stick and hands back; "Discard
// corrections" empties the page and the browser; a kept copy that is not JSON, or whose
// segment is cut, is dropped with a notice. Last, console errors and off-host requests,
// and the page with JS off.
import { launch, openPage } from "./chromium.mjs";

const [url, correctionsOut, artifacts] = process.argv.slice(2);
const TICKS = 40;
const report = {};
const snapshot = (page) => page.evaluate(() => window.z2rPlayground.snapshot());
const ticks = (page, n) => page.evaluate(async (count) => {
  const pg = window.z2rPlayground, out = [];
  for (let i = 0; i < count; i++) {
    const obs = Array.from(pg.sim.obs());
    if (!(await pg.tick())) break;
    const s = pg.snapshot();
    out.push({ obs, policy: s.dagger.last.policy, expert: s.dagger.last.expert, reader: s.dagger.last.reader,
      gap: s.dagger.last.gap, pushing: s.dagger.pushing, arrows: s.dagger.arrows, pusher: s.pusher, steps: s.steps,
      taken: s.dagger.taken });
  }
  return out;
}, n);

/** The page (re)loaded, its live table started, its loop stopped, at the first start. */
const live = async (page) => {
  await page.goto(url, { waitUntil: "load" });
  await page.evaluate(() => window.z2rPlaygroundStart().then(() => true));
  await page.evaluate(async () => {
    const pg = window.z2rPlayground;
    pg.halt();
    while (pg.busy) await new Promise((r) => setTimeout(r, 5));
    pg.reset(pg.config.first_start);
  });
};
/** The corrections in the page, the line that says so, and the copy the browser keeps. */
const kept = (page) => page.evaluate(() => {
  const d = window.z2rPlayground.dagger;
  return { segments: d.segments, steps: d.steps(), summary: document.querySelector(".z2r-pg-corrections").textContent,
    stored: localStorage.getItem(d.storageKey),
    clearEnabled: !document.querySelector("[data-action=clear-corrections]").disabled };
});
/** One connected pad (after an empty slot) with the left stick at AXES, buttons PRESSED held. */
const pad = (page, axes, pressed) => page.evaluate(([stick, down]) => {
  const buttons = Array.from({ length: 17 }, (_, i) => ({ pressed: down.includes(i), value: down.includes(i) ? 1 : 0 }));
  navigator.getGamepads = () => [null, { connected: true, axes: stick, buttons }];
}, [axes, pressed]);

const browser = await launch();
try {
  const { page, log } = await openPage(browser);
  await live(page);
  report.start = await page.evaluate(() => window.z2rPlayground.config.starts[0]);
  report.steps = await ticks(page, TICKS);
  report.readout = await page.textContent(".z2r-pg-disagreement");
  report.legend = await page.textContent(".z2r-pg-dagger-legend");
  report.startLabel = await page.textContent(".z2r-pg-start");
  await page.locator(".z2r-playground canvas").screenshot({ path: `${artifacts}/playground-dagger.png` });

  // Take over with T, drive right with the arrow key, hand back with T.
  await page.focus(".z2r-playground canvas");
  await page.keyboard.press("t");
  report.takenByKey = (await snapshot(page)).dagger.taken;
  report.buttonTaken = await page.textContent("[data-action=takeover]");
  await page.keyboard.down("ArrowRight");
  report.keySteps = await ticks(page, 8);
  await page.keyboard.up("ArrowRight");
  await page.screenshot({ path: `${artifacts}/playground-dagger-takeover.png` });
  await page.keyboard.press("t");
  report.afterKey = (await snapshot(page)).dagger;
  report.policySteps = await ticks(page, 3);

  // Hold the pointer on the pusher, move it 6 cm up, tick, release.
  const box = await page.locator(".z2r-playground canvas").boundingBox();
  const half = await page.evaluate(() => window.z2rPlayground.config.env.view_half);
  const at = ([x, y]) => [box.x + ((x + half) / (2 * half)) * box.width, box.y + ((half - y) / (2 * half)) * box.height];
  const pusher = (await snapshot(page)).pusher;
  const [u, v] = at(pusher);
  await page.mouse.move(u, v);
  await page.mouse.down();
  report.takenByPointer = (await snapshot(page)).dagger.taken;
  await page.mouse.move(...at([pusher[0], pusher[1] + 0.06]));
  report.pointerSteps = await ticks(page, 6);
  await page.mouse.up();
  report.afterPointer = (await snapshot(page)).dagger;
  report.corrections = await page.textContent(".z2r-pg-corrections");
  report.downloadEnabled = await page.isEnabled("[data-action=corrections]");
  const [download] = await Promise.all([page.waitForEvent("download"), page.click("[data-action=corrections]")]);
  await download.saveAs(correctionsOut);
  report.downloadName = download.suggestedFilename();

  // A reload, taken over by T at the time (3 steps): the corrections come back.
  report.beforeReload = await kept(page);
  await page.focus(".z2r-playground canvas");
  await page.keyboard.press("t");
  await ticks(page, 3);
  await live(page);
  report.reloaded = await kept(page);

  // A gamepad: at rest nothing; A (held over two polls) takes over once; the stick
  // steers; A again hands back.
  await pad(page, [0, 0], []);
  report.padIdle = await ticks(page, 2);
  await pad(page, [0, 0], [0]);
  report.padPressed = await ticks(page, 2);
  await pad(page, [0.5, -0.5], []);
  report.padSteps = await ticks(page, 8);
  await pad(page, [0.5, -0.5], [0]);
  report.padReleased = await ticks(page, 1);
  await pad(page, [0, 0], []);
  report.afterPad = await kept(page);

  // Discard corrections: none in the page, none kept, none after a reload.
  await page.evaluate(() => document.querySelector("[data-action=clear-corrections]").click());
  report.cleared = await kept(page);
  await live(page);
  report.clearedReloaded = await kept(page);

  // A kept copy that is not JSON, and one whose first segment lost an observation.
  const corrupt = async (text) => {
    await page.evaluate((t) => localStorage.setItem(window.z2rPlayground.dagger.storageKey, t), text);
    await live(page);
    const state = await kept(page);
    state.ticked = (await ticks(page, 2)).length; // the table still runs
    return state;
  };
  const cut = JSON.parse(report.afterPad.stored ?? "{}");
  if (cut.segments) cut.segments[0].observations.pop();
  report.garbled = await corrupt("{not json");
  report.damaged = await corrupt(JSON.stringify(cut));
  await page.evaluate(() => { navigator.getGamepads = () => []; });
  report.consoleErrors = log.console.filter((m) => m.type === "error").map((m) => m.text).concat(log.pageErrors);
  report.offHost = log.offHost;

  const off = await openPage(browser, { javaScriptEnabled: false });
  await off.page.goto(url, { waitUntil: "load" });
  report.jsOff = await off.page.evaluate(() => ({
    poster: !!document.querySelector(".z2r-pg-poster svg") && !document.querySelector(".z2r-pg-poster").hidden,
    liveHidden: document.querySelector(".z2r-pg-live").hidden,
    starterHidden: document.querySelector(".z2r-pg-starter").hidden,
    status: document.querySelector(".z2r-pg-status").textContent,
  }));
  report.jsOffRequests = [];
} finally {
  await browser.close();
}
process.stdout.write(JSON.stringify(report));
