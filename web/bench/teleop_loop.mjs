// The teleop page's control loop, timed in headless Chromium, for
// curriculum/phase0_foundations/ch0.4_teleop/measure_loop.py.
//
//   node web/bench/teleop_loop.mjs URL_OF_THE_TELEOP_PAGE EVENTS
//
// With the page's own 10 Hz loop running, sends EVENTS synthetic inputs at random
// moments (arrow keys pressed and released, and mouse presses and moves on the table),
// each 120 to 260 ms after the last so that every one is applied by a control step of
// its own, and reads back what the page logged: for each input, the time from the
// event's time stamp to the control step that applied it (Recorder.latencies), and the
// time of every control step (Playground.tickStamps). An episode is retried (R) well
// before the step limit, so every step is one that applies a command. Prints one JSON
// report.
import { launch, openPage } from "../test/chromium.mjs";

const [url, eventsArg] = process.argv.slice(2);
const events = Number(eventsArg || 200);
const browser = await launch();
const report = { browser: browser.version(), events };
try {
  const { page, log } = await openPage(browser);
  await page.goto(url, { waitUntil: "load" });
  await page.evaluate(() => window.z2rPlaygroundStart().then(() => true));
  const canvas = page.locator(".z2r-playground canvas").first();
  await canvas.scrollIntoViewIfNeeded();
  await page.focus(".z2r-playground canvas");
  const box = await canvas.boundingBox();
  const begin = await page.evaluate(() => ({ ticks: window.z2rPlayground.tickStamps.length, now: performance.now() }));
  let random = 12345; // a fixed sequence of waits, so two runs send the same inputs
  const next = () => { random = (random * 1103515245 + 12345) % 2147483648; return random / 2147483648; };
  let sentSince = performance.now(), keys = 0, pointer = 0;
  for (let i = 0; i < events; i++) {
    if (performance.now() - sentSince > 12000) { // retry before the 20 s step limit
      await page.keyboard.press("r");
      sentSince = performance.now();
    }
    await page.waitForTimeout(120 + next() * 140);
    if ((i / 2) % 2 === 0) { // a key press and release, then a mouse press and release
      const key = next() < 0.5 ? "ArrowLeft" : "ArrowRight";
      await page.keyboard.down(key);
      await page.waitForTimeout(120 + next() * 140);
      await page.keyboard.up(key);
      keys += 2;
      i += 1;
    } else {
      const x = box.x + box.width * (0.3 + 0.4 * next()), y = box.y + box.height * (0.3 + 0.4 * next());
      await page.mouse.move(x, y);
      await page.mouse.down();
      await page.waitForTimeout(120 + next() * 140);
      await page.mouse.up();
      pointer += 2;
      i += 1;
    }
  }
  await page.waitForTimeout(300);
  const logged = await page.evaluate((from) => ({ latencies: window.z2rPlayground.recorder.latencies,
    kinds: window.z2rPlayground.recorder.latencyKinds, ticks: window.z2rPlayground.tickStamps.slice(from.ticks) }), begin);
  report.sent = { keys, pointer };
  report.latencies_ms = logged.latencies;
  report.latency_kinds = logged.kinds;
  report.tick_times_ms = logged.ticks;
  report.consoleErrors = log.console.filter((m) => m.type === "error").map((m) => m.text).concat(log.pageErrors);
} catch (error) {
  report.error = String(error);
  process.exitCode = 1;
} finally {
  await browser.close();
}
console.log(JSON.stringify(report));
