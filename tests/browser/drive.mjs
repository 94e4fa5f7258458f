// Opens the view in headless Chromium as a user would and reports what is on the page:
//   node drive.mjs URL SCREENSHOT.png SECONDS SPEC.json
// SPEC holds `steps`, done in turn within SECONDS in all:
//   {"text": "A|B"}  wait until A or B is on the page;
//   {"play": true}   press the space bar, the app's play key, as a user starts a recording;
//   {"drawn": true}  wait until every target is drawn (below);
// and `targets`, each {name, panel, rgb, match, tolerance, measure, atLeast}: the pixels of colour
// `rgb` in the panel titled `panel` (match "rgb": within `tolerance` in each channel; "hue": of its
// hue within `tolerance` degrees, and coloured, not grey: for a plot's thin lines, which the app
// darkens with its point markers), counted as pixels or as the columns they fall in; drawn when
// the count is at least `atLeast` (for columns, a fraction of the panel's width). It then takes the screenshot and prints one JSON line: the page's text, the
// steps not reached, each target's count, the Diagnostics panel's rows and the page's errors.
import { readFileSync } from "node:fs";

import puppeteer from "puppeteer-core";

const [url, screenshot, seconds, specFile] = process.argv.slice(2);
const spec = JSON.parse(readFileSync(specFile, "utf8"));
const deadline = Date.now() + Number(seconds) * 1000;
const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  // Software rendering, no sandbox (CI runs as root), and none of Chromium's own connections:
  // the machine's network is closed, and this test talks to loopback alone.
  args: [
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1600,1000",
  ],
  defaultViewport: { width: 1600, height: 1000, deviceScaleFactor: 1 },
});

// What the page shows: where each panel is (by its title), the Diagnostics panel's rows (name,
// message, and the colour the app gives the message), and each target's count in a screenshot.
function look(targets, png) {
  const panels = {};
  for (const el of document.querySelectorAll("*")) {
    if (el.childElementCount !== 0 || el.textContent.trim() === "") continue;
    let box = el;
    while (box && box.getBoundingClientRect().height < 150) box = box.parentElement;
    if (box) {
      const r = box.getBoundingClientRect();
      panels[el.textContent.trim()] ??= { x: r.x, y: r.y, width: r.width, height: r.height };
    }
  }
  const rows = [...document.querySelectorAll(".MuiListItemText-root")].map((row) => {
    const secondary = row.querySelector(".MuiListItemText-secondary");
    return {
      primary: row.querySelector(".MuiListItemText-primary")?.textContent ?? "",
      secondary: secondary?.textContent ?? "",
      colour: secondary ? getComputedStyle(secondary).color : "",
    };
  });
  return (async () => {
    const image = await createImageBitmap(await (await fetch(`data:image/png;base64,${png}`)).blob());
    const canvas = document.createElement("canvas");
    canvas.width = image.width;
    canvas.height = image.height;
    const context = canvas.getContext("2d", { willReadFrequently: true });
    context.drawImage(image, 0, 0);
    const hue = (r, g, b) => {
      const max = Math.max(r, g, b);
      const span = max - Math.min(r, g, b);
      if (span === 0) return 0;
      const h = max === r ? (g - b) / span : max === g ? 2 + (b - r) / span : 4 + (r - g) / span;
      return (60 * h + 360) % 360;
    };
    const counts = {};
    for (const t of targets) {
      const targetHue = hue(...t.rgb);
      const box = panels[t.panel];
      if (!box) {
        counts[t.name] = { pixels: 0, columns: 0, width: 0 };
        continue;
      }
      const { data, width, height } = context.getImageData(
        Math.round(box.x), Math.round(box.y), Math.round(box.width), Math.round(box.height));
      const columns = new Uint8Array(width);
      let pixels = 0;
      for (let i = 0; i < width * height; i++) {
        const [r, g, b] = [data[4 * i], data[4 * i + 1], data[4 * i + 2]];
        let near;
        if (t.match === "hue") {
          const d = Math.abs(hue(r, g, b) - targetHue);
          near = Math.max(r, g, b) - Math.min(r, g, b) >= 20 && Math.min(d, 360 - d) <= t.tolerance;
        } else {
          near = Math.max(Math.abs(r - t.rgb[0]), Math.abs(g - t.rgb[1]), Math.abs(b - t.rgb[2])) <= t.tolerance;
        }
        if (near) {
          pixels += 1;
          columns[i % width] = 1;
        }
      }
      counts[t.name] = { pixels, columns: columns.reduce((a, b) => a + b, 0), width };
    }
    return { panels, rows, counts };
  })();
}

const drawn = (targets, counts) =>
  targets.every((t) => {
    const c = counts[t.name];
    return t.measure === "columns" ? c.columns >= t.atLeast * c.width && c.width > 0 : c.pixels >= t.atLeast;
  });

const errors = [];
let report = {};
try {
  const page = await browser.newPage();
  page.on("pageerror", (error) => errors.push(String(error)));
  page.on("response", (response) => {
    if (response.status() >= 400) errors.push(`HTTP ${response.status()}: ${response.url()}`);
  });
  page.on("console", (msg) => {
    if (msg.type() === "error") errors.push(msg.text());
  });
  await page.goto(url, { waitUntil: "load", timeout: Number(seconds) * 1000 });
  const pause = () => new Promise((r) => setTimeout(r, 500));
  const onPage = async (alternatives) => {
    const text = await page.evaluate(() => document.body.innerText);
    return alternatives.split("|").some((alt) => text.includes(alt));
  };
  const seen = async () => page.evaluate(look, spec.targets, await page.screenshot({ encoding: "base64" }));
  const notReached = [];
  for (const step of spec.steps) {
    if (step.play) {
      await page.mouse.click(5, 995); // the page, not a text field, has the keyboard
      await page.keyboard.press("Space");
    } else if (step.text) {
      while (!(await onPage(step.text)) && Date.now() < deadline) await pause();
      if (!(await onPage(step.text))) notReached.push(step);
    } else if (step.drawn) {
      while (!drawn(spec.targets, (await seen()).counts) && Date.now() < deadline) await pause();
      if (!drawn(spec.targets, (await seen()).counts)) notReached.push(step);
    }
  }
  await page.screenshot({ path: screenshot });
  const text = await page.evaluate(() => document.body.innerText);
  report = { notReached, text, errors, ...(await seen()) };
} finally {
  await browser.close();
}
console.log(JSON.stringify(report));
