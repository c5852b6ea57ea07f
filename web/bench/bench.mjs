// The playground in headless Chromium, timed: what benchmarks/bench_playground.py prints.
//
//   node web/bench/bench.mjs URL_OF_CHAPTER_PAGE [LOADS] [TICKS]
//
// For each of LOADS fresh page loads (browser cache off): every response before the reader
// interacts (url and bytes as sent), when the poster is painted after navigation start, and the
// first frame of the live simulation after Start is pressed. Then TICKS control ticks (policy +
// 50 physics steps + draw) with the real-time loop paused, each timed in the page.
import { launch, openPage } from "../test/chromium.mjs";
import { firstLiveFrameMs, posterPaintMs, recordResponses } from "../test/measure.mjs";

const [url, loads = "3", ticks = "300"] = process.argv.slice(2);
const browser = await launch();
const firstFrames = [], posters = [], before = [];
let tickTimes = [];
try {
  for (let i = 0; i < Number(loads); i++) {
    const { page, context } = await openPage(browser); // its routing also bypasses the HTTP cache
    const responses = recordResponses(page);
    await page.goto(url, { waitUntil: "commit" });
    posters.push(await posterPaintMs(page));
    await page.waitForLoadState("load");
    await page.waitForLoadState("networkidle");
    before.push((await responses()).map((r) => ({ url: r.url, bytes: r.bytes })));
    firstFrames.push(await firstLiveFrameMs(page));
    if (i === Number(loads) - 1) {
      tickTimes = await page.evaluate(async (n) => {
        const pg = window.z2rPlayground;
        if (!pg.paused) pg.togglePause();
        while (pg.busy) await new Promise((r) => setTimeout(r, 5));
        pg.reset(pg.config.first_start);
        pg.tickTimes.length = 0;
        for (let k = 0; k < n; k++) {
          if (pg.ended) pg.reset(pg.startIndex + 1); // an episode over: the next start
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
console.log(JSON.stringify({ firstFrames, posters, before: before[before.length - 1], tickTimes }));
