// The reader's own demonstrations, in headless Chromium, for tests/web/test_playground_own_demos.py.
//
//   node web/test/own_demos.mjs record URL OUT.json      records 2 episodes with the keyboard, downloads them
//   node web/test/own_demos.mjs load URL POLICY.onnx BAD  loads the reader's policy, then a wrong file
//   node web/test/own_demos.mjs touch URL                 on a 390 px touch screen, a finger steers a recording
//
// Prints one JSON report.
import { launch, openPage } from "./chromium.mjs";

const [mode, url, ...files] = process.argv.slice(2);
const report = {};

async function live(browser, options = {}) {
  const opened = await openPage(browser, options);
  await opened.page.goto(url, { waitUntil: "load" });
  await opened.page.evaluate(() => window.z2rPlaygroundStart().then(() => true));
  await opened.page.locator(".z2r-playground canvas").scrollIntoViewIfNeeded();
  return opened;
}

const snapshot = (page) => page.evaluate(() => window.z2rPlayground.snapshot());

const browser = await launch();
try {
  const touch = mode === "touch";
  const { page, log, context } = await live(browser, touch ? { viewport: { width: 390, height: 844 }, hasTouch: true } : {});
  if (mode === "record") {
    await page.click("[data-action=record]");
    report.episodes = [];
    for (const key of ["ArrowRight", "ArrowUp"]) {
      await page.focus(".z2r-playground canvas");
      const before = await snapshot(page);
      await page.keyboard.down(key);
      await page.waitForTimeout(1200); // about 12 control steps at 10 Hz
      await page.keyboard.up(key);
      await page.click("[data-action=end]");
      const after = await snapshot(page);
      report.episodes.push({ key, before: before.pusher, after: after.pusher,
        status: await page.textContent(".z2r-pg-record-status") });
      await page.click("[data-action=keep]");
    }
    const [download] = await Promise.all([page.waitForEvent("download"), page.click("[data-action=download]")]);
    await download.saveAs(files[0]);
    report.downloadName = download.suggestedFilename();
    report.kept = (await snapshot(page)).kept;
  } else if (touch) {
    await page.tap("[data-action=record]");
    const box = await page.locator(".z2r-playground canvas").boundingBox();
    const before = await snapshot(page);
    const half = await page.evaluate(() => window.z2rPlayground.config.env.view_half);
    // A finger 10 cm to the pusher's right (or left, near the right edge), held for about a second.
    const targetX = before.pusher[0] < 0.15 ? before.pusher[0] + 0.1 : before.pusher[0] - 0.1;
    const x = box.x + ((targetX + half) / (2 * half)) * box.width;
    const y = box.y + ((half - before.pusher[1]) / (2 * half)) * box.height;
    const cdp = await context.newCDPSession(page);
    await cdp.send("Input.dispatchTouchEvent", { type: "touchStart", touchPoints: [{ x, y }] });
    await page.waitForTimeout(1000);
    await cdp.send("Input.dispatchTouchEvent", { type: "touchEnd", touchPoints: [] });
    await page.tap("[data-action=end]");
    const after = await snapshot(page);
    const steps = await page.evaluate(() => window.z2rPlayground.recorder.episode.actions.length);
    report.touch = { before: before.pusher, after: after.pusher, targetX, steps };
  } else if (mode === "load") {
    await page.evaluate(() => { if (!window.z2rPlayground.paused) window.z2rPlayground.togglePause(); });
    const [policyFile, badFile] = files;
    await page.setInputFiles(".z2r-pg-file", policyFile);
    await page.waitForFunction(() => window.z2rPlayground.snapshot().policy === "reader", null, { timeout: 15000 });
    report.loaded = { label: await page.textContent(".z2r-pg-policy"), policy: (await snapshot(page)).policy };
    const before = await snapshot(page);
    const moved = await page.evaluate(async () => {
      for (let i = 0; i < 10; i++) await window.z2rPlayground.tick();
      return window.z2rPlayground.snapshot();
    });
    report.ran = { before: before.pusher, after: moved.pusher, time: moved.time - before.time };
    await page.setInputFiles(".z2r-pg-file", badFile);
    await page.waitForFunction(() => document.querySelector(".z2r-pg-policy").textContent.includes("is not a policy"),
      null, { timeout: 15000 });
    report.bad = { label: await page.textContent(".z2r-pg-policy"), policy: (await snapshot(page)).policy };
    await page.click("[data-action=reference]");
    report.back = { label: await page.textContent(".z2r-pg-policy"), policy: (await snapshot(page)).policy };
  }
  report.consoleErrors = log.console.filter((m) => m.type === "error").map((m) => m.text).concat(log.pageErrors);
  report.offHost = log.offHost;
} finally {
  await browser.close();
}
console.log(JSON.stringify(report));
