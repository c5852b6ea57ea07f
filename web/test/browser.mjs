// The built chapter in headless Chromium: what tests/web/test_playground_browser.py asserts.
//
//   node web/test/browser.mjs URL_OF_CHAPTER_PAGE ARTIFACT_DIR POLICY.onnx > report.json
//
// Runs each scenario on a fresh page and prints one JSON report: console messages, requests
// that tried to leave 127.0.0.1, the policy's run from a fixed start, a scripted drag, the
// arrow keys, the page with JS disabled, the code panels at 1280 and 390 px, and screenshots.
import { launch, openPage } from "./chromium.mjs";

const [url, artifacts, policyFile] = process.argv.slice(2);
const PHONE = { width: 390, height: 844 };
const LAPTOP = { width: 1280, height: 900 };
const report = {};

async function live(browser, viewport = LAPTOP) {
  const opened = await openPage(browser, { viewport });
  await opened.page.goto(url, { waitUntil: "load" });
  await opened.page.evaluate(() => window.z2rPlaygroundStart().then(() => true));
  return opened;
}

/** Every code panel (region) of the page: does each line show without horizontal scrolling, does a
 * line ever wrap, and does the panel scroll sideways in its own box? */
async function panels(page) {
  return page.evaluate(() => [...document.querySelectorAll(".z2r-region pre")].map((pre) => {
    const style = getComputedStyle(pre);
    const lineHeight = parseFloat(style.lineHeight) || 1.2 * parseFloat(style.fontSize);
    const lines = pre.textContent.replace(/\n$/, "").split("\n");
    const padding = parseFloat(style.paddingTop) + parseFloat(style.paddingBottom);
    return {
      region: pre.closest(".z2r-region").querySelector(".z2r-region-name")?.textContent,
      scrollWidth: pre.scrollWidth,
      clientWidth: pre.clientWidth,
      lines: lines.length,
      longest: Math.max(...lines.map((line) => line.length)),
      renderedLines: Math.round((pre.clientHeight - padding) / lineHeight),
      scrolls: ["auto", "scroll"].includes(style.overflowX),
      right: pre.getBoundingClientRect().right,
      viewport: window.innerWidth,
    };
  }));
}

const browser = await launch();
try {
  // 1. Load at 1280 px: console, requests, the live playground replacing the poster.
  {
    const { page, log, context } = await live(browser);
    await page.waitForFunction(() => window.z2rPlayground && window.z2rPlayground.snapshot().time > 0.5, null,
      { timeout: 15000 });
    report.load = {
      console: log.console, pageErrors: log.pageErrors, offHost: log.offHost, failed: log.failed,
      liveVisible: await page.isVisible(".z2r-pg-live canvas"),
      posterVisible: await page.isVisible(".z2r-pg-poster svg"),
      status: await page.textContent(".z2r-pg-status"),
      firstFrameMs: await page.evaluate(() => window.z2rPlayground.firstFrameMs),
    };
    await page.locator(".z2r-playground").scrollIntoViewIfNeeded();
    await page.screenshot({ path: `${artifacts}/playground-1280.png` });
    report.panels1280 = await panels(page);
    await context.close();
  }

  // 2. PushTEnv's episode, from the poster's start (solved in Python) and from one the chapter's
  // run did not solve: it ends on success or at max_steps, says how, and the clock then stops.
  {
    const { page, context } = await live(browser);
    report.policy = await page.evaluate(async () => {
      const pg = window.z2rPlayground;
      if (!pg.paused) pg.togglePause();
      while (pg.busy) await new Promise((r) => setTimeout(r, 5));
      const episode = async (index) => {
        pg.reset(index);
        const start = pg.snapshot();
        const errs = [start.info.pos_err];
        let ticks = 0;
        while (await pg.tick()) { ticks += 1; errs.push(pg.snapshot().info.pos_err); if (ticks > 1000) break; }
        const end = pg.snapshot();
        const more = [];
        for (let i = 0; i < 5; i++) more.push(await pg.tick()); // after the end: nothing moves
        const after = pg.snapshot();
        return { seed: pg.config.starts[index].seed, pythonSuccess: pg.config.starts[index].python_success,
          startErr: start.info.pos_err, endErr: end.info.pos_err, minErr: Math.min(...errs), ticks,
          steps: end.steps, success: end.info.success, ended: end.ended, moreTicks: more,
          timeAfter: after.time - end.time, episodeText: document.querySelector(".z2r-pg-episode").textContent,
          outcome: document.querySelector(".z2r-pg-episode").dataset.outcome,
          readout: document.querySelector(".z2r-pg-readout").textContent };
      };
      const unsolved = pg.config.starts.findIndex((s) => !s.python_success);
      return { maxSteps: pg.config.env.max_steps, solved: await episode(pg.config.first_start),
        unsolved: unsolved < 0 ? null : await episode(unsolved) };
    });
    // After a drag to the far corner, the policy's pushing never takes the block off the drawn table.
    report.corner = await page.evaluate(async () => {
      const pg = window.z2rPlayground, half = pg.config.env.view_half;
      const corners = [];
      for (const [x, y] of [[1, 1], [-1, -1], [1, -1], [-1, 1]]) {
        pg.reset(pg.config.first_start);
        pg.handPlaced();
        pg.sim.placeBlock(x, y, 0.5);
        const placed = pg.snapshot().block;
        let far = 0;
        while (await pg.tick()) far = Math.max(far, ...pg.snapshot().block.slice(0, 2).map(Math.abs));
        corners.push({ placed, far, steps: pg.snapshot().steps });
      }
      return { viewHalf: half, dragHalf: pg.config.env.drag_half, corners };
    });
    await context.close();
  }

  // 2b. The status line says what is running: the chapter's policy, the reader's ONNX, recording.
  {
    const { page, context } = await live(browser);
    const status = () => page.evaluate(() => ({ text: document.querySelector(".z2r-pg-status").textContent,
      running: document.querySelector(".z2r-pg-status").dataset.running }));
    const reference = await status();
    await page.setInputFiles(".z2r-pg-file", policyFile);
    await page.waitForFunction(() => document.querySelector(".z2r-pg-policy").dataset.policy === "reader");
    const reader = await status();
    await page.click("[data-action=record]");
    const recording = await status();
    await page.click("[data-action=record]");
    const back = await status();
    await page.click("[data-action=reference]");
    const chapter = await status();
    report.status = { reference, reader, recording, back, chapter };
    await context.close();
  }

  // 3. A scripted drag, then 4. the keys, on a paused table.
  {
    const { page, context } = await live(browser);
    await page.evaluate(() => { if (!window.z2rPlayground.paused) window.z2rPlayground.togglePause(); });
    await page.locator(".z2r-playground canvas").scrollIntoViewIfNeeded();
    const box = await page.locator(".z2r-playground canvas").boundingBox();
    const before = await page.evaluate(() => window.z2rPlayground.snapshot());
    const half = await page.evaluate(() => window.z2rPlayground.config.env.view_half);
    const toPx = ([x, y]) => [box.x + ((x + half) / (2 * half)) * box.width, box.y + ((half - y) / (2 * half)) * box.height];
    const [u, v] = toPx(before.block);
    await page.mouse.move(u, v);
    await page.mouse.down();
    await page.mouse.move(u + 40, v + 30, { steps: 8 });
    await page.mouse.up();
    const dragged = await page.evaluate(() => window.z2rPlayground.snapshot());
    report.drag = { before: before.block, after: dragged.block, pixels: [40, 30], metresPerPixel: (2 * half) / box.width };
    await page.focus(".z2r-playground canvas");
    for (const key of ["ArrowRight", "ArrowRight", "ArrowUp", "q"]) await page.keyboard.press(key);
    const keyed = await page.evaluate(() => window.z2rPlayground.snapshot());
    report.keys = { before: dragged.block, after: keyed.block, scrollY: await page.evaluate(() => window.scrollY) };
    await context.close();
  }

  // 5. A phone: the playground and every panel fit 390 px.
  {
    const { page, context } = await live(browser, PHONE);
    await page.locator(".z2r-playground").scrollIntoViewIfNeeded();
    await page.screenshot({ path: `${artifacts}/playground-390.png` });
    report.phone = await page.evaluate(() => {
      const canvas = document.querySelector(".z2r-playground canvas").getBoundingClientRect();
      const wide = [...document.querySelectorAll("body *")].filter((e) => e.getBoundingClientRect().right > window.innerWidth
        && !e.closest("pre, .pst-scrollable-table-container")).map((e) => `${e.tagName}.${e.className}: ${e.textContent.slice(0, 60)}`);
      return { canvasLeft: canvas.left, canvasRight: canvas.right, viewport: window.innerWidth,
        playgroundRight: document.querySelector(".z2r-playground").getBoundingClientRect().right,
        pageScrollWidth: document.documentElement.scrollWidth, wide: wide.slice(0, 10) };
    });
    report.panels390 = await panels(page);
    await page.locator(".z2r-region").first().scrollIntoViewIfNeeded();
    await page.screenshot({ path: `${artifacts}/panels-390.png` });
    await context.close();
  }

  // 6. JS disabled: the poster is what the reader sees.
  {
    const { page, log, context } = await openPage(browser, { javaScriptEnabled: false });
    await page.goto(url, { waitUntil: "load" });
    await page.locator(".z2r-playground").scrollIntoViewIfNeeded();
    const poster = await page.locator(".z2r-pg-poster svg").boundingBox();
    report.noJs = {
      posterWidth: poster ? poster.width : 0,
      liveVisible: await page.isVisible(".z2r-pg-live canvas"),
      labels: await page.$$eval(".z2r-pg-poster svg text", (texts) => texts.map((t) => t.textContent)),
      status: await page.textContent(".z2r-pg-status"),
      offHost: log.offHost,
    };
    await page.screenshot({ path: `${artifacts}/poster-no-js.png` });
    await context.close();
  }
} finally {
  await browser.close();
}
console.log(JSON.stringify(report));
