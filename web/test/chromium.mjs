// Launch Debian's chromium through playwright-core, headless, with the flags the tests and
// benchmarks share: no network services of the browser itself, no GPU, no sandbox (root in CI).
import { execFileSync } from "node:child_process";
import { chromium } from "playwright-core";

export const FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
  "--disable-component-update", "--disable-sync", "--no-first-run"];

export function chromiumPath() {
  if (process.env.CHROMIUM) return process.env.CHROMIUM;
  try {
    return execFileSync("sh", ["-c", "command -v chromium || command -v chromium-browser"], { encoding: "utf8" }).trim();
  } catch {
    throw new Error("no chromium binary on PATH; install it with: apt-get install -y chromium (make test does)");
  }
}

export async function launch() {
  return chromium.launch({ executablePath: chromiumPath(), args: FLAGS, headless: true });
}

/** A page whose every request is recorded; any request not to 127.0.0.1 is aborted and listed. */
export async function openPage(browser, { javaScriptEnabled = true, viewport = { width: 1280, height: 900 },
  hasTouch = false, isMobile = hasTouch } = {}) {
  const context = await browser.newContext({ javaScriptEnabled, viewport, hasTouch, isMobile });
  const page = await context.newPage();
  const log = { console: [], pageErrors: [], offHost: [], failed: [] };
  page.on("console", (message) => log.console.push({ type: message.type(), text: message.text() }));
  page.on("pageerror", (error) => log.pageErrors.push(String(error)));
  page.on("requestfailed", (request) => log.failed.push(request.url()));
  await page.route("**/*", (route) => {
    const url = new URL(route.request().url());
    if (url.protocol === "data:" || url.protocol === "blob:" || url.hostname === "127.0.0.1") return route.continue();
    log.offHost.push(route.request().url());
    return route.abort();
  });
  return { context, page, log };
}
