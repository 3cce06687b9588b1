// Times a `nephele view` folder in headless Chromium with SwiftShader's software WebGL2 (the
// numbers of docs/viewer.md): load to the first picture and to the full default frame (median of
// RUNS page loads), then the frame time of a few views (the globe's for a whole-Earth model).
// Usage: NODE_PATH=build/web/npm/node_modules node scripts/viewer-timing.cjs VIEWER_DIR [RUNS]
"use strict";
const fs = require("fs");
const os = require("os");
const path = require("path");
const { chromium } = require("playwright-core");

const dir = path.resolve(process.argv[2]);
const runs = Number(process.argv[3] || 3);
const median = (v) => [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)];

(async () => {
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "nephele-chromium-"));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: "/usr/bin/chromium", headless: true, viewport: { width: 2400, height: 1400 },
    args: ["--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
      "--disable-gpu-sandbox", "--disable-background-networking", "--disable-component-update", "--disable-sync",
      "--no-first-run"],
  });
  try {
    const loads = { previewMs: [], frameMs: [] };
    let page;
    for (let i = 0; i < runs; ++i) {
      if (page) await page.close();
      page = await context.newPage();
      await page.goto("file://" + path.join(dir, "index.html"));
      if (!(await page.evaluate(() => window.nephele.ready))) throw new Error(await page.locator("#message").textContent());
      await page.evaluate(() => window.nephele.full);
      const t = await page.evaluate(() => window.nephele.timings);
      loads.previewMs.push(t.previewMs);
      loads.frameMs.push(t.frameMs);
      console.log(`load ${i + 1}: ${JSON.stringify(t, (k, v) => (typeof v === "number" ? Math.round(v) : v))}`);
    }
    console.log(`load, median of ${runs}: first picture ${median(loads.previewMs).toFixed(0)} ms, ` +
      `full default frame ${median(loads.frameMs).toFixed(0)} ms`);
    const globe = await page.evaluate(() => Boolean(window.nepheleScene.meta.globe));  // a whole-Earth model
    const views = globe
      ? [{ size: "512x512" }, {}, { "eye-latlon": "20,-30", altitude: 20000, "sun-latlon": "15,50" }, { size: "1920x1080" }]
      : [{ view: "satellite" }, { view: "oblique", size: "640x360" }, { view: "oblique" },
        { view: "oblique", size: "1920x1080" }];
    for (const flags of views) {
      const r = await page.evaluate((f) => window.nephele.setView(f), flags);
      const ms = await page.evaluate(() => window.nephele.timeFrames(2));
      console.log(`frame ${r.size.join("x")} (${r.flags.command}): ${ms.toFixed(0)} ms`);
    }
    console.log(JSON.stringify(await page.evaluate(() => window.nephele.info())));
  } finally {
    await context.close();
    fs.rmSync(userDataDir, { recursive: true, force: true });
  }
})().catch((e) => {
  console.error(e);
  process.exit(1);
});
