// Measurements the front-door test and the benchmark share.

/** Record every response of PAGE; the returned function resolves to [{url, status, bytes}], the
 * bytes being the response body as sent (compressed, where the server compresses), for the
 * requests finished so far.
 *
 * A request can finish while its context closes (under load, a page's late requests still do
 * after the last snapshot): looking it up then fails with a TargetClosedError, which in an event
 * handler nobody awaits would crash the whole script. Such a request is in no snapshot, so it is
 * dropped; any other failure fails the snapshot that includes it. */
export function recordResponses(page) {
  const responses = [];
  page.on("requestfinished", (request) => {
    const entry = (async () => {
      const response = await request.response();
      const sizes = await request.sizes();
      return { url: request.url(), status: response ? response.status() : 0, bytes: sizes.responseBodySize };
    })().catch((error) => {
      if (error.name === "TargetClosedError") return null;
      throw error;
    });
    entry.catch(() => {}); // handled when a snapshot awaits it, not as an unhandled rejection
    responses.push(entry);
  });
  return async () => (await Promise.all(responses)).filter((r) => r !== null);
}

/** When the poster has been painted (the first frame after the poster's SVG is in the document
 * with a size), and what the page held at that moment: {ms} from navigation start, whether the
 * live table was still hidden and its Start button shown, and every resource fetched by then.
 * Call right after goto(..., "commit"). */
export async function posterPaint(page) {
  return page.evaluate(() => new Promise((resolve) => {
    const look = () => {
      const svg = document.querySelector(".z2r-pg-poster svg");
      if (svg && svg.getBoundingClientRect().width > 0) {
        requestAnimationFrame(() => requestAnimationFrame(() => resolve({
          ms: performance.now(),
          liveHidden: Boolean(document.querySelector(".z2r-pg-live[hidden]")),
          starterVisible: Boolean(document.querySelector(".z2r-pg-starter:not([hidden])")),
          fetched: performance.getEntriesByType("resource").map((e) => e.name),
        })));
      } else requestAnimationFrame(look);
    };
    look();
  }));
}

/** Milliseconds from navigation start until the poster has been painted (see posterPaint). */
export async function posterPaintMs(page) {
  return (await posterPaint(page)).ms;
}

/** Press Start; milliseconds from the press to the first live frame. */
export async function firstLiveFrameMs(page) {
  await page.waitForSelector("[data-action=start]", { state: "attached", timeout: 5000 });
  await page.locator("[data-action=start]").scrollIntoViewIfNeeded();
  await page.click("[data-action=start]");
  await page.evaluate(() => window.z2rPlaygroundStart().then(() => true));
  await page.waitForFunction(() => window.z2rPlayground.snapshot().firstFrameMs !== null);
  return page.evaluate(() => window.z2rPlayground.firstFrameMs - window.z2rPlayground.startedAt);
}
