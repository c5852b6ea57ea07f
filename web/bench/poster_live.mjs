// The playground's live run against its poster, in headless Chromium, for
// curriculum/phase1_imitation/ch1.1_bc/poster_live.py (and tests/web/test_poster_live.py).
//
//   node web/bench/poster_live.mjs INPUT.json > report.json
//
// INPUT: {pages: [{slug, url, poster: {seed, start, obs, actions, states}, starts: [{seed, start}]}]}: each
// page's URL, its poster's rollout in Python (the observation before each step, the action sent, and MuJoCo's
// integration state at the start and after each step) and more starts to play. For each page, with the page's
// own loop halted, the page's own code plays the poster's start twice, each from a fresh controller (a
// denoiser's noise stream from its seed, as when the page loads), one tick() at a time, and records each
// step's observation and action (Playground.trace) and the state after it; then the page's controller is fed
// Python's observations in Python's order (the policy on the same observations), and the page's PushT steps
// from each of Python's states with Python's action (the physics on the same actions). Each other start is
// played once: its steps, success and final position error. Prints one JSON report:
// {browser, pages: [{slug, live: [trace, trace], policyOnPython: [action], physicsOnPython: [state],
// starts: [{seed, steps, success, pos_err}], consoleErrors}]}.
import fs from "node:fs";
import { launch, openPage } from "../test/chromium.mjs";

const [inputPath] = process.argv.slice(2);
const input = JSON.parse(fs.readFileSync(inputPath, "utf8"));
const browser = await launch();
const report = { browser: browser.version(), pages: [] };
try {
  for (const entry of input.pages) {
    const { page, log, context } = await openPage(browser);
    await page.goto(entry.url, { waitUntil: "load" });
    await page.evaluate(() => window.z2rPlaygroundStart().then(() => true));
    const result = await page.evaluate(async ({ poster, starts }) => {
      const pg = window.z2rPlayground;
      pg.halt();
      while (pg.busy) await new Promise((r) => setTimeout(r, 5));
      const fresh = (start) => { // the page's own reset, then the start drawn in Python
        pg.setPolicy(pg.policy);
        pg.reset(pg.startIndex);
        pg.sim.reset(start);
        pg.trail = [pg.sim.pusherXY()];
      };
      const play = async (start, traced) => {
        fresh(start);
        const states = [Array.from(pg.sim.getState())];
        pg.trace = traced ? [] : null;
        let ticks = 0;
        while (await pg.tick()) {
          if (traced) states.push(Array.from(pg.sim.getState()));
          if (++ticks > pg.config.env.max_steps) throw new Error("the episode did not end at max_steps");
        }
        const info = pg.sim.info(), trace = pg.trace;
        pg.trace = null;
        const out = { steps: pg.sim.steps, success: info.success, pos_err: info.pos_err, ended: pg.ended };
        return traced ? { ...out, obs: trace.map((s) => s.obs), actions: trace.map((s) => s.action), states } : out;
      };
      const live = [await play(poster.start, true), await play(poster.start, true)];
      fresh(poster.start);
      const policyOnPython = [];
      for (const obs of poster.obs) policyOnPython.push(Array.from(await pg.control.act(Float32Array.from(obs))));
      const physicsOnPython = [];
      for (let i = 0; i < poster.actions.length; i++) {
        pg.sim.setState(poster.states[i]);
        pg.sim.step(poster.actions[i]);
        physicsOnPython.push(Array.from(pg.sim.getState()));
      }
      const played = [];
      for (const { seed, start } of starts) played.push({ seed, ...(await play(start, false)) });
      return { live, policyOnPython, physicsOnPython, starts: played };
    }, { poster: entry.poster, starts: entry.starts });
    report.pages.push({ slug: entry.slug, ...result,
      consoleErrors: [...log.console.filter((m) => m.type === "error").map((m) => m.text), ...log.pageErrors] });
    await context.close();
  }
} catch (error) {
  report.error = String(error && error.stack ? error.stack : error);
} finally {
  await browser.close();
}
process.stdout.write(JSON.stringify(report));
if (report.error) process.exitCode = 1;
