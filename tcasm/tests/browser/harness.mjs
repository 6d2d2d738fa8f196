// What the browser tests and the benchmark share: a `tcasm edit` server on a copy of
// stdlib files, Debian's chromium driven by Playwright, and a PNG reader for comparing
// the page's picture with `tcasm render`.
import { spawn, execFileSync } from "node:child_process";
import { mkdtempSync, cpSync, readFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { inflateSync } from "node:zlib";
import { chromium } from "playwright-core";

export const here = dirname(fileURLToPath(import.meta.url));
export const stdlib = join(here, "../../../stdlib");
export const tcasmBin = process.env.TCASM || join(here, "../../../target/debug/tcasm");

/// A fresh folder holding copies of the named stdlib files (and the macros they include).
export function workspace(...names) {
  const dir = mkdtempSync(join(tmpdir(), "tcasm-edit-"));
  for (const n of [...names, "macros.tc"]) cpSync(join(stdlib, n), join(dir, n));
  return dir;
}

/// Starts `tcasm edit FILE --no-open ARGS…`; resolves once it prints its URL.
export function startServer(file, args = []) {
  const child = spawn(tcasmBin, ["edit", file, "--no-open", ...args], { stdio: ["ignore", "pipe", "pipe"] });
  let out = "";
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`no URL from tcasm edit: ${out}`)), 20000);
    const take = (d) => {
      out += d;
      const m = out.match(/(http:\/\/127\.0\.0\.1:(\d+)\/\?token=([0-9a-f]+))/);
      if (m) {
        clearTimeout(timer);
        resolve({ child, url: m[1], port: Number(m[2]), token: m[3], output: () => out });
      }
    };
    child.stdout.on("data", take);
    child.stderr.on("data", (d) => (out += d));
    child.on("exit", (code) => reject(new Error(`tcasm edit exited (${code}): ${out}`)));
  });
}

/// Debian's chromium, headless, with a fresh profile and nothing reaching the network.
export async function browser() {
  const profile = mkdtempSync(join(tmpdir(), "tcasm-chromium-"));
  return chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
    headless: true,
    viewport: { width: 1400, height: 800 },
    args: [
      "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync",
    ],
  });
}

/// Opens the editor's page and waits for its first analysis and picture.
export async function openPage(context, server) {
  const page = context.pages()[0] || (await context.newPage());
  await page.goto(server.url);
  await page.waitForFunction(() => {
    const t = window.tcasm;
    return t && t.analysis && (t.analysis.status === "errors" || t.frames > 0);
  }, null, { timeout: 30000 });
  return page;
}

/// Waits until the page has drawn the picture of every message it sent.
export async function settled(page) {
  await page.waitForFunction(() => {
    const t = window.tcasm;
    const edit = t.lastEditSeq;
    return !t.debouncing && t.analysis && t.analysis.seq >= edit && (t.analysis.status === "errors" || t.drawnSeq >= edit);
  }, null, { timeout: 30000 });
}

/// `tcasm render FILE ARGS…` to a PNG, read back as RGBA.
export function render(file, args) {
  const out = join(mkdtempSync(join(tmpdir(), "tcasm-render-")), "out.png");
  execFileSync(tcasmBin, ["render", file, "-o", out, ...args], { stdio: "pipe" });
  return readPng(readFileSync(out));
}

/// An 8-bit RGB or RGBA PNG (not interlaced), as RGBA bytes.
export function readPng(buf) {
  let at = 8, width = 0, height = 0, type = 0;
  const data = [];
  while (at < buf.length) {
    const len = buf.readUInt32BE(at), kind = buf.toString("ascii", at + 4, at + 8);
    const body = buf.subarray(at + 8, at + 8 + len);
    if (kind === "IHDR") {
      width = body.readUInt32BE(0);
      height = body.readUInt32BE(4);
      type = body[9];
      if (body[8] !== 8 || (type !== 2 && type !== 6) || body[12] !== 0) throw new Error("unsupported PNG");
    } else if (kind === "IDAT") data.push(body);
    at += 12 + len;
  }
  const raw = inflateSync(Buffer.concat(data));
  const bpp = type === 6 ? 4 : 3, stride = width * bpp;
  const rows = new Uint8Array(height * stride);
  for (let y = 0; y < height; y++) {
    const filter = raw[y * (stride + 1)];
    for (let x = 0; x < stride; x++) {
      const v = raw[y * (stride + 1) + 1 + x];
      const a = x >= bpp ? rows[y * stride + x - bpp] : 0;
      const b = y > 0 ? rows[(y - 1) * stride + x] : 0;
      const c = x >= bpp && y > 0 ? rows[(y - 1) * stride + x - bpp] : 0;
      const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
      const pred = [0, a, b, (a + b) >> 1, pa <= pb && pa <= pc ? a : pb <= pc ? b : c][filter];
      rows[y * stride + x] = (v + pred) & 255;
    }
  }
  const rgba = new Uint8Array(width * height * 4);
  for (let i = 0; i < width * height; i++) {
    for (let c = 0; c < 3; c++) rgba[i * 4 + c] = rows[i * bpp + c];
    rgba[i * 4 + 3] = bpp === 4 ? rows[i * bpp + 3] : 255;
  }
  return { width, height, rgba };
}

/// The page's picture, as RGBA bytes.
export async function picture(page) {
  return page.evaluate(() => {
    const c = document.getElementById("picture");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height);
    return { width: c.width, height: c.height, rgba: Array.from(d.data) };
  });
}

/// The screen position of the character at `offset` of the source text.
export async function charPosition(page, offset) {
  return page.evaluate((offset) => {
    const src = document.getElementById("source");
    const text = src.value.slice(0, offset);
    const row = text.split("\n").length - 1;
    const col = offset - (text.lastIndexOf("\n") + 1);
    const line = document.querySelector(`#overlay .line[data-line="${row}"]`).getBoundingClientRect();
    const probe = document.createElement("span");
    probe.textContent = "0".repeat(100);
    document.querySelector(`#overlay .line[data-line="${row}"]`).appendChild(probe);
    const w = probe.getBoundingClientRect().width / 100;
    probe.remove();
    const pad = parseFloat(getComputedStyle(src).paddingLeft);
    return { x: src.getBoundingClientRect().left + pad + (col + 0.5) * w, y: line.top + line.height / 2 };
  }, offset);
}
