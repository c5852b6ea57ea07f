// The site as a reader meets it, in headless Chromium: what tests/book/test_site_in_chromium.py asserts
// and benchmarks/bench_playground.py prints.
//
//   node web/test/front_door.mjs SITE_URL CHAPTER_PATH PAGE_PATH... > report.json
//
// For the chapter page: every byte transferred before the reader interacts (the response bodies
// as sent, so a gzip-serving host sends less), when the poster is painted and what the page held
// then (the live table hidden, nothing of it fetched), and the first live frame after Start.
// For every page, at 390 and 1280 px: console errors, responses >= 400, the search controls a
// reader sees, the favicon, code blocks and tables wider than their box, anything wider than
// the page, and the smallest text of plots and of the poster.
import { launch, openPage } from "./chromium.mjs";
import { firstLiveFrameMs, posterPaint, recordResponses } from "./measure.mjs";

const [site, chapter, ...pages] = process.argv.slice(2);
const VIEWPORTS = { 390: { width: 390, height: 844 }, 1280: { width: 1280, height: 900 } };
const report = { pages: {} };

async function layout(page) {
  return page.evaluate(() => {
    const viewport = window.innerWidth;
    const visible = (e) => { const r = e.getBoundingClientRect(); const s = getComputedStyle(e);
      return r.width > 0 && r.height > 0 && s.visibility !== "hidden" && s.display !== "none"; };
    const searches = [...document.querySelectorAll("input[type=search], .search-button, .search-button-field, #searchbox input")]
      .filter((e) => visible(e) && !e.closest(".bd-article-container form")) // search.html: its own form is the page
      .map((e) => e.className || e.tagName);
    const pres = [...document.querySelectorAll(".bd-article div.highlight pre")].map((pre) => ({
      region: Boolean(pre.closest(".z2r-region")),
      text: pre.textContent.split("\n")[0].slice(0, 60),
      overflows: pre.scrollWidth > pre.clientWidth + 1,
      scrolls: getComputedStyle(pre).overflowX === "auto" || getComputedStyle(pre).overflowX === "scroll",
      outside: pre.getBoundingClientRect().right > viewport + 0.5,
    }));
    const tables = [...document.querySelectorAll(".bd-article table")].map((table) => {
      const box = table.closest(".pst-scrollable-table-container") || table;
      const last = table.querySelector("tr > :last-child");
      return { overflows: table.scrollWidth > box.clientWidth + 1,
        scrolls: ["auto", "scroll"].includes(getComputedStyle(box).overflowX),
        outside: box.getBoundingClientRect().right > viewport + 0.5,
        lastColumnReachable: !last || last.getBoundingClientRect().right <= box.getBoundingClientRect().left + box.scrollWidth + 1 };
    });
    // Text of a figure on screen (one folded away, in a closed <details>, has no size yet).
    const textPx = (selector) => [...document.querySelectorAll(selector)].filter((t) => t.closest("svg")
      .getBoundingClientRect().width > 0).map((t) => {
      const ctm = t.getScreenCTM();
      return parseFloat(getComputedStyle(t).fontSize) * (ctm ? Math.hypot(ctm.a, ctm.b) : 1);
    });
    const plotText = textPx(".z2r-plot svg text");
    const posterText = textPx(".z2r-pg-poster svg text");
    const wide = [...document.querySelectorAll(".bd-article *")].filter((e) => e.getBoundingClientRect().right > viewport + 0.5
      && !e.closest("pre, table, .z2r-plot, .pst-scrollable-table-container")).map((e) => `${e.tagName}.${e.className}`);
    const favicon = document.querySelector("link[rel~=icon]");
    return { viewport, searches, pres, tables, plotText: plotText.length ? Math.min(...plotText) : null,
      posterText: posterText.length ? Math.min(...posterText) : null, wide: wide.slice(0, 10),
      pageScrollWidth: document.documentElement.scrollWidth, favicon: favicon ? favicon.href : null };
  });
}

const browser = await launch();
try {
  // Every page at both widths: what a reader sees, and nothing that 404s or logs an error.
  for (const path of [chapter, ...pages]) {
    report.pages[path] = {};
    for (const [name, viewport] of Object.entries(VIEWPORTS)) {
      const { page, log, context } = await openPage(browser, { viewport });
      const responses = recordResponses(page);
      await page.goto(`${site}/${path}`, { waitUntil: "load" });
      await page.waitForLoadState("networkidle");
      const bad = (await responses()).filter((r) => r.status >= 400).map((r) => `${r.status} ${r.url}`);
      report.pages[path][name] = { ...(await layout(page)), bad, failed: log.failed, offHost: log.offHost,
        errors: log.console.filter((m) => m.type === "error").map((m) => m.text).concat(log.pageErrors) };
      await context.close();
    }
  }

  // The chapter page, cold: bytes before interaction, poster paint, first live frame after Start.
  {
    const { page, context } = await openPage(browser);
    const responses = recordResponses(page);
    await page.goto(`${site}/${chapter}`, { waitUntil: "commit" });
    const poster = await posterPaint(page);
    await page.waitForLoadState("load");
    await page.waitForLoadState("networkidle");
    const before = await responses();
    const timing = await page.evaluate(() => ({
      load: performance.getEntriesByType("navigation")[0].loadEventEnd,
      firstContentfulPaint: performance.getEntriesByName("first-contentful-paint")[0]?.startTime ?? null,
      liveHidden: Boolean(document.querySelector(".z2r-pg-live[hidden]")),
      starterVisible: Boolean(document.querySelector(".z2r-pg-starter:not([hidden])")) }));
    const progress = [];
    await page.exposeFunction("z2rProgress", (text) => progress.push(text));
    await page.evaluate(() => {
      const words = document.querySelector(".z2r-pg-progress");
      if (words) new MutationObserver(() => window.z2rProgress(words.textContent))
        .observe(words, { childList: true, characterData: true, subtree: true });
    });
    let live; // a page without a Start button (the playground loading with the page) says so
    try {
      live = { firstFrameAfterStartMs: await firstLiveFrameMs(page) };
    } catch (error) {
      live = { error: String(error).split("\n")[0] };
    }
    const after = await responses();
    report.chapter = { before, timing, poster, posterMs: poster.ms, live, progress: progress.slice(-3), progressCount: progress.length,
      afterStart: after.slice(before.length).map((r) => ({ url: r.url, bytes: r.bytes })) };
    await context.close();
  }

  // The learner's gate: a solution folded after a predict box opens only after the commit.
  {
    const { page, context } = await openPage(browser);
    await page.goto(`${site}/${chapter}`, { waitUntil: "load" });
    report.gate = await page.evaluate(async () => {
      const out = [];
      for (const box of document.querySelectorAll(".z2r-predict")) {
        const section = box.closest("section");
        const folds = [...section.querySelectorAll(".z2r-fold")].filter((f) => box.compareDocumentPosition(f) & Node.DOCUMENT_POSITION_FOLLOWING);
        const shown = () => folds.map((f) => !f.hidden && f.getBoundingClientRect().height > 0);
        const before = shown();
        const locks = section.querySelectorAll(".z2r-locked").length;
        box.querySelector("input[type=radio]")?.click();
        box.querySelector("button")?.click();
        out.push({ heading: section.querySelector("h1, h2, h3").textContent, folds: folds.length, before, locks,
          after: shown(), revealOpen: box.querySelector("details.z2r-predict-reveal").open });
      }
      return out;
    });
    await context.close();
  }
} finally {
  await browser.close();
}
console.log(JSON.stringify(report));
