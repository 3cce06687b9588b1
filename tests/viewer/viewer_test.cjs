// The viewer in a real browser (Debian's Chromium, headless, software WebGL2 through SwiftShader,
// driven by playwright-core): the page opened from disk draws what `nephele render` draws for the
// same flags (correlation >= 0.95, mean absolute difference <= 0.05 on 0-1 sRGB), with no console
// error, and a broken scene or flag gives a visible message; or (mode load) it shows its first
// picture within the load-time goal.
// Usage: node viewer_test.cjs WORK_DIR [views|load]   (tests/viewer/viewer_test.sh prepares WORK_DIR)
"use strict";
const fs = require("fs");
const os = require("os");
const path = require("path");
const zlib = require("zlib");
const { execFileSync } = require("child_process");
const { chromium } = require("playwright-core");

const work = process.argv[2];
// "views": the pictures, the messages and the console (ctest viewer); "load": the load-time goal
// alone, a measurement run by hand (docs/viewer.md), not a ctest.
const mode = process.argv[3] || "views";
const cases = JSON.parse(fs.readFileSync(path.join(work, "cases.json"), "utf8"));
const LOAD_GOAL_MS = 3000;

// 8-bit RGB or RGBA, non-interlaced PNG -> {width, height, rgb: Float32Array 0-1}.
function readPng(file) {
  const buf = fs.readFileSync(file);
  let pos = 8, width = 0, height = 0, type = 0;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos), name = buf.toString("latin1", pos + 4, pos + 8);
    const data = buf.subarray(pos + 8, pos + 8 + len);
    if (name === "IHDR") {
      width = data.readUInt32BE(0);
      height = data.readUInt32BE(4);
      if (data[8] !== 8 || data[12] !== 0) throw new Error(`${file}: only 8-bit non-interlaced PNG`);
      type = data[9];
    } else if (name === "IDAT") idat.push(data);
    pos += 12 + len;
  }
  const channels = type === 6 ? 4 : type === 2 ? 3 : 0;
  if (!channels) throw new Error(`${file}: PNG colour type ${type}`);
  const raw = zlib.inflateSync(Buffer.concat(idat)), stride = width * channels;
  const px = Buffer.alloc(height * stride);
  for (let y = 0; y < height; ++y) {
    const f = raw[y * (stride + 1)], src = y * (stride + 1) + 1, dst = y * stride;
    for (let x = 0; x < stride; ++x) {
      const a = x >= channels ? px[dst + x - channels] : 0, b = y > 0 ? px[dst - stride + x] : 0;
      const c = x >= channels && y > 0 ? px[dst - stride + x - channels] : 0;
      let v = raw[src + x];
      if (f === 1) v += a;
      else if (f === 2) v += b;
      else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) {
        const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
        v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      px[dst + x] = v & 255;
    }
  }
  const rgb = new Float32Array(width * height * 3);
  for (let i = 0; i < width * height; ++i)
    for (let c = 0; c < 3; ++c) rgb[3 * i + c] = px[i * channels + c] / 255;
  return { width, height, rgb };
}

function compare(a, b) {
  if (a.width !== b.width || a.height !== b.height)
    throw new Error(`sizes differ: ${a.width}x${a.height} vs ${b.width}x${b.height}`);
  const n = a.rgb.length;
  let sa = 0, sb = 0, mad = 0;
  for (let i = 0; i < n; ++i) {
    sa += a.rgb[i];
    sb += b.rgb[i];
    mad += Math.abs(a.rgb[i] - b.rgb[i]);
  }
  const ma = sa / n, mb = sb / n;
  let cov = 0, va = 0, vb = 0;
  for (let i = 0; i < n; ++i) {
    const da = a.rgb[i] - ma, db = b.rgb[i] - mb;
    cov += da * db;
    va += da * da;
    vb += db * db;
  }
  return { correlation: cov / Math.sqrt(va * vb), mad: mad / n };
}

async function main() {
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "nephele-chromium-"));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: "/usr/bin/chromium",
    headless: true,
    viewport: { width: 1800, height: 1000 },
    args: ["--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
      "--disable-gpu-sandbox", "--disable-background-networking", "--disable-component-update", "--disable-sync",
      "--no-first-run"],
  });
  let failures = 0;
  const check = (ok, what) => {
    console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
    if (!ok) failures += 1;
  };
  try {
    const page = await context.newPage();
    const errors = [];
    page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    page.on("pageerror", (e) => errors.push(String(e)));
    const url = "file://" + path.resolve(work, "viewer", "index.html");
    await page.goto(url);
    const ready = await page.evaluate(() => window.nephele.ready);
    check(ready === true, `the page loads (${await page.locator("#message").textContent()})`);
    await page.evaluate(() => window.nephele.full);
    // Milliseconds from the navigation's start (performance.now() in the page).
    const t = await page.evaluate(() => window.nephele.timings);
    const info = await page.evaluate(() => window.nephele.info());
    console.log(`renderer: ${info.renderer}; lattice ${info.lattice.join(" x ")}; float linear ${info.floatLinear}`);
    console.log(`load (ms from navigation): scripts ${t.scriptsMs.toFixed(0)}, WebGL context ${t.contextMs.toFixed(0)}, ` +
      `volume decoded ${t.decodedMs.toFixed(0)}, ` +
      `textures ${t.setupMs.toFixed(0)}, sun lattices ${t.sunMs.toFixed(0)}, first picture ${t.previewMs.toFixed(0)}, ` +
      `full 1280x720 frame ${t.frameMs.toFixed(0)}`);
    if (mode === "load")
      check(t.previewMs <= LOAD_GOAL_MS,
        `load to the first picture (default view, 1/8 resolution): ${t.previewMs.toFixed(0)} ms (goal <= ${LOAD_GOAL_MS})`);
    else await checkViews(context, page, check, errors, url);
  } finally {
    await context.close();
    fs.rmSync(userDataDir, { recursive: true, force: true });
  }
  if (failures) {
    console.log(`${failures} check(s) failed`);
    process.exit(1);
  }
}

// The pictures against `nephele render`, the flags line, the console, and the messages.
async function checkViews(context, page, check, errors, url) {
  {
    const pages = {};  // a case with its own folder (another `nephele view`) gets a page of its own
    for (const c of cases.views) {
      let p = page;
      if (c.dir && pages[c.dir]) p = pages[c.dir];
      else if (c.dir) {
        p = pages[c.dir] = await context.newPage();
        p.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
        p.on("pageerror", (e) => errors.push(String(e)));
        await p.goto("file://" + path.resolve(work, c.dir, "index.html") + (c.fragment ? `#${c.fragment}` : ""));
        check(await p.evaluate(() => window.nephele.ready), `${c.dir} loads`);
        await p.evaluate(() => window.nephele.full);
      }
      const result = await p.evaluate((f) => window.nephele.setView(f), c.flags);
      const shot = path.join(work, `viewer_${c.name}.png`);
      await p.locator("#view").screenshot({ path: shot });
      const frameMs = await p.evaluate(() => window.nephele.timeFrames(1));
      const m = compare(readPng(shot), readPng(path.join(work, `render_${c.name}.png`)));
      console.log(`${c.name}: ${result.size.join("x")}, flags ${result.flags.command}; frame ${frameMs.toFixed(0)} ms`);
      if (c.command)
        check(result.flags.command === c.command, `${c.name}: the flags line is render's command (${c.command})`);
      check(m.correlation >= 0.95 && m.mad <= 0.05,
        `${c.name}: correlation ${m.correlation.toFixed(4)} (>= 0.95), mean abs difference ${m.mad.toFixed(4)} (<= 0.05)`);
    }
    for (const p of Object.values(pages)) await p.close();
    const flags = await page.evaluate(() => window.nephele.flags().command);
    check(/--sun-elevation/.test(flags), `the render flags line: ${flags}`);
    check(await page.locator("#time").isHidden(), "a single model's page shows no time slider");
    if (cases.animation) await checkAnimation(context, check, errors);
    check(errors.length === 0, `no console error${errors.length ? ": " + errors.join(" | ") : ""}`);

    // A bad flag in the fragment: a visible message naming it, and the default view; so is a
    // light the page does not draw (--multiple-scattering faces, nephele render's default).
    for (const [fragment, expect] of [["sun-elevation=high", "--sun-elevation must be a number"],
                                      ["multiple-scattering=faces", "--multiple-scattering faces is not drawn by the viewer"]]) {
      const p = await context.newPage();
      await p.goto(url + "#" + fragment);
      const ok = await p.evaluate(() => window.nephele.ready);
      const message = p.locator("#message");
      const text = (await message.isVisible()) ? await message.textContent() : "";
      check(ok === true && text.includes(expect), `a bad fragment: '${text}'`);
      await p.evaluate(() => window.nephele.full);
      await p.close();
    }

    // A scene that is not nephele's, and a folder without one: a visible message.
    for (const [dir, expect] of cases.broken) {
      const p = await context.newPage();
      await p.goto("file://" + path.resolve(work, dir, "index.html"));
      const ok = await p.evaluate(() => window.nephele.ready);
      const message = p.locator("#message");
      const text = (await message.isVisible()) ? await message.textContent() : "";
      check(ok === false && text.includes(expect), `${dir}: a visible message: '${text}'`);
      await p.close();
    }
  }
}

// An animation's viewer: the time slider changes the picture (and the flags line and fragment
// follow the frame); a frame's picture matches `nephele render` of that frame's model
// (DIR/frame_NNNN.json) run with the page's own flags line; a frame out of range in the fragment
// gives a visible message.
async function checkAnimation(context, check, errors) {
  const a = cases.animation, start = Date.now();
  const p = await context.newPage();
  p.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  p.on("pageerror", (e) => errors.push(String(e)));
  const url = "file://" + path.resolve(work, a.dir, "index.html");
  const frameFlags = (frame) => ({ ...a.flags, frame: String(frame) });
  // Opened at the first frame and view (the fragment), so that its first full frame is small.
  await p.goto(url + "#" + Object.entries(frameFlags(a.frames[0])).map(([k, v]) => `${k}=${v}`).join("&"));
  check(await p.evaluate(() => window.nephele.ready), `${a.dir} loads`);
  await p.evaluate(() => window.nephele.full);
  check(await p.locator("#time").isVisible(), `${a.dir}: the time slider and play button are shown`);
  // The slider: frame a.frames[0] drawn through setView, then the slider moved to a.frames[1].
  await p.evaluate((f) => window.nephele.setView(f), frameFlags(a.frames[0]));
  const shot0 = path.join(work, `viewer_anim_frame${a.frames[0]}.png`);
  await p.locator("#view").screenshot({ path: shot0 });
  await p.locator("#frame").fill(String(a.frames[1]));
  await p.evaluate(() => window.nephele.idle());
  const shot1 = path.join(work, `viewer_anim_frame${a.frames[1]}.png`);
  await p.locator("#view").screenshot({ path: shot1 });
  const moved = compare(readPng(shot0), readPng(shot1));
  check(moved.mad > 0.002, `the time slider changes the picture: frames ${a.frames[0]} and ${a.frames[1]} differ by ` +
    `${moved.mad.toFixed(4)} (> 0.002)`);
  const line = await p.locator("#flags").inputValue();
  const hash = await p.evaluate(() => location.hash);
  const name = `frame_${String(a.frames[1]).padStart(4, "0")}.json`;
  check(line.includes(name) && hash.includes(`frame=${a.frames[1]}`),
    `the flags line and the fragment follow the frame: '${line}', '${hash}'`);

  // The play button: the frames advance (from the last, round to the first) until paused.
  await p.locator("#play").click();
  const advanced = await p.waitForFunction((f) => document.getElementById("frameValue").textContent !== String(f),
    a.frames[1], { timeout: 30000 }).then(() => true, () => false);
  await p.locator("#play").click();
  await p.evaluate(() => window.nephele.idle());
  const paused = await p.locator("#frameValue").textContent();
  await p.waitForTimeout(500);
  const still = (await p.locator("#frameValue").textContent()) === paused;
  check(advanced && still && (await p.locator("#play").textContent()) === "play",
    `the play button advances the frames (from frame ${a.frames[1]}) and pauses (at frame ${paused})`);

  // A frame against `nephele render` of its model, with the page's flags line.
  const result = await p.evaluate((f) => window.nephele.setView(f), frameFlags(a.compare));
  const shot = path.join(work, `viewer_anim_compare.png`);
  await p.locator("#view").screenshot({ path: shot });
  const model = path.join(work, a.models, `frame_${String(a.compare).padStart(4, "0")}.json`);
  const render = path.join(work, "render_anim_compare.png");
  execFileSync(a.nephele, ["render", model, "-o", render, ...result.flags.command.split(" "), "--quiet"]);
  const m = compare(readPng(shot), readPng(render));
  console.log(`animation frame ${result.frame}: ${result.size.join("x")}, flags ${result.flags.command}`);
  check(result.frame === a.compare && m.correlation >= 0.95 && m.mad <= 0.05,
    `animation frame ${a.compare}: correlation ${m.correlation.toFixed(4)} (>= 0.95), mean abs difference ` +
    `${m.mad.toFixed(4)} (<= 0.05)`);
  await p.close();

  // A frame the animation does not have: a visible message.
  const q = await context.newPage();
  await q.goto(url + "#frame=99");
  const ok = await q.evaluate(() => window.nephele.ready);
  const text = (await q.locator("#message").isVisible()) ? await q.locator("#message").textContent() : "";
  check(ok === true && text.includes("frame must be a whole number in"), `a frame out of range: '${text}'`);
  await q.close();
  console.log(`the animation's checks: ${((Date.now() - start) / 1000).toFixed(1)} s`);
}

main().catch((e) => {
  console.error(e);
  process.exit(1);
});
