// The recorder (measure.mjs) while requests keep finishing as their context closes, as a built
// page's late requests do under load: the script must not crash with "Target page, context or
// browser has been closed". Prints {"snapshots": [n, ...]}, the requests each snapshot held.
//
//   node web/test/late_requests.mjs
import http from "node:http";
import { launch, openPage } from "./chromium.mjs";
import { recordResponses } from "./measure.mjs";

const server = http.createServer((request, response) => {
  if (request.url.startsWith("/tiny")) return response.end("x");
  response.setHeader("content-type", "text/html");
  // eight fetch loops that never stop: some request is always finishing
  response.end("<script>let i = 0; const go = () => fetch('/tiny?' + i++).then(go);"
    + " for (let k = 0; k < 8; k++) go();</script>busy");
}).listen(0, "127.0.0.1");
await new Promise((resolve) => server.on("listening", resolve));
const browser = await launch();
const snapshots = [];
try {
  for (let n = 0; n < 5; n++) {
    const { page, context } = await openPage(browser);
    const responses = recordResponses(page);
    await page.goto(`http://127.0.0.1:${server.address().port}/`, { waitUntil: "load" });
    await new Promise((resolve) => setTimeout(resolve, 200));
    snapshots.push((await responses()).length);
    await context.close();
  }
  await new Promise((resolve) => setTimeout(resolve, 500)); // the late lookups settle
} finally {
  await browser.close();
  server.close();
}
console.log(JSON.stringify({ snapshots }));
