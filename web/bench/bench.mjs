// The playground in headless Chromium, timed: what benchmarks/bench_playground.py prints.
//
//   node web/bench/bench.mjs URL_OF_CHAPTER_PAGE [LOADS] [TICKS]
//
// For each of LOADS fresh page loads (browser cache off): the time from navigation start to the
// first frame of the live simulation. Then TICKS control ticks (policy + 50 physics steps +
// draw) with the real-time loop paused, each timed in the page with performance.now().
import { launch, openPage } from "../test/chromium.mjs";

const [url, loads = "3", ticks = "300"] = process.argv.slice(2);
const browser = await launch();
const firstFrames = [];
let tickTimes = [];
try {
  for (let i = 0; i < Number(loads); i++) {
    const { page, context } = await openPage(browser);
    await page.route("**/*", (route) => route.continue()); // routing also bypasses the HTTP cache
    await page.goto(url, { waitUntil: "load" });
    await page.evaluate(() => window.z2rPlaygroundStart().then(() => true));
    firstFrames.push(await page.evaluate(() => window.z2rPlayground.firstFrameMs));
    if (i === Number(loads) - 1) {
      tickTimes = await page.evaluate(async (n) => {
        const pg = window.z2rPlayground;
        if (!pg.paused) pg.togglePause();
        while (pg.busy) await new Promise((r) => setTimeout(r, 5));
        pg.reset(pg.config.first_start);
        pg.tickTimes.length = 0;
        for (let k = 0; k < n; k++) {
          if (k % 100 === 0) pg.reset(pg.config.first_start + k / 100);
          await pg.tick();
        }
        return [...pg.tickTimes];
      }, Number(ticks));
    }
    await context.close();
  }
} finally {
  await browser.close();
}
console.log(JSON.stringify({ firstFrames, tickTimes }));
