// Chapter 0.4's teleop recorder in headless Chromium, for tests/web/test_teleop.py and
// tests/fixtures/record_teleop_session.py.
//
//   node web/test/teleop.mjs session URL OUT.json
//       records a session with keys, pointer, touch and a gamepad, with a discard, a
//       retry, a pause and a reload; downloads it to OUT.json
//   node web/test/teleop.mjs clear URL
//       keeps an episode, then presses "Discard session" twice
//
// The page's own loop is halted (Playground.halt) and the script steps the table one
// control step at a time (tick()), so every episode has the same number of steps on any
// machine; the commands come from real input events (the keyboard, the mouse, CDP touch
// events) and a synthetic gamepad (navigator.getGamepads overridden in the page).
// Prints one JSON report.
import { launch, openPage } from "./chromium.mjs";

const [mode, url, out] = process.argv.slice(2);
const report = { steps: [] };

async function live(page) {
  await page.goto(url, { waitUntil: "load" });
  await page.evaluate(() => window.z2rPlaygroundStart().then(() => window.z2rPlayground.halt()));
  await page.locator(".z2r-playground canvas").first().scrollIntoViewIfNeeded();
  await page.focus(".z2r-playground canvas");
}

const ticks = (page, n) => page.evaluate(async (count) => {
  for (let i = 0; i < count; i++) await window.z2rPlayground.tick();
  return window.z2rPlayground.snapshot();
}, n);
const state = (page) => page.evaluate(() => {
  const pg = window.z2rPlayground, r = pg.recorder;
  return { snapshot: pg.snapshot(), figures: pg.panel.figures(r), session: r.session,
    summary: document.querySelector(".z2r-pg-session-summary").textContent,
    rows: document.querySelectorAll(".z2r-pg-episodes tbody tr").length,
    stored: localStorage.getItem(r.storageKey) !== null };
});
const note = async (page, what) => {
  const s = await page.evaluate(() => window.z2rPlayground.snapshot());
  report.steps.push({ what, kept: s.kept, discarded: s.discarded, episode: s.episode });
};

/** Where a world point (metres) is on the screen. */
async function screenAt(page, [x, y]) {
  const box = await page.locator(".z2r-playground canvas").first().boundingBox();
  const half = await page.evaluate(() => window.z2rPlayground.config.env.view_half);
  return [box.x + ((x + half) / (2 * half)) * box.width, box.y + ((half - y) / (2 * half)) * box.height];
}

const browser = await launch();
try {
  const { page, log, context } = await openPage(browser, { hasTouch: true, isMobile: false });
  await live(page);
  if (mode === "session") {
    // 1. Keys: right, then W (up), a pause, then no command to the step limit; Enter
    // keeps it.
    await page.keyboard.down("ArrowRight");
    await ticks(page, 6);
    await page.keyboard.up("ArrowRight");
    await page.keyboard.down("w");
    await ticks(page, 6);
    await page.keyboard.up("w");
    await page.keyboard.press("Space");
    await page.waitForTimeout(300);
    report.pausedLabel = await page.textContent(".z2r-pg-record-status");
    await page.keyboard.press("Space");
    const limit = await page.evaluate(() => window.z2rPlayground.config.env.max_steps);
    const ended = await ticks(page, limit + 10);
    report.firstEnded = ended.episode;
    await page.keyboard.press("Enter");
    await note(page, "keys episode kept");
    // 2. The pointer: held 6 cm right of the pusher and then above it; Enter keeps it
    // mid-way.
    const pusher = (await page.evaluate(() => window.z2rPlayground.snapshot())).pusher;
    await page.mouse.move(...(await screenAt(page, [pusher[0] + 0.06, pusher[1]])));
    await page.mouse.down();
    await ticks(page, 8);
    await page.mouse.move(...(await screenAt(page, [pusher[0] + 0.06, pusher[1] + 0.08])));
    await ticks(page, 8);
    await page.mouse.up();
    await page.keyboard.press("Enter");
    await note(page, "pointer episode kept");
    // 3. A gamepad's left stick (stick down-right), then Backspace: discarded.
    await page.evaluate(() => {
      window.z2rStick = [0.8, 0.5];
      navigator.getGamepads = () => [{ connected: true, axes: [...window.z2rStick], buttons: [] }];
    });
    await ticks(page, 10);
    await page.keyboard.press("Backspace");
    await note(page, "gamepad episode discarded");
    // 4. The stick again, then R: the same start again, nothing kept or discarded.
    report.beforeRetry = (await page.evaluate(() => window.z2rPlayground.snapshot())).episode;
    await ticks(page, 5);
    await page.keyboard.press("r");
    report.afterRetry = (await page.evaluate(() => window.z2rPlayground.snapshot())).episode;
    await note(page, "retried");
    // 5. The stick inside its dead zone gives no command (the clock has not started),
    // then a push.
    await page.evaluate(() => { window.z2rStick = [0.05, -0.05]; });
    report.deadZone = (await ticks(page, 3)).episode;
    await page.evaluate(() => { window.z2rStick = [-0.6, 0.9]; });
    await ticks(page, 12);
    // ... then the pad's own buttons: Start pauses (a tick records nothing), Start
    // resumes, the stick rests, and A keeps the episode. A button acts once per press.
    const pad = (pressed) => page.evaluate((down) => {
      navigator.getGamepads = () => [{ connected: true, axes: [...window.z2rStick],
        buttons: Array.from({ length: 17 }, (_, i) => ({ pressed: down.includes(i), value: 0 })) }];
    }, pressed);
    await pad([9]);
    report.padPaused = (await ticks(page, 3)).episode;
    report.padPausedLabel = await page.textContent(".z2r-pg-record-status");
    await page.waitForTimeout(200);
    await page.evaluate(() => { window.z2rStick = [0, 0]; });
    await pad([]);
    await ticks(page, 1);
    await pad([9]);
    await ticks(page, 1);
    report.padResumed = (await page.evaluate(() => window.z2rPlayground.snapshot())).paused;
    await pad([]);
    await ticks(page, 1);
    await pad([0]);
    await ticks(page, 2); // held over two polls: kept once
    await pad([]);
    await note(page, "gamepad episode kept");
    await page.evaluate(() => { navigator.getGamepads = () => []; });
    // 6. A finger (CDP touch events), then the arrow keys: a "mixed" episode, kept.
    const at = (await page.evaluate(() => window.z2rPlayground.snapshot())).pusher;
    const [tx, ty] = await screenAt(page, [at[0] - 0.06, at[1] - 0.04]);
    const cdp = await context.newCDPSession(page);
    await cdp.send("Input.dispatchTouchEvent", { type: "touchStart", touchPoints: [{ x: tx, y: ty }] });
    await ticks(page, 6);
    await cdp.send("Input.dispatchTouchEvent", { type: "touchEnd", touchPoints: [] });
    await page.focus(".z2r-playground canvas");
    await page.keyboard.down("ArrowDown");
    await ticks(page, 4);
    await page.keyboard.up("ArrowDown");
    await page.keyboard.press("Enter");
    await note(page, "touch and keys episode kept");
    report.before = await state(page);
    // 7. A reload: the session comes back from localStorage.
    await live(page);
    report.reloaded = await state(page);
    // 8. Download session: the file, and the browser no longer keeps it.
    const [download] = await Promise.all([page.waitForEvent("download"), page.click("[data-action=download]")]);
    await download.saveAs(out);
    report.downloadName = download.suggestedFilename();
    report.afterDownload = await state(page);
    await live(page);
    report.reloadedAfterDownload = await state(page);
  } else if (mode === "clear") {
    await page.keyboard.down("ArrowLeft");
    await ticks(page, 5);
    await page.keyboard.up("ArrowLeft");
    await page.keyboard.press("Enter");
    report.kept = await state(page);
    await page.click("[data-action=clear]");
    report.armed = await state(page);
    await page.click("[data-action=clear]");
    report.cleared = await state(page);
    await live(page);
    report.reloaded = await state(page);
  }
  report.consoleErrors = log.console.filter((m) => m.type === "error").map((m) => m.text).concat(log.pageErrors);
  report.offHost = log.offHost;
} catch (error) {
  report.error = String(error);
  process.exitCode = 1; // the report so far goes to stdout, for the test's message
} finally {
  await browser.close();
}
console.log(JSON.stringify(report));
