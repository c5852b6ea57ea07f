// Chapter 1.3's denoiser (tensor contract denoiser-v1) in its playground page, in headless
// Chromium, for tests/web/test_playground_diffusion.py.
//
//   node web/test/diffusion.mjs URL_OF_CHAPTER_PAGE ARTIFACT_DIR INPUT.json > report.json
//
// INPUT: {cases: [{obs: [10 floats], noise: [count * K * 2 floats], count}],
//         gaussian: {seeds: [seed], draws: n}, sequence: [[10 floats] per step], ticks}.
// The report gives the page's sampler (sampler.js through the page's policy) on each case's
// noise, the first draws of gaussian(seed) for each seed, a fresh controller (chunks.js, the
// page's sampler options) run on `sequence` (its actions, the step each plan was made at and
// every plan sampled), one whole episode of the live table from the first start (every planning
// step's lines and what was drawn of them), `ticks` ticks of the same start after a reload (the
// session's noise stream starts again), the legend and status, console errors, and the page
// with JS off (the poster alone) and what it fetched before Start.
import { launch, openPage } from "./chromium.mjs";
import fs from "node:fs";

const [url, artifacts, inputPath] = process.argv.slice(2);
const input = JSON.parse(fs.readFileSync(inputPath, "utf8"));
const report = {};
const modules = (name) => new URL(`../../_static/playground/${name}`, url).href;

/** Start the live table and stop its loop: the script steps it, one tick() at a time. */
async function started(page) {
  await page.goto(url, { waitUntil: "load" });
  await page.evaluate(() => window.z2rPlaygroundStart().then(() => true));
  await page.evaluate(async () => {
    const pg = window.z2rPlayground;
    pg.halt();
    while (pg.busy) await new Promise((r) => setTimeout(r, 5));
    pg.setPolicy(pg.policy); // a loop tick may have planned already: the session's stream anew
    pg.reset(pg.config.first_start);
  });
}

/** `ticks` ticks (or the whole episode, if null) from the current start: each planning step. */
const episode = (page, ticks) => page.evaluate(async (limit) => {
  const pg = window.z2rPlayground, steps = [];
  for (let i = 0; limit === null || i < limit; i++) {
    const before = pg.snapshot(), planned = before.plannedAt;
    if (!(await pg.tick())) break;
    const after = pg.snapshot();
    if (after.plannedAt !== planned || i === 0) {
      steps.push({ step: i, pusher: before.pusher, plannedAt: after.plannedAt, planLine: after.planLine,
        planLines: after.planLines, drawnPlans: after.drawnPlans, plans: pg.control.plans });
    }
  }
  const end = pg.snapshot();
  return { steps, ended: end.ended, simSteps: end.steps, maxSteps: pg.config.env.max_steps,
    sampler: pg.config.sampler, contract: end.contract };
}, ticks);

const browser = await launch();
try {
  const { page, log, context } = await openPage(browser);
  await started(page);
  report.parity = await page.evaluate(async (cases) => {
    const pg = window.z2rPlayground, out = [];
    for (const { obs, noise, count } of cases) {
      out.push(await pg.policy.sample(Float32Array.from(obs), Float32Array.from(noise), count));
    }
    return out;
  }, input.cases);
  report.gaussian = await page.evaluate(async ({ gaussian: { seeds, draws }, samplerUrl }) => {
    const { gaussian } = await import(samplerUrl); // the very module the page runs
    return seeds.map((seed) => { const g = gaussian(seed); return Array.from({ length: draws }, g.next); });
  }, { gaussian: input.gaussian, samplerUrl: modules("sampler.js") });
  report.controller = await page.evaluate(async ({ sequence, chunksUrl }) => {
    const pg = window.z2rPlayground;
    const { controller } = await import(chunksUrl);
    const control = controller(pg.policy, pg.config.sampler);
    const actions = [], plannedAt = [], plans = {};
    for (const obs of sequence) {
      actions.push(await control.act(Float32Array.from(obs)));
      plannedAt.push(control.plannedAt);
      plans[control.plannedAt] = control.plans;
    }
    return { actions, plannedAt, plans };
  }, { sequence: input.sequence, chunksUrl: modules("chunks.js") });
  await started(page); // a fresh session: its noise stream from the seed
  report.episode = await episode(page, null);
  report.legend = await page.evaluate(() => {
    const legend = document.querySelector(".z2r-pg-legend");
    return { text: legend.textContent, visible: legend.checkVisibility() };
  });
  report.status = await page.textContent(".z2r-pg-status");
  // A start with the plans drawn, to look at: a few ticks into the poster's start.
  await page.evaluate(async () => {
    const pg = window.z2rPlayground;
    pg.reset(pg.config.first_start);
    for (let i = 0; i < 6; i++) await pg.tick();
  });
  await page.locator(".z2r-playground canvas").scrollIntoViewIfNeeded();
  await page.locator(".z2r-playground canvas").screenshot({ path: `${artifacts}/playground-diffusion.png` });
  await started(page); // reloaded: the same session again
  report.first = await episode(page, input.ticks);
  await started(page);
  report.again = await episode(page, input.ticks);
  {
    const off = await openPage(browser, { javaScriptEnabled: false });
    await off.page.goto(url, { waitUntil: "load" });
    report.noScript = await off.page.evaluate(() => ({
      poster: document.querySelector(".z2r-pg-poster svg").getBoundingClientRect().width,
      liveHidden: document.querySelector(".z2r-pg-live").hidden,
      starterHidden: document.querySelector(".z2r-pg-starter").hidden,
      status: document.querySelector(".z2r-pg-status").textContent,
      title: document.querySelector(".z2r-pg-poster svg title").textContent }));
    await off.context.close();
    const before = await openPage(browser);
    await before.page.goto(url, { waitUntil: "load" });
    report.beforeStart = await before.page.evaluate(() => performance.getEntriesByType("resource").map((e) => e.name));
    await before.context.close();
  }
  report.console = log.console.filter((m) => m.type === "error").map((m) => m.text).concat(log.pageErrors);
  report.offHost = log.offHost;
  await context.close();
} finally {
  await browser.close();
}
console.log(JSON.stringify(report));
