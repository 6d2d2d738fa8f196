// How long the editor takes, measured in the browser: from a scrub event (a mouse move
// dragging a parameter's literal, 60 a second) to the picture drawn
// that reflects it, and from a text edit (typed, through the page's debounce) to its
// picture. Every stdlib texture at 512×512; medians and 95th percentiles.
//
// `cargo build --release -p tcasm && TCASM=target/release/tcasm node tcasm/tests/browser/bench.mjs`
// (`--size N`, `--moves N`, texture names to run only those).
import { readdirSync } from "node:fs";
import { join } from "node:path";
import { workspace, startServer, browser, openPage, settled, charPosition, stdlib } from "./harness.mjs";

const args = process.argv.slice(2);
const option = (name, fallback) => {
  const i = args.indexOf(name);
  return i >= 0 ? Number(args.splice(i, 2)[1]) : fallback;
};
const size = option("--size", 512), moves = option("--moves", 120), edits = option("--edits", 12);
const names = args.length ? args : readdirSync(stdlib).filter((n) => n.endsWith(".tc") && n !== "macros.tc").sort();

const quantile = (xs, q) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length ? s[Math.min(s.length - 1, Math.floor(q * s.length))] : NaN;
};
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const context = await browser();
const rows = [];
for (const name of names) {
  const dir = workspace(name);
  const server = await startServer(join(dir, name), ["--size", String(size)]);
  try {
    const page = await openPage(context, server);
    // The native kernels' optimized tier replaces the quick one in the background.
    await sleep(1500);
    // The first parameter in the text, in view without scrolling.
    const param = await page.evaluate(() => [...window.tcasm.analysis.params].sort((a, b) => a.line - b.line)[0]);
    let scrub = [], render = [];
    if (param) {
      const offset = await page.evaluate((p) => {
        const lines = document.getElementById("source").value.split("\n");
        return lines.slice(0, p.line).reduce((n, l) => n + l.length + 1, 0) + p.col;
      }, param);
      const at = await charPosition(page, offset);
      await page.evaluate(() => {
        window.tcasm.latencies.length = 0;
        window.tcasm.renders.length = 0;
      });
      await page.mouse.move(at.x, at.y);
      await page.mouse.down();
      // The moves come from inside the page, every 16 ms as a hand's would (Playwright's
      // own each wait for a round trip to the browser): back and forth, two steps of the
      // literal a move.
      await page.evaluate(([x, y, moves]) => new Promise((done) => {
        let i = 0;
        const timer = setInterval(() => {
          i++;
          const dx = 4 + 4 * (i % 40 < 20 ? i % 20 : 20 - (i % 20));
          window.dispatchEvent(new MouseEvent("mousemove", { clientX: x + dx, clientY: y, bubbles: true }));
          if (i >= moves) {
            clearInterval(timer);
            done();
          }
        }, 16);
      }), [at.x, at.y, moves]);
      await page.mouse.up();
      await settled(page);
      const l = await page.evaluate(() => window.tcasm.latencies);
      scrub = l.filter((x) => x.kind === "scrub").map((x) => x.ms);
      render = await page.evaluate(() => window.tcasm.renders);
    }
    // Text edits that change the code: a line added, then removed, each recompiling.
    await page.evaluate(() => (window.tcasm.latencies.length = 0));
    for (let i = 0; i < edits; i++) {
      await page.evaluate((i) => {
        const src = document.getElementById("source");
        src.focus();
        const line = "\nadd bench_scratch, U; 0";
        if (i % 2 === 0) src.setSelectionRange(src.value.length, src.value.length);
        else src.setSelectionRange(src.value.length - line.length, src.value.length);
      }, i);
      await page.keyboard.insertText(i % 2 === 0 ? "\nadd bench_scratch, U; 0" : "");
      await settled(page);
      await sleep(100);
    }
    const l = await page.evaluate(() => window.tcasm.latencies);
    const edit = l.filter((x) => x.kind === "edit").map((x) => x.ms);
    rows.push({
      name, events: scrub.length, render: quantile(render, 0.5),
      scrub: [quantile(scrub, 0.5), quantile(scrub, 0.95)],
      edit: [quantile(edit, 0.5), quantile(edit, 0.95)],
    });
    const f = (x) => (Number.isFinite(x) ? x.toFixed(1) : "–");
    console.error(`${name}: scrub ${f(rows.at(-1).scrub[0])} / ${f(rows.at(-1).scrub[1])} ms, edit ${f(rows.at(-1).edit[0])} / ${f(rows.at(-1).edit[1])} ms`);
  } finally {
    server.child.kill();
  }
}
await context.close();

const f = (x) => (Number.isFinite(x) ? x.toFixed(1) : "–");
console.log(`| texture (${size}×${size}) | scrub → picture, median | p95 | events | of which rendering, median | text edit → picture, median | p95 |`);
console.log("|---|---:|---:|---:|---:|---:|---:|");
for (const r of rows) {
  console.log(`| ${r.name} | ${f(r.scrub[0])} | ${f(r.scrub[1])} | ${r.events} | ${f(r.render)} | ${f(r.edit[0])} | ${f(r.edit[1])} |`);
}
