// Chunk policies (tensor contract v2) in the built chapter page, in headless Chromium, for
// tests/web/test_playground_chunks.py.
//
//   node web/test/chunks.mjs URL_OF_CHAPTER_PAGE ARTIFACT_DIR INPUT.json > report.json
//
// INPUT: {policies: [{file, obs: [[10 floats]], sequence: [[10 floats] per step]}], broken: [file]}.
// Each policy is loaded as the reader's own file; the report gives, per policy, its chunks for
// `obs` (onnxruntime-web), the actions the page's chunk rule (chunks.js) runs for `sequence`
// and the step each one's plan was made at, and 12 live ticks of the page (plan line, legend).
// Then each broken file is offered and the page's answer reported; first, the chapter's own policy.
import { launch, openPage } from "./chromium.mjs";
import fs from "node:fs";
import path from "node:path";

const [url, artifacts, inputPath] = process.argv.slice(2);
const input = JSON.parse(fs.readFileSync(inputPath, "utf8"));
const report = { policies: [], broken: [] };

const live = (page) => page.evaluate(async (ticks) => {
  const pg = window.z2rPlayground;
  pg.reset(pg.config.first_start);
  const legend = document.querySelector(".z2r-pg-legend");
  const steps = [];
  for (let i = 0; i < ticks; i++) {
    const before = pg.snapshot();
    await pg.tick();
    const after = pg.snapshot();
    steps.push({ pusher: before.pusher, plannedAt: after.plannedAt, planLine: after.planLine,
      plan: pg.control.plan });
  }
  return { steps, contract: pg.snapshot().contract, legend: legend.textContent, legendHidden: legend.hidden,
    legendVisible: legend.checkVisibility(), live: document.querySelector(".z2r-pg-status").textContent };
}, 12);

const browser = await launch();
try {
  const { page, log, context } = await openPage(browser);
  await page.goto(url, { waitUntil: "load" });
  await page.evaluate(() => window.z2rPlaygroundStart().then(() => true));
  await page.evaluate(() => { if (!window.z2rPlayground.paused) window.z2rPlayground.togglePause(); });
  while (await page.evaluate(() => window.z2rPlayground.busy)) await page.waitForTimeout(5);
  report.reference = await live(page);
  const label = () => page.textContent(".z2r-pg-policy");
  // The page's answer to a file: loaded, or refused (the report says which; the tests judge it).
  const offer = async (file) => {
    await page.setInputFiles(".z2r-pg-file", file);
    await page.waitForFunction((name) => {
      const text = document.querySelector(".z2r-pg-policy").textContent;
      return text.includes(`Running your policy: ${name}`) || text.startsWith(`${name} is not a policy`);
    }, path.basename(file), { timeout: 15000 });
  };
  for (const file of input.broken) {
    await offer(file);
    report.broken.push({ file, label: await label(), running: (await page.evaluate(() => window.z2rPlayground.snapshot())).policy });
  }
  for (const [i, policy] of input.policies.entries()) {
    await offer(policy.file);
    const chunksUrl = new URL("../../_static/playground/chunks.js", url).href;
    const ran = await page.evaluate(async ({ obs, sequence, chunksUrl }) => {
      const pg = window.z2rPlayground;
      const chunks = [];
      for (const o of obs) chunks.push(Array.from(await pg.policy.run(Float32Array.from(o))));
      const { controller } = await import(chunksUrl); // the very module the page runs
      const control = controller(pg.policy);
      const actions = [], plannedAt = [];
      for (const o of sequence) { actions.push(await control.act(Float32Array.from(o))); plannedAt.push(control.plannedAt); }
      return { chunks, actions, plannedAt };
    }, { obs: policy.obs, sequence: policy.sequence, chunksUrl });
    const shown = await live(page);
    await page.locator(".z2r-playground").scrollIntoViewIfNeeded();
    await page.screenshot({ path: `${artifacts}/playground-chunks-${i}.png` });
    report.policies.push({ file: policy.file, label: await label(), ...ran, ...shown });
  }
  // A broken file while a chunk policy runs: that one keeps running.
  if (input.broken.length && input.policies.length) {
    await offer(input.broken[0]);
    report.brokenWhileChunks = { label: await label(), contract: (await page.evaluate(() => window.z2rPlayground.snapshot())).contract };
  }
  report.console = log.console.filter((m) => m.type === "error").map((m) => m.text).concat(log.pageErrors);
  report.offHost = log.offHost;
  await context.close();
} finally {
  await browser.close();
}
console.log(JSON.stringify(report));
