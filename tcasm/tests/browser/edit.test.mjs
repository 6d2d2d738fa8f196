// `tcasm edit` end to end in a real browser: Debian's chromium, headless, driven by
// Playwright. Run by `cargo test -p tcasm` (tcasm/tests/binary/edit.rs), or by hand:
// `TCASM=target/debug/tcasm node --test tcasm/tests/browser/`.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { readFileSync, writeFileSync, renameSync, mkdirSync, cpSync } from "node:fs";
import { join } from "node:path";
import http from "node:http";
import {
  workspace, startServer, browser, openPage, settled, render, picture, charPosition, stdlib,
} from "./harness.mjs";

let context;
before(async () => {
  context = await browser();
});
after(async () => {
  await context?.close();
});

/// Replaces the first occurrence of `from` in the page's text with `to`, as typing would.
async function replaceInPage(page, from, to) {
  await page.evaluate(([from, to]) => {
    const src = document.getElementById("source");
    const at = src.value.indexOf(from);
    if (at < 0) throw new Error(`no ${from} in the text`);
    src.focus();
    src.setSelectionRange(at, at + from.length);
  }, [from, to]);
  await page.keyboard.insertText(to);
}

test("a scrubbed literal is patched into the picture, which equals `tcasm render --set`", async () => {
  const dir = workspace("checker.tc");
  const file = join(dir, "checker.tc");
  const server = await startServer(file, ["--size", "96"]);
  try {
    const page = await openPage(context, server);
    const text = await page.evaluate(() => document.getElementById("source").value);
    const offset = text.indexOf("0.5\n") + 1;
    const at = await charPosition(page, offset);
    await page.mouse.move(at.x, at.y);
    await page.mouse.down();
    for (let dx = 4; dx <= 30; dx += 2) await page.mouse.move(at.x + dx, at.y);
    await page.mouse.up();
    await settled(page);
    const state = await page.evaluate(() => ({
      text: document.getElementById("source").value,
      analysis: window.tcasm.analysis,
    }));
    const line = state.text.split("\n").find((l) => l.startsWith("param swave_params"));
    const value = line.split(",")[2].trim();
    assert.notEqual(value, "0.5", "the drag changed the literal");
    assert.equal(state.analysis.status, "patched");
    assert.equal(state.analysis.compiles, 1, "scrubbing a parameter compiles nothing");
    const name = state.analysis.params.find((p) => p.col === line.lastIndexOf(value)).name;
    assert.equal(name, "swave_params.2");
    const shown = await picture(page);
    const expected = render(file, ["--size", "96", "--set", `${name}=${value}`]);
    assert.equal(shown.width, expected.width);
    assert.deepEqual(Buffer.from(shown.rgba), Buffer.from(expected.rgba), `the picture at ${name}=${value}`);
    // The slider on the literal under the caret, and Alt+arrows, step it too.
    await page.evaluate((offset) => document.getElementById("source").setSelectionRange(offset, offset), state.text.indexOf(value));
    await page.keyboard.press("Alt+ArrowUp");
    await settled(page);
    const stepped = await page.evaluate(() => document.getElementById("source").value);
    assert.notEqual(stepped, state.text, "Alt+Up stepped the literal");
    assert.equal(await page.isVisible("#scrub"), true, "the slider shows on the literal under the caret");
  } finally {
    server.child.kill();
  }
});

test("each line's costs are in view, with the texture's Pixel-Planes frame rate and its native time", async () => {
  const dir = workspace("brick.tc");
  const server = await startServer(join(dir, "brick.tc"), ["--size", "320"]);
  try {
    const page = await openPage(context, server);
    // The header shows the costs at most four times a second.
    await page.waitForFunction(() => / ms$/.test(document.getElementById("costs").textContent) && /Pixel/.test(document.getElementById("costs").textContent));
    const hints = await page.locator("#overlay .hint").allTextContents();
    assert.ok(hints.length >= 5, hints.join("\n"));
    assert.ok(hints.some((h) => /\d+ bits · \d+ cycles/.test(h)), hints.join("\n"));
    const costs = await page.textContent("#costs");
    assert.match(costs, /Pixel-Planes 5: [\d,]+ cycles a region, \d+ frames\/s at 640×512 on 12 Renderers · 320×320 in [\d.]+ ms/);
    // The screenshot docs/editor.md shows (TCASM_SCREENSHOT=docs/editor.png).
    await page.screenshot({ path: process.env.TCASM_SCREENSHOT || join(dir, "editor.png") });
  } finally {
    server.child.kill();
  }
});

test("an error is shown on its line as it is typed, and clears when fixed", async () => {
  const dir = workspace("stripes.tc");
  const server = await startServer(join(dir, "stripes.tc"), ["--size", "64"]);
  try {
    const page = await openPage(context, server);
    const text = await page.evaluate(() => document.getElementById("source").value);
    const lines = text.split("\n");
    const n = lines.findIndex((l) => /^\s*swave\b/.test(l));
    assert.ok(n >= 0);
    await replaceInPage(page, lines[n], lines[n].replace("swave", "swavy"));
    await settled(page);
    const diag = await page.textContent(`#overlay .line[data-line="${n}"] .diag`);
    assert.match(diag, /swavy/);
    assert.equal(await page.locator("#overlay .diag").count(), 1, "one diagnostic, on its line");
    await replaceInPage(page, "swavy", "swave");
    await settled(page);
    assert.equal(await page.locator("#overlay .diag").count(), 0, "fixed, it clears");
  } finally {
    server.child.kill();
  }
});

test("Ctrl-S saves to disk; an outside save reloads the page; with unsaved edits it is a conflict", async () => {
  const dir = workspace("wood.tc");
  const file = join(dir, "wood.tc");
  const server = await startServer(file, ["--size", "64"]);
  try {
    const page = await openPage(context, server);
    await page.focus("#source");
    await page.keyboard.press("Control+End");
    await page.keyboard.type("\n# saved from the page\n");
    await page.keyboard.press("Control+s");
    await page.waitForFunction(() => window.tcasm.saved === 1);
    const inPage = await page.evaluate(() => document.getElementById("source").value);
    assert.equal(readFileSync(file, "utf8"), inPage, "the file holds the page's text");
    assert.equal(await page.isHidden("#unsaved"), true);

    // Another editor saves (by renaming a new file over the old, as many do).
    const outside = inPage + "# saved from outside\n";
    writeFileSync(file + ".new", outside);
    renameSync(file + ".new", file);
    await page.waitForFunction((t) => document.getElementById("source").value === t, outside);

    // Unsaved edits in the page, then an outside save: a conflict, nothing overwritten.
    await page.focus("#source");
    await page.keyboard.press("Control+End");
    await page.keyboard.type("# unsaved\n");
    const third = outside + "# a third editor\n";
    writeFileSync(file, third);
    await page.waitForSelector("#conflict:not([hidden])");
    const kept = await page.evaluate(() => document.getElementById("source").value);
    assert.ok(kept.endsWith("# unsaved\n"), "the page keeps its text");
    assert.equal(readFileSync(file, "utf8"), third, "the disk keeps the other editor's");
    await page.keyboard.press("Control+s");
    await page.waitForFunction(() => /Not saved/.test(document.getElementById("conflict-text").textContent));
    assert.equal(readFileSync(file, "utf8"), third, "a plain save does not overwrite it");
    await page.click("#keep-mine");
    await page.waitForFunction(() => window.tcasm.saved === 2);
    assert.equal(readFileSync(file, "utf8"), kept, "keep mine saves over it");
  } finally {
    server.child.kill();
  }
});

test("a scene: its frame is `tcasm render`'s, an edit to its numbers compiles nothing, dragging orbits the camera", async () => {
  const dir = workspace("envmap.tc", "checker.tc");
  mkdirSync(join(dir, "scenes"));
  cpSync(join(stdlib, "scenes/envmap.toml"), join(dir, "scenes/envmap.toml"));
  const file = join(dir, "scenes/envmap.toml");
  const size = ["--size", "96x80"];
  const server = await startServer(file, ["-I", dir, ...size]);
  try {
    const page = await openPage(context, server);
    const first = await picture(page);
    const expected = render(file, ["-I", dir, ...size]);
    assert.deepEqual(Buffer.from(first.rgba), Buffer.from(expected.rgba), "the first frame");
    const compiled = await page.evaluate(() => window.tcasm.analysis.compiles);
    await replaceInPage(page, "colour = [0.25, 0.25, 0.25]", "colour = [0.6, 0.3, 0.25]");
    await settled(page);
    assert.equal(await page.evaluate(() => window.tcasm.analysis.status), "patched");
    await page.keyboard.press("Control+s");
    await page.waitForFunction(() => window.tcasm.saved === 1);
    const lit = await picture(page);
    assert.deepEqual(Buffer.from(lit.rgba), Buffer.from(render(file, ["-I", dir, ...size]).rgba), "the edited frame");
    assert.notDeepEqual(lit.rgba, first.rgba);
    const box = await page.locator("#picture").boundingBox();
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    await page.mouse.down();
    await page.mouse.move(box.x + box.width / 2 + 40, box.y + box.height / 2, { steps: 4 });
    await page.mouse.up();
    await page.waitForFunction(() => window.tcasm.drawnSeq >= window.tcasm.lastSeq);
    const turned = await picture(page);
    assert.notDeepEqual(turned.rgba, lit.rgba, "the camera turned");
    assert.equal(await page.evaluate(() => window.tcasm.analysis.compiles), compiled, "nothing compiled");
  } finally {
    server.child.kill();
  }
});

/// A raw HTTP request to the server; resolves with its status code.
function request(port, path, headers) {
  return new Promise((resolve, reject) => {
    const r = http.request({ host: "127.0.0.1", port, path, headers }, (res) => {
      res.resume();
      resolve(res.statusCode);
    });
    r.on("upgrade", (res, socket) => {
      socket.destroy();
      resolve(res.statusCode);
    });
    r.on("error", reject);
    r.end();
  });
}

test("the server refuses what is not its page's: no token, another host or origin, files outside its folder, malformed messages", async () => {
  const dir = workspace("checker.tc");
  const inner = join(dir, "inner");
  mkdirSync(inner);
  writeFileSync(join(inner, "t.tc"), 'include "../macros.tc"\ncopy D_Red, U\n');
  writeFileSync(join(dir, "secret.tc"), "copy D_Red, V\n");
  const server = await startServer(join(inner, "t.tc"), ["--size", "32"]);
  try {
    const { port, token } = server;
    const host = `127.0.0.1:${port}`;
    const upgrade = { Connection: "Upgrade", Upgrade: "websocket", "Sec-WebSocket-Version": "13", "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==" };
    assert.equal(await request(port, "/", { Host: host }), 403, "no token");
    assert.equal(await request(port, "/?token=0000", { Host: host }), 403, "a wrong token");
    assert.equal(await request(port, `/?token=${token}`, { Host: host }), 200, "the page");
    assert.equal(await request(port, `/?token=${token}`, { Host: `evil.example:${port}` }), 403, "DNS rebinding");
    assert.equal(await request(port, `/ws?token=${token}`, { Host: host, Origin: "http://evil.example", ...upgrade }), 403, "a cross-site WebSocket");
    assert.equal(await request(port, `/ws?token=${token}`, { Host: host, ...upgrade }), 403, "a WebSocket without Origin");
    assert.equal(await request(port, `/ws?token=${token}`, { Host: host, Origin: `http://${host}`, ...upgrade }), 101, "the page's WebSocket");
    assert.equal(await request(port, `/../secret.tc?token=${token}`, { Host: host }), 404, "no files served by path");

    const page = await openPage(context, server);
    // The parent folder's macros are outside the folder of the file edited.
    const diags = await page.evaluate(() => window.tcasm.analysis.diagnostics.map((d) => d.message));
    assert.ok(diags.some((m) => /outside the folders/.test(m)), diags.join("\n"));
    await replaceInPage(page, 'include "../macros.tc"', 'include "../secret.tc"');
    await settled(page);
    const again = await page.evaluate(() => window.tcasm.analysis.diagnostics.map((d) => d.message));
    assert.ok(again.some((m) => /secret\.tc.*outside the folders/.test(m)), again.join("\n"));

    // A malformed message is refused with a reason, and the session goes on.
    await page.evaluate(() => window.tcasm.socket.send("{not json"));
    await page.evaluate(() => window.tcasm.socket.send(JSON.stringify({ type: "launch" })));
    await page.evaluate(() => window.tcasm.socket.send(JSON.stringify({ type: "edit", text: 7 })));
    await page.waitForFunction(() => window.tcasm.errors.length >= 3);
    const errors = await page.evaluate(() => window.tcasm.errors);
    assert.match(errors[0], /malformed/);
    assert.match(errors[1], /unknown message type/);
    assert.match(errors[2], /text/);
    await replaceInPage(page, 'include "../secret.tc"\n', "");
    await settled(page);
    const status = await page.evaluate(() => window.tcasm.analysis.status);
    assert.equal(status, "compiled", "the session goes on");
  } finally {
    server.child.kill();
  }
});

test("a server killed mid-save leaves the old text or the new, never a mixture", async () => {
  const dir = workspace("marble.tc");
  const file = join(dir, "marble.tc");
  const old = readFileSync(file, "utf8");
  for (let round = 0; round < 6; round++) {
    const before = readFileSync(file, "utf8");
    const server = await startServer(file, ["--size", "16"]);
    const page = await openPage(context, server);
    const next = before + `# round ${round}\n` + "#".repeat(200000) + "\n";
    await page.evaluate((t) => {
      const src = document.getElementById("source");
      src.value = t;
      src.dispatchEvent(new Event("input"));
    }, next);
    await page.keyboard.press("Control+s");
    await new Promise((r) => setTimeout(r, round * 3));
    server.child.kill("SIGKILL");
    await new Promise((r) => server.child.once("exit", r));
    const now = readFileSync(file, "utf8");
    assert.ok(now === before || now === next, `round ${round}: the file is the old text or the new`);
  }
  assert.ok(readFileSync(file, "utf8").startsWith(old));
});
