// Browser test of `clutter annotate` (run by tests/annotate_browser.rs):
// open the page, draw a polygon with the mouse, pick the second object
// class and click a segment, save, reload, and check the page shows the
// saved labels; mark the second class difficult with its box and check the
// box is still ticked after the reload. Prints one JSON line: {"polygon" (as
// recorded), "requested", "segment_click", "class_polygon", "class_segment",
// "labelled_after_reload", "difficult_checked_after_reload"}.
// Usage: node annotate_e2e.mjs URL SCREENSHOT.png
import { createRequire } from "node:module";
const require = createRequire(process.env.PLAYWRIGHT_CORE + "/");
const { chromium } = require("playwright-core");

const [url, shot] = process.argv.slice(2);
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium", args: ["--no-sandbox"] });
try {
  const page = await browser.newPage({ viewport: { width: 1000, height: 560 } });
  page.on("pageerror", (e) => { console.error("page error:", e.message); process.exitCode = 1; });
  await page.goto(url);
  await page.waitForSelector(".frame[data-id='000005']");
  await page.click(".frame[data-id='000005']");
  await page.waitForFunction(() => document.getElementById("status").textContent.includes("frame 000005"));
  const box = await page.locator("#view").boundingBox();
  // Polygon tool (P), four clicks, Enter closes it.
  await page.keyboard.press("p");
  const polygon = [[120.5, 300.5], [260.5, 290.5], [250.5, 400.5], [130.5, 410.5]];
  for (const [x, y] of polygon) await page.mouse.click(box.x + x, box.y + y);
  // The vertices as the page recorded them from the mouse events.
  const drawn = await page.evaluate(() => S.poly.map((p) => [...p]));
  await page.keyboard.press("Enter");
  const classPolygon = await page.evaluate(() => S.cls);
  // Second object class (key 2), segment tool (S), click a segment.
  await page.keyboard.press("2");
  const classSegment = await page.evaluate(() => S.cls);
  await page.keyboard.press("s");
  const click = [300.5, 150.5];
  await page.mouse.click(box.x + click[0], box.y + click[1]);
  await page.waitForFunction(() => document.getElementById("status").textContent.startsWith("segment"));
  await page.keyboard.press("Control+s");
  await page.waitForFunction(() => document.getElementById("status").textContent.includes("saved frame 000005"));
  // The second class marked difficult with its box beside the name.
  await page.click(".cls:nth-child(2) .hard");
  await page.waitForFunction(() => document.getElementById("status").textContent.includes("is difficult in frame 000005"));
  await page.screenshot({ path: shot });
  await page.reload();
  await page.waitForSelector(".frame[data-id='000005']");
  await page.click(".frame[data-id='000005']");
  await page.waitForFunction(() => document.getElementById("status").textContent.includes("frame 000005"));
  const labelledAfterReload = await page.evaluate(() => S.labels.reduce((n, v) => n + (v > 0 ? 1 : 0), 0));
  const checkedAfterReload = await page.evaluate(() => [...document.querySelectorAll(".cls")].filter((d) => d.querySelector(".hard").checked).map((d) => +d.dataset.k));
  console.log(JSON.stringify({ polygon: drawn, requested: polygon, segment_click: click, class_polygon: classPolygon, class_segment: classSegment, labelled_after_reload: labelledAfterReload, difficult_checked_after_reload: checkedAfterReload }));
} finally {
  await browser.close();
}
