// The page of `tcasm edit`: the source in a textarea over a highlighted copy of it, the
// picture on a canvas, one WebSocket to the session. The server owns compiling and
// rendering; the page owns the text (it is never replaced while it holds unsaved edits).
"use strict";

const token = new URLSearchParams(location.search).get("token") || "";
const $ = (id) => document.getElementById(id);
const source = $("source"), overlay = $("overlay"), canvas = $("picture");
const context = canvas.getContext("2d");

// What tests and the benchmark read: each frame drawn, and each message's latency from
// the event that caused it to the picture drawn that reflects it.
const tcasm = (window.tcasm = {
  frames: 0, drawnSeq: 0, latencies: [], renders: [], analysis: null, costs: null,
  errors: [], saved: 0, lastSeq: 0, lastEditSeq: 0, socket: null,
});

// `savedText` is the text the page last agreed with the disk on, `diskVersion` the
// server's number for that state of the disk (a save names it, so that a save made before
// the page saw a newer disk is refused).
let ws = null, seq = 0, savedText = "", diskVersion = 0, analysis = null, isScene = false;
const pending = new Map(); // seq -> { at, kind }
const saves = new Map(); // seq -> text saved

function send(message, kind, at) {
  if (!ws || ws.readyState !== WebSocket.OPEN) return 0;
  message.seq = ++seq;
  pending.set(seq, { at: at ?? performance.now(), kind: kind || message.type });
  ws.send(JSON.stringify(message));
  tcasm.lastSeq = seq;
  if (message.type === "edit") tcasm.lastEditSeq = seq;
  return seq;
}

function connect() {
  ws = new WebSocket(`ws://${location.host}/ws?token=${encodeURIComponent(token)}`);
  ws.binaryType = "arraybuffer";
  tcasm.socket = ws;
  ws.onmessage = (e) => (typeof e.data === "string" ? onJson(JSON.parse(e.data)) : onFrame(e.data));
  ws.onclose = () => showError("The connection to tcasm edit closed; the text here is kept. Reload the page once it runs again.");
}

function onJson(m) {
  switch (m.type) {
    case "hello":
      $("file").textContent = m.file;
      document.title = `${m.file} — tcasm edit`;
      source.value = m.text;
      savedText = m.text;
      diskVersion = m.disk;
      isScene = m.scene;
      canvas.classList.toggle("orbit", isScene);
      $("help").textContent = isScene
        ? "Drag the picture to orbit the camera, the wheel to move nearer. Drag a number left or right to vary it; Alt+↑/↓ steps it. Ctrl-S saves."
        : "Drag a number left or right to vary it (Shift: finer); Alt+↑/↓ steps it. Ctrl-S saves.";
      paint();
      break;
    case "analysis":
      // An analysis of an older text than the page holds still places its diagnostics by
      // line; the literals it names are matched by their place and text. One that says
      // the same as the last (a scrub's) changes only the counts.
      if (m.same && analysis) {
        analysis = { ...analysis, seq: m.seq, status: m.status, compiles: m.compiles, patches: m.patches };
      } else {
        analysis = m;
        $("play").hidden = !m.animated;
        $("time").hidden = !m.animated;
        paint();
      }
      tcasm.analysis = analysis;
      showStatus();
      break;
    case "costs":
      tcasm.costs = m;
      showCosts();
      break;
    case "saved":
      if (saves.has(m.seq)) savedText = saves.get(m.seq);
      diskVersion = m.disk;
      saves.delete(m.seq);
      tcasm.saved++;
      $("conflict").hidden = true;
      markUnsaved();
      break;
    case "conflict":
      $("conflict-text").textContent = `Not saved: ${m.reason}.`;
      $("conflict").hidden = false;
      break;
    case "disk":
      // Unsaved edits the server has not seen yet are kept too.
      if (!reverting && (m.conflict || source.value !== savedText)) {
        $("conflict-text").textContent = "The file changed on disk while this page holds unsaved edits.";
        $("conflict").hidden = false;
      } else {
        const caret = source.selectionStart;
        source.value = m.text;
        source.setSelectionRange(Math.min(caret, m.text.length), Math.min(caret, m.text.length));
        savedText = m.text;
        diskVersion = m.disk;
        reverting = false;
        $("conflict").hidden = true;
        paint();
      }
      break;
    case "error":
      showError(m.reason);
      break;
  }
}

// The status line, at most four times a second (and at once when it says something new).
let statusShown = 0, statusTimer = 0;
function showStatus() {
  const m = analysis;
  const text = `${m.status} · ${m.compiles} compiled, ${m.patches} patched`;
  const now = performance.now();
  clearTimeout(statusTimer);
  const was = $("status").textContent;
  if (now - statusShown >= 250 || was.split(" ")[0] !== m.status) {
    statusShown = now;
    $("status").textContent = text;
  } else {
    statusTimer = setTimeout(showStatus, 250);
  }
}

function showError(reason) {
  tcasm.errors.push(reason);
  $("messages").textContent = reason;
  clearTimeout(showError.timer);
  showError.timer = setTimeout(() => ($("messages").textContent = ""), 6000);
}

let nativeMs = null, costsShown = 0, costsTimer = 0;
function showCosts() {
  // At most four times a second: a header redrawn at every picture costs the picture.
  const now = performance.now();
  clearTimeout(costsTimer);
  if (now - costsShown < 250) {
    costsTimer = setTimeout(showCosts, 250);
    return;
  }
  costsShown = now;
  const parts = [];
  const c = tcasm.costs;
  if (c && c.cycles != null) {
    parts.push(`Pixel-Planes 5: ${c.cycles.toLocaleString()} cycles a region, ${c.fps.toFixed(0)} frames/s at 640×512 on 12 Renderers`);
  }
  if (nativeMs != null) parts.push(`${canvas.width}×${canvas.height} in ${nativeMs.toFixed(1)} ms`);
  $("costs").textContent = parts.join(" · ");
}

let image = null;
function onFrame(buffer) {
  const [frameSeq, w, h, micros, form] = new Uint32Array(buffer, 0, 5);
  if (canvas.width !== w || canvas.height !== h) {
    canvas.width = w;
    canvas.height = h;
    // Shown at its own size where it fits (crisp, and the cheapest to composite).
    canvas.style.width = `min(100%, ${(80 * w) / h}vh, ${w}px)`;
  }
  if (!image || image.width !== w || image.height !== h) image = new ImageData(w, h);
  if (form === 0) {
    image.data.set(new Uint8ClampedArray(buffer, 20, w * h * 4));
  } else if (form === 2) {
    // Opaque: RGB, three bytes a pixel.
    const rgb = new Uint8Array(buffer, 20), rgba = image.data;
    for (let i = 0, j = 0; j < rgb.length; i += 4, j += 3) {
      rgba[i] = rgb[j];
      rgba[i + 1] = rgb[j + 1];
      rgba[i + 2] = rgb[j + 2];
      rgba[i + 3] = 255;
    }
  } else {
    // The changes from the last picture: runs of pixels unchanged, then changed ones.
    const words = new Uint32Array(buffer, 20), pixels = new Uint32Array(image.data.buffer);
    let at = 0, k = 0;
    while (k < words.length) {
      at += words[k];
      const count = words[k + 1];
      pixels.set(words.subarray(k + 2, k + 2 + count), at);
      at += count;
      k += 2 + count;
    }
  }
  context.putImageData(image, 0, 0);
  // The server sends the next picture once this one is drawn.
  ws.send('{"type":"drawn"}');
  const now = performance.now();
  for (const [s, p] of pending) {
    if (s <= frameSeq) {
      tcasm.latencies.push({ seq: s, kind: p.kind, ms: now - p.at });
      if (tcasm.latencies.length > 10000) tcasm.latencies.shift();
      pending.delete(s);
    }
  }
  tcasm.frames++;
  tcasm.drawnSeq = frameSeq;
  nativeMs = micros / 1000;
  tcasm.renders.push(nativeMs);
  if (tcasm.renders.length > 1000) tcasm.renders.shift();
  showCosts();
  if (playing) requestAnimationFrame(tick);
}

// ---- Highlighting: a copy of the text under the transparent textarea, each line with
// its diagnostics and costs after it.

const OPS = /^(if_\w+|else|endif|macro|endmacro|include|param|const|local)$/;
function classes(line) {
  const out = new Array(line.length).fill("");
  const mark = (from, to, c) => { for (let i = from; i < to; i++) out[i] = c; };
  const hash = line.indexOf("#");
  const code = hash < 0 ? line.length : hash;
  if (hash >= 0) mark(hash, line.length, "t-comment");
  const word = /"[^"]*"|[A-Za-z_][\w.]*|[+-]?(?:\d+\.?\d*|\.\d+)/g;
  let first = true, m;
  while ((m = word.exec(line.slice(0, code)))) {
    const t = m[0], at = m.index;
    let c;
    if (t[0] === '"') c = "t-string";
    else if (/^[+\-.\d]/.test(t)) c = "t-number";
    else if (first) c = OPS.test(t) ? "t-directive" : "t-op";
    else c = /^[A-Z]/.test(t) ? "t-register" : "";
    first = false;
    if (c) mark(at, at + t.length, c);
  }
  return out;
}

function escapeHtml(s) {
  return s.replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
}

// `only`: the one line that changed (a scrub's), the others and the list as they were.
function paint(only) {
  const lines = source.value.split("\n");
  const diags = new Map(), hints = new Map(), params = new Map();
  const list = [];
  if (analysis) {
    for (const d of analysis.diagnostics) {
      if (!diags.has(d.line)) diags.set(d.line, []);
      diags.get(d.line).push(d);
      list.push(d);
    }
    for (const h of analysis.hints) hints.set(h.line, h.text);
    for (const p of analysis.params) {
      if (!params.has(p.line)) params.set(p.line, []);
      params.get(p.line).push(p);
    }
  }
  // Only the lines whose text or annotations changed are replaced (a scrub changes one).
  const rows = overlay.children;
  lines.forEach((line, n) => {
    if (only !== undefined && n !== only && n < rows.length) return;
    const html = lineHtml(line, diags.get(n) || [], hints.get(n), params, n);
    if (n < rows.length) {
      if (painted[n] !== html) rows[n].innerHTML = html;
    } else {
      const div = document.createElement("div");
      div.className = "line";
      div.dataset.line = n;
      div.innerHTML = html;
      overlay.appendChild(div);
    }
    painted[n] = html;
  });
  while (rows.length > lines.length) overlay.lastChild.remove();
  painted.length = lines.length;
  overlay.scrollTop = source.scrollTop;
  overlay.scrollLeft = source.scrollLeft;
  if (only !== undefined) {
    markUnsaved();
    return;
  }
  const listHtml = list
    .map((d) => `<li class="diag ${d.severity}">line ${d.line + 1}: ${escapeHtml(d.message)}</li>`)
    .join("");
  if ($("diagnostics").innerHTML !== listHtml) $("diagnostics").innerHTML = listHtml;
  markUnsaved();
  placeScrub();
}

const painted = [];
function lineHtml(line, diags, hint, params, n) {
  const cls = classes(line);
  const err = new Array(line.length).fill("");
  for (const d of diags) {
    const end = d.endLine > d.line ? line.length : Math.max(d.endCol, d.col + 1);
    for (let i = d.col; i < Math.min(end, line.length); i++) err[i] = d.severity === "error" ? "err" : "warn";
  }
  for (const p of params.get(n) || []) {
    for (let i = p.col; i < Math.min(p.endCol, line.length); i++) if (cls[i] === "t-number") cls[i] = "t-param";
  }
  let out = "", i = 0;
  while (i < line.length) {
    let j = i + 1;
    while (j < line.length && cls[j] === cls[i] && err[j] === err[i]) j++;
    const c = [cls[i], err[i]].filter(Boolean).join(" ");
    const text = escapeHtml(line.slice(i, j));
    out += c ? `<span class="${c}">${text}</span>` : text;
    i = j;
  }
  for (const d of diags) out += `<span class="diag ${d.severity}">${escapeHtml(d.message.split("\n")[0])}</span>`;
  if (hint) out += `<span class="hint">${escapeHtml(hint)}</span>`;
  return out || " ";
}

function markUnsaved() {
  $("unsaved").hidden = source.value === savedText;
}

// ---- Editing.

let debounce = 0;
source.addEventListener("input", () => {
  paint();
  clearTimeout(debounce);
  const at = performance.now();
  tcasm.debouncing = true;
  debounce = setTimeout(() => {
    tcasm.debouncing = false;
    send({ type: "edit", text: source.value }, "edit", at);
  }, 25);
});
source.addEventListener("scroll", () => {
  overlay.scrollTop = source.scrollTop;
  overlay.scrollLeft = source.scrollLeft;
  placeScrub();
});
source.addEventListener("keyup", placeScrub);
source.addEventListener("click", placeScrub);
document.addEventListener("keydown", (e) => {
  if ((e.ctrlKey || e.metaKey) && e.key.toLowerCase() === "s") {
    e.preventDefault();
    save(false);
  }
});
$("save").onclick = () => save(false);
$("keep-mine").onclick = () => save(true);
let reverting = false;
$("take-disk").onclick = () => {
  reverting = true;
  send({ type: "revert" });
};

function save(force) {
  const s = send({ type: "save", text: source.value, base: diskVersion, force }, "save");
  if (s) saves.set(s, source.value);
}

// ---- Literals: the number at a place in the text, scrubbed by dragging, by the slider
// that appears on it, or by Alt+arrows; the new value is written into the text.

const NUMBER = /[+-]?(?:\d+\.?\d*|\.\d+)/g;
function literalAt(offset) {
  const text = source.value;
  const start = text.lastIndexOf("\n", offset - 1) + 1;
  let end = text.indexOf("\n", offset);
  if (end < 0) end = text.length;
  const line = text.slice(start, end);
  const hash = line.indexOf("#");
  let m;
  NUMBER.lastIndex = 0;
  while ((m = NUMBER.exec(line))) {
    const a = start + m.index, b = a + m[0].length;
    if (hash >= 0 && m.index > hash) break;
    const before = line[m.index - 1] || " ";
    if (/[\w.]/.test(before)) continue;
    if (offset >= a && offset <= b) {
      const lineNo = text.slice(0, start).split("\n").length - 1;
      return { start: a, end: b, text: m[0], line: lineNo, col: a - start };
    }
  }
  return null;
}

// The parameter a literal is, where the last analysis names one at its place.
function paramOf(lit) {
  if (!analysis) return null;
  return analysis.params.find((p) => p.line === lit.line && p.col === lit.col) || null;
}

function stepOf(lit, param) {
  const dot = lit.text.indexOf(".");
  if (!param && dot < 0) return { step: 1, decimals: 0 };
  const decimals = Math.min(Math.max(dot < 0 ? 2 : lit.text.length - dot - 1, 2), 4);
  return { step: Math.pow(10, -decimals), decimals };
}

function format(value, decimals) {
  const v = Math.min(Math.max(value, -32768), 32767.99998);
  let s = v.toFixed(decimals);
  if (/^-0\.?0*$/.test(s)) s = s.slice(1);
  return s;
}

// Replaces the literal's text (keeping the textarea's undo history where the browser
// allows) and sends the edit at once: the server patches or recompiles.
function setLiteral(lit, value, decimals, at) {
  const text = format(value, decimals);
  if (text === lit.text) return lit;
  const caret = source.selectionStart;
  source.setRangeText(text, lit.start, lit.end, "preserve");
  const next = { ...lit, end: lit.start + text.length, text };
  if (caret >= lit.start && caret <= lit.end) source.setSelectionRange(next.start, next.start);
  paint(lit.line);
  clearTimeout(debounce);
  tcasm.debouncing = false;
  send({ type: "edit", text: source.value }, "scrub", at);
  return next;
}

// The character offset under a point, from the monospace font's metrics.
const measure = document.createElement("span");
measure.style.cssText = "position:absolute;visibility:hidden;white-space:pre;font:inherit";
measure.textContent = "0".repeat(100);
function offsetAt(x, y) {
  overlay.appendChild(measure);
  const charWidth = measure.getBoundingClientRect().width / 100;
  measure.remove();
  const style = getComputedStyle(source);
  const rect = source.getBoundingClientRect();
  const lineHeight = parseFloat(style.lineHeight);
  const row = Math.floor((y - rect.top - parseFloat(style.paddingTop) + source.scrollTop) / lineHeight);
  const col = Math.floor((x - rect.left - parseFloat(style.paddingLeft) + source.scrollLeft) / charWidth);
  const lines = source.value.split("\n");
  if (row < 0 || row >= lines.length || col < 0) return -1;
  // Tabs advance to the next multiple of 8 columns.
  let visual = 0, i = 0;
  const line = lines[row];
  while (i < line.length) {
    const w = line[i] === "\t" ? 8 - (visual % 8) : 1;
    if (col < visual + w) break;
    visual += w;
    i++;
  }
  if (i >= line.length) return -1;
  return lines.slice(0, row).reduce((n, l) => n + l.length + 1, 0) + i;
}

let drag = null;
source.addEventListener("mousedown", (e) => {
  if (e.button !== 0) return;
  const offset = offsetAt(e.clientX, e.clientY);
  const lit = offset >= 0 ? literalAt(offset) : null;
  if (!lit) return;
  e.preventDefault();
  source.focus();
  const param = paramOf(lit);
  drag = { lit, offset, x: e.clientX, start: parseFloat(lit.text), moved: false, ...stepOf(lit, param) };
});
window.addEventListener("mousemove", (e) => {
  if (!drag) {
    const offset = e.target === source ? offsetAt(e.clientX, e.clientY) : -1;
    source.style.cursor = offset >= 0 && literalAt(offset) ? "ew-resize" : "";
    return;
  }
  const dx = e.clientX - drag.x;
  if (!drag.moved && Math.abs(dx) < 3) return;
  drag.moved = true;
  const steps = Math.round(dx / (e.shiftKey ? 8 : 2));
  drag.lit = setLiteral(drag.lit, drag.start + steps * drag.step, drag.decimals, performance.now());
});
window.addEventListener("mouseup", () => {
  if (drag && !drag.moved) {
    source.setSelectionRange(drag.offset, drag.offset);
    placeScrub();
  }
  drag = null;
});

source.addEventListener("keydown", (e) => {
  if (!e.altKey || (e.key !== "ArrowUp" && e.key !== "ArrowDown")) return;
  const lit = literalAt(source.selectionStart);
  if (!lit) return;
  e.preventDefault();
  const { step, decimals } = stepOf(lit, paramOf(lit));
  const by = (e.key === "ArrowUp" ? 1 : -1) * step * (e.shiftKey ? 10 : 1);
  setLiteral(lit, parseFloat(lit.text) + by, decimals, performance.now());
});

// The slider on the literal under the caret.
const scrub = $("scrub"), range = $("scrub-range");
let scrubbed = null;
function placeScrub() {
  if (document.activeElement === range) return;
  const lit = source.selectionStart === source.selectionEnd ? literalAt(source.selectionStart) : null;
  if (!lit) {
    scrub.hidden = true;
    scrubbed = null;
    return;
  }
  const param = paramOf(lit);
  const { step, decimals } = stepOf(lit, param);
  const value = parseFloat(lit.text);
  const span = Math.max(Math.abs(value), step * 100, 1);
  scrubbed = { lit, decimals };
  range.min = value - span;
  range.max = value + span;
  range.step = step;
  range.value = value;
  $("scrub-name").textContent = param
    ? param.name
    : isScene ? "a number of the scene" : "a literal that shapes the program (recompiles)";
  $("scrub-value").textContent = lit.text;
  const line = overlay.children[lit.line];
  if (line) {
    scrub.style.top = `${line.offsetTop + line.offsetHeight - source.scrollTop + 4}px`;
    scrub.style.left = "3em";
  }
  scrub.hidden = false;
}
range.addEventListener("input", () => {
  if (!scrubbed) return;
  scrubbed.lit = setLiteral(scrubbed.lit, parseFloat(range.value), scrubbed.decimals, performance.now());
  $("scrub-value").textContent = scrubbed.lit.text;
});
range.addEventListener("blur", () => placeScrub());

// ---- A scene's camera: dragging the picture turns it about its target, the wheel moves
// it nearer or farther.

const camera = { yaw: 0, pitch: 0, zoom: 1 };
let turning = null;
canvas.addEventListener("mousedown", (e) => {
  if (!isScene || e.button !== 0) return;
  e.preventDefault();
  turning = { x: e.clientX, y: e.clientY, yaw: camera.yaw, pitch: camera.pitch };
});
window.addEventListener("mousemove", (e) => {
  if (!turning) return;
  camera.yaw = turning.yaw - (e.clientX - turning.x) * 0.01;
  camera.pitch = turning.pitch + (e.clientY - turning.y) * 0.01;
  send({ type: "orbit", ...camera }, "orbit");
});
window.addEventListener("mouseup", () => (turning = null));
canvas.addEventListener("wheel", (e) => {
  if (!isScene) return;
  e.preventDefault();
  camera.zoom = Math.min(20, Math.max(0.05, camera.zoom * Math.exp(e.deltaY * 0.001)));
  send({ type: "orbit", ...camera }, "orbit");
}, { passive: false });

// ---- Time, for animated textures: the next frame is asked for when one is drawn.

let playing = false, clockStart = 0, shown = 0;
$("play").onclick = () => {
  playing = !playing;
  $("play").textContent = playing ? "❚❚ Pause" : "▶ Play";
  if (playing) {
    clockStart = performance.now() - shown * 1000;
    tick();
  }
};
function tick() {
  if (!playing) return;
  shown = (performance.now() - clockStart) / 1000;
  $("time").textContent = `Time ${shown.toFixed(2)} s`;
  send({ type: "time", seconds: shown }, "time");
}

connect();
