// What a page looks like on a phone and a laptop, in light and dark: what
// tests/book/test_page_fit_in_chromium.py asserts (and the front-door test, for the real book).
//
//   node web/test/page_fit.mjs SITE_URL PAGE_PATH... > report.json
//
// For each page, at 390 and 1280 px and in each `prefers-color-scheme`:
// - fit: the page's scroll width, every element whose right edge is past the viewport and not
//   inside a box that scrolls or clips it, each figure's box (plots, the poster, images) and the
//   smallest text of a figure on screen, each code block (wraps? scrolls? stays in the viewport?)
//   and each table (fits, or scrolls in its own box);
// - predict boxes: whether each option's text is a <label> for its radio, how tall each
//   option's target is, and whether a tap on the middle of the option's words selects it;
// - contrast: every visible text node's colour against its effective background (the
//   backgrounds of its ancestors composited), WCAG 2 ratio, 4.5 (3 for large text) required;
//   text inside an <svg> is left out (a figure paints its own background);
// - the top of the page: the first row that holds anything visible (text, an icon, a control),
//   and the theme's icons (each drawn, with a width).
// For the first page, cold, at 1280 px: every byte transferred before the reader interacts.
import { launch, openPage } from "./chromium.mjs";
import { recordResponses } from "./measure.mjs";

const [site, ...pages] = process.argv.slice(2);
const VIEWPORTS = { 390: { width: 390, height: 844 }, 1280: { width: 1280, height: 900 } };
const SCHEMES = ["light", "dark"];

function measure() {
  const viewport = window.innerWidth;
  const shown = (e) => {
    if (e.closest("[hidden], details:not([open]) > :not(summary)")) return false;
    const s = getComputedStyle(e);
    const r = e.getBoundingClientRect();
    return r.width > 0 && r.height > 0 && s.visibility !== "hidden" && s.display !== "none";
  };
  const name = (e) => `${e.tagName.toLowerCase()}${e.id ? "#" + e.id : ""}${typeof e.className === "string"
    && e.className ? "." + e.className.trim().split(/\s+/).join(".") : ""}`;
  // A box that keeps its content in: it scrolls or clips sideways, and is itself in the viewport.
  const held = (e) => {
    for (let a = e.parentElement; a && a !== document.body; a = a.parentElement) {
      if (getComputedStyle(a).overflowX !== "visible" && a.getBoundingClientRect().right <= viewport + 0.5) return true;
    }
    return false;
  };
  const outside = [...document.body.querySelectorAll("*")].filter((e) => shown(e)
    && e.getBoundingClientRect().right > viewport + 0.5 && !held(e)).map(name);

  const textPx = (svg) => {
    const sizes = [...svg.querySelectorAll("text")].map((t) => {
      const ctm = t.getScreenCTM();
      return parseFloat(getComputedStyle(t).fontSize) * (ctm ? Math.hypot(ctm.a, ctm.b) : 1);
    });
    return sizes.length ? Math.min(...sizes) : null;
  };
  const figures = [...document.querySelectorAll(".bd-article .z2r-plot svg, .bd-article .z2r-pg-poster svg,"
    + " .bd-article img")].filter(shown).map((f) => {
    const r = f.getBoundingClientRect();
    const box = f.parentElement;
    return { what: f.closest(".z2r-plot") ? "plot" : f.closest(".z2r-pg-poster") ? "poster" : "image",
      left: r.left, right: r.right, width: r.width, height: r.height,
      fits: r.left >= -0.5 && r.right <= viewport + 0.5 && box.scrollWidth <= box.clientWidth + 1,
      minTextPx: f.tagName === "svg" ? textPx(f) : null };
  });

  const code = [...document.querySelectorAll(".bd-article div.highlight pre")].filter(shown).map((pre) => {
    const s = getComputedStyle(pre);
    const lines = pre.textContent.replace(/\n$/, "").split("\n").length;
    const lineHeight = parseFloat(s.lineHeight);
    const padding = parseFloat(s.paddingTop) + parseFloat(s.paddingBottom);
    return { region: Boolean(pre.closest(".z2r-region")), text: pre.textContent.split("\n")[0].slice(0, 50),
      whiteSpace: s.whiteSpace, lines, renderedLines: Math.round((pre.clientHeight - padding) / lineHeight),
      overflows: pre.scrollWidth > pre.clientWidth + 1, scrolls: ["auto", "scroll"].includes(s.overflowX),
      outside: pre.getBoundingClientRect().right > viewport + 0.5 };
  });
  const tables = [...document.querySelectorAll(".bd-article table")].filter(shown).map((table) => {
    let box = table;
    for (let a = table; a && !a.classList.contains("bd-article"); a = a.parentElement) {
      if (["auto", "scroll"].includes(getComputedStyle(a).overflowX)) { box = a; break; }
    }
    return { overflows: table.scrollWidth > box.clientWidth + 1 || table.getBoundingClientRect().right
      > box.getBoundingClientRect().right + 1, scrolls: ["auto", "scroll"].includes(getComputedStyle(box).overflowX),
    outside: box.getBoundingClientRect().right > viewport + 0.5 };
  });

  const options = [...document.querySelectorAll(".z2r-predict-options > li")].filter(shown).map((li) => {
    const radio = li.querySelector("input[type=radio]");
    const label = radio && (radio.closest("label") || (radio.id && document.querySelector(`label[for="${radio.id}"]`)));
    const words = li.textContent.trim();
    const target = label && label.contains(radio) ? label.getBoundingClientRect() : radio?.getBoundingClientRect();
    return { radio: Boolean(radio), labelled: Boolean(label) && label.textContent.trim() === words && words.length > 0,
      targetHeight: target ? target.height : 0, text: words.slice(0, 40) };
  });

  // WCAG 2 relative luminance and contrast.
  const parse = (c) => {
    const m = c.match(/rgba?\(([^)]+)\)/);
    if (!m) return null; // color(...) etc.: not produced by these stylesheets
    const [r, g, b, a = 1] = m[1].split(/[ ,/]+/).filter(Boolean).map(Number);
    return [r, g, b, a];
  };
  const over = (top, bottom) => { const a = top[3]; return [0, 1, 2].map((i) => top[i] * a + bottom[i] * (1 - a)).concat(1); };
  const lum = ([r, g, b]) => { const f = (v) => { v /= 255; return v <= 0.03928 ? v / 12.92 : ((v + 0.055) / 1.055) ** 2.4; };
    return 0.2126 * f(r) + 0.7152 * f(g) + 0.0722 * f(b); };
  const ratio = (x, y) => { const [a, b] = [lum(x), lum(y)].sort((p, q) => q - p); return (a + 0.05) / (b + 0.05); };
  const background = (e) => {
    const layers = [];
    for (let a = e; a; a = a.parentElement) {
      const c = parse(getComputedStyle(a).backgroundColor);
      if (c && c[3] > 0) { layers.push(c); if (c[3] >= 1) break; }
    }
    let bg = [255, 255, 255, 1]; // the canvas behind everything
    for (const layer of layers.reverse()) bg = over(layer, bg);
    return bg;
  };
  const opacity = (e) => { let o = 1; for (let a = e; a; a = a.parentElement) o *= parseFloat(getComputedStyle(a).opacity); return o; };
  const low = [];
  let checked = 0;
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let node = walker.nextNode(); node; node = walker.nextNode()) {
    const e = node.parentElement;
    // text inside a figure is the figure's; a disabled control is exempt (WCAG 1.4.3)
    if (!e || !node.textContent.trim() || e.closest("svg, script, style, noscript, .visually-hidden, .sr-only, :disabled")) continue;
    if (!shown(e)) continue;
    const range = document.createRange();
    range.selectNodeContents(node);
    const rect = range.getBoundingClientRect();
    if (rect.width < 1 || rect.height < 1) continue;
    const s = getComputedStyle(e);
    if (s.clip === "rect(0px, 0px, 0px, 0px)" || s.clipPath === "inset(50%)") continue; // screen-reader text
    const bg = background(e);
    const fg = parse(s.color);
    if (!fg) continue;
    const alpha = fg[3] * opacity(e);
    const seen = over([fg[0], fg[1], fg[2], alpha], bg);
    const px = parseFloat(s.fontSize);
    const large = px >= 24 || (px >= 18.66 && Number(s.fontWeight) >= 700);
    const need = large ? 3 : 4.5;
    const value = ratio(seen, bg);
    checked += 1;
    if (value < need) {
      const key = `${name(e)} ${s.color} on rgb(${bg.slice(0, 3).map(Math.round).join(", ")})`;
      const entry = low.find((l) => l.key === key);
      if (entry) entry.count += 1;
      else low.push({ key, text: node.textContent.trim().slice(0, 40), ratio: Math.round(value * 100) / 100, need, count: 1 });
    }
  }

  // The first row of the page that holds anything visible, scrolled to the top.
  const tops = [];
  const texts = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let node = texts.nextNode(); node; node = texts.nextNode()) {
    if (!node.textContent.trim() || !node.parentElement || !shown(node.parentElement)) continue;
    const range = document.createRange();
    range.selectNodeContents(node);
    const r = range.getBoundingClientRect();
    if (r.width >= 1 && r.height >= 1 && r.bottom > 0 && r.right > 0) tops.push(r.top + window.scrollY);
  }
  for (const e of document.body.querySelectorAll("i, svg, img, button, input, label, canvas")) {
    const r = e.getBoundingClientRect();
    if (shown(e) && r.bottom > 0 && r.right > 0) tops.push(r.top + window.scrollY);
  }
  const header = document.querySelector(".bd-header");
  // The theme's icons (<i class="fa-solid fa-bars">...), drawn from its web font: each has a width.
  const icons = [...document.querySelectorAll("i[class*='fa-'], span[class*='fa-']")].filter((e) => {
    const s = getComputedStyle(e);
    return s.display !== "none" && s.visibility !== "hidden" && !e.closest("[hidden], .bd-header, dialog:not([open])")
      && e.closest("button, a")?.getBoundingClientRect().width > 0;
  }).map((e) => ({ icon: [...e.classList].filter((c) => c.startsWith("fa-")).join(" "),
    width: e.getBoundingClientRect().width, glyph: getComputedStyle(e, "::before").content,
    font: getComputedStyle(e).fontFamily }));
  const iconFont = document.fonts.check('900 16px "Font Awesome 6 Free"');
  return { viewport, pageScrollWidth: document.documentElement.scrollWidth, outside: outside.slice(0, 20),
    outsideCount: outside.length, figures, code, tables, options, contrast: { checked, low,
      lowCount: low.reduce((n, l) => n + l.count, 0) }, theme: document.documentElement.dataset.theme || null,
    firstContentTop: Math.min(...tops), header: header && shown(header) ? header.getBoundingClientRect().height : 0,
    icons, iconFont };
}

// A tap on the middle of an option's words, not on its radio.
async function tapWords(page) {
  const points = await page.evaluate(() => [...document.querySelectorAll(".z2r-predict-options > li")].map((li) => {
    const walker = document.createTreeWalker(li, NodeFilter.SHOW_TEXT);
    let last = null;
    for (let n = walker.nextNode(); n; n = walker.nextNode()) if (n.textContent.trim()) last = n;
    if (!last) return null;
    const range = document.createRange();
    range.selectNodeContents(last);
    const r = range.getClientRects()[0];
    return r ? { id: li.closest(".z2r-predict").id, index: [...li.parentElement.children].indexOf(li),
      x: r.left + r.width / 2, y: r.top + r.height / 2 } : null;
  }).filter(Boolean));
  const taps = [];
  for (const point of points) {
    const y = await page.evaluate(({ id, index }) => {
      const li = document.getElementById(id).querySelectorAll(".z2r-predict-options > li")[index];
      li.scrollIntoView({ block: "center" });
      const walker = document.createTreeWalker(li, NodeFilter.SHOW_TEXT);
      let last = null;
      for (let n = walker.nextNode(); n; n = walker.nextNode()) if (n.textContent.trim()) last = n;
      const range = document.createRange();
      range.selectNodeContents(last);
      const r = range.getClientRects()[0];
      return { x: r.left + r.width / 2, y: r.top + r.height / 2 };
    }, point);
    await page.mouse.click(y.x, y.y);
    taps.push(await page.evaluate(({ id, index }) => {
      const li = document.getElementById(id).querySelectorAll(".z2r-predict-options > li")[index];
      const radio = li.querySelector("input[type=radio]");
      return Boolean(radio && radio.checked);
    }, point));
  }
  return taps;
}

const report = { pages: {} };
const browser = await launch();
try {
  for (const path of pages) {
    report.pages[path] = {};
    for (const [width, viewport] of Object.entries(VIEWPORTS)) {
      for (const scheme of SCHEMES) {
        const { page, context, log } = await openPage(browser, { viewport });
        await page.emulateMedia({ colorScheme: scheme });
        await page.goto(`${site}/${path}`, { waitUntil: "load" });
        await page.waitForLoadState("networkidle");
        await page.evaluate(() => document.fonts.ready.then(() => true));
        const view = await page.evaluate(measure);
        view.taps = scheme === "light" ? await tapWords(page) : null;
        view.errors = log.console.filter((m) => m.type === "error").map((m) => m.text).concat(log.pageErrors);
        report.pages[path][`${width}-${scheme}`] = view;
        await context.close();
      }
    }
  }
  // The first page, cold, at 1280 px: what it transfers before the reader does anything.
  {
    const { page, context } = await openPage(browser);
    const responses = recordResponses(page);
    await page.goto(`${site}/${pages[0]}`, { waitUntil: "load" });
    await page.waitForLoadState("networkidle");
    await page.waitForTimeout(500);
    const before = await responses();
    report.before = { bytes: before.reduce((sum, r) => sum + Math.max(0, r.bytes), 0),
      largest: before.sort((a, b) => b.bytes - a.bytes).slice(0, 8).map((r) => ({ url: r.url.replace(site, ""),
        bytes: r.bytes })), count: before.length };
    await context.close();
  }
} finally {
  await browser.close();
}
console.log(JSON.stringify(report));
