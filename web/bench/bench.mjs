// The playground in headless Chromium, timed: what benchmarks/bench_playground.py prints.
//
//   node web/bench/bench.mjs URL_OF_CHAPTER_PAGE [LOADS] [TICKS]
//
// For each of LOADS fresh page loads (browser cache off): every response before the reader
// interacts (url and bytes as sent), when the poster is painted after navigation start, and the
// first frame of the live simulation after Start is pressed. Then TICKS control ticks (policy +
// 50 physics steps + draw) with the real-time loop paused, each timed in the page. For a
// denoiser (chapter 1.3), also PLANS timed plans of one observation: each the page's sampler
// (sampler.js) from fresh noise, the page's batch of plans and a single plan, after one
// untimed warm-up of each.
import { launch, openPage } from "../test/chromium.mjs";
import { firstLiveFrameMs, posterPaintMs, recordResponses } from "../test/measure.mjs";

const [url, loads = "3", ticks = "300"] = process.argv.slice(2);
const browser = await launch();
const firstFrames = [], posters = [], before = [];
let tickTimes = [], planTimes = null;
const PLANS = 30;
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
      planTimes = await page.evaluate(async ({ n, samplerUrl }) => {
        const pg = window.z2rPlayground, contract = pg.policy.contract;
        if (contract.version !== "denoiser-v1") return null;
        const { gaussian } = await import(samplerUrl); // the very module the page runs
        const noise = gaussian(1), obs = pg.sim.obs(), batch = pg.config.sampler.plans;
        const timed = async (count) => {
          await pg.policy.sample(obs, noise.draw(count * contract.chunkSize * 2), count); // warm-up
          const times = [];
          for (let k = 0; k < n; k++) {
            const drawn = noise.draw(count * contract.chunkSize * 2), t0 = performance.now();
            await pg.policy.sample(obs, drawn, count);
            times.push(performance.now() - t0);
          }
          return times;
        };
        return { batch, steps: contract.steps, chunkSize: contract.chunkSize, batched: await timed(batch),
          single: await timed(1) };
      }, { n: PLANS, samplerUrl: new URL("../../_static/playground/sampler.js", url).href });
    }
    await context.close();
  }
} finally {
  await browser.close();
}
console.log(JSON.stringify({ firstFrames, posters, before: before[before.length - 1], tickTimes, planTimes }));
