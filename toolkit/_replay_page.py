"""The replay page's HTML and JavaScript (private to :mod:`toolkit.replay`).

Layout: a header with the runs' legend; the 3-D view (Meshcat) beside a plot of xi_i = e_i/rho_i
(or e_i with +-rho_i when a run's funnel is unknown) per joint, with a cursor and a readout of the
values at the shown time; below, a play/pause button, a time slider and the playback speed. The
page drives Meshcat's animator itself (``viewer.animator.seek``), so the slider, the plot cursor
and the arms always show the same time; ``window.REPLAY`` exposes ``seek(t)``, ``time()``,
``play()``, ``pause()`` and ``playing()`` for tests. No network access: everything is inline.
"""

from __future__ import annotations

import json

__all__ = ["render_page"]

_PAGE = r"""<!DOCTYPE html>
<html lang="en">
<head><meta charset="utf-8"><title>%%TITLE%%</title>
<style>
html, body { margin: 0; height: 100%; font-family: system-ui, sans-serif; font-size: 13px; color: #222; }
#app { display: flex; flex-direction: column; height: 100vh; }
#top { padding: 6px 10px; border-bottom: 1px solid #ddd; background: #fafafa; }
#top b { font-size: 14px; margin-right: 12px; }
#legend { display: inline; }
.run { display: inline-block; margin-right: 14px; white-space: nowrap; }
.swatch { display: inline-block; width: 12px; height: 12px; margin-right: 5px; vertical-align: -1px;
          border-radius: 2px; }
.incomplete { color: #b00; font-weight: bold; }
#main { flex: 1; display: flex; min-height: 0; }
#meshcat-pane { flex: 1 1 58%; position: relative; overflow: hidden; min-width: 200px; }
#side { flex: 0 1 42%; max-width: 560px; min-width: 260px; border-left: 1px solid #ddd; overflow: auto;
        padding: 4px 8px; box-sizing: border-box; }
#plot { width: 100%; display: block; cursor: crosshair; }
#plot text { font-size: 11px; fill: #333; }
#readout table { border-collapse: collapse; font-size: 12px; margin-top: 4px; }
#readout td, #readout th { padding: 1px 8px; text-align: right; border-bottom: 1px solid #eee; }
#readout td:first-child, #readout th:first-child { text-align: left; }
#notes { font-size: 11px; color: #555; margin-top: 6px; }
#controls { display: flex; align-items: center; gap: 10px; padding: 6px 10px; border-top: 1px solid #ddd;
            background: #fafafa; }
#play { width: 86px; font-size: 14px; padding: 3px 6px; }
#time { flex: 1; }
#tlabel { font-variant-numeric: tabular-nums; min-width: 140px; }
.dg.main { top: 34px !important; left: 0 !important; right: auto !important; }  /* Meshcat's panel: on the 3-D view */
</style></head>
<body>
<div id="app">
<div id="top"><b>%%TITLE%%</b><span id="legend">%%LEGEND%%</span></div>
<div id="main">
  <div id="meshcat-pane"></div>
  <div id="side">
    <svg id="plot" xmlns="http://www.w3.org/2000/svg"></svg>
    <div id="readout"></div>
    <div id="notes">%%NOTES%%</div>
  </div>
</div>
<div id="controls">
  <button id="play" type="button" title="play / pause (space)">&#9654; Play</button>
  <input id="time" type="range" min="0" max="1" step="0.001" value="0" aria-label="time [s]">
  <span id="tlabel">t = 0.000 s</span>
  <label>speed <select id="speed"><option value="0.1">0.1&times;</option><option value="0.25">0.25&times;</option>
  <option value="0.5">0.5&times;</option><option value="1" selected>1&times;</option><option value="2">2&times;</option>
  </select></label>
</div>
</div>
<script>%%MAINJS%%</script>
<script>
"use strict";
window.REPLAY_DATA = %%DATA%%;
var pane = document.getElementById("meshcat-pane");
var viewer = new MeshCat.Viewer(pane);
(function () {  // Meshcat sizes its canvas to the window's height: size it to its pane instead
  const size = viewer.set_3d_pane_size.bind(viewer);
  viewer.set_3d_pane_size = function () { size(pane.clientWidth, pane.clientHeight); };
  viewer.set_3d_pane_size();
})();
var REPLAY_COMMANDS = %%COMMANDS%%;
for (const b64 of REPLAY_COMMANDS) {
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  viewer.handle_command_bytearray(bytes);
}
(function (c) {  // the camera's parent frame is turned +90 deg about x: world (x, y, z) is (x, z, -y) there
  if (!c) return;
  viewer.camera.fov = c.fov;
  viewer.camera.position.set(c.position[0], c.position[2], -c.position[1]);
  viewer.controls.target.set(c.target[0], c.target[2], -c.target[1]);
  viewer.controls.update();
  viewer.camera.updateProjectionMatrix();
  viewer.set_dirty();
})(window.REPLAY_DATA.camera);
window.REPLAY_INFO = window.REPLAY_DATA;

(function () {
  const D = window.REPLAY_DATA, A = viewer.animator, NS = "http://www.w3.org/2000/svg";
  const slider = document.getElementById("time"), label = document.getElementById("tlabel");
  const btn = document.getElementById("play"), speedSel = document.getElementById("speed");
  const svg = document.getElementById("plot");
  const dur = D.duration;
  slider.max = dur; slider.step = 1 / D.fps;
  let t = 0, playing = false, last = null;

  // ---- plot: one panel per joint ----
  const W = 520, PH = 240, ML = 52, MR = 10, MT = 18, MB = 30;
  const nj = D.joints.length;
  svg.setAttribute("viewBox", `0 0 ${W} ${nj * PH}`);
  function el(name, attrs, parent) {
    const e = document.createElementNS(NS, name);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    (parent || svg).appendChild(e);
    return e;
  }
  function ticks(lo, hi, n) {
    const raw = (hi - lo) / n, p = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 2.5, 5, 10].map(m => m * p).find(s => s >= raw);
    const out = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-12; v += step) out.push(+v.toPrecision(12));
    return out;
  }
  const xs = v => ML + (W - ML - MR) * v / dur;
  const panels = [];
  for (let j = 0; j < nj; j++) {
    const y0 = j * PH + MT, h = PH - MT - MB, lim = D.ylim[j];
    const ys = v => y0 + h * (1 - (Math.max(-lim, Math.min(lim, v)) + lim) / (2 * lim));
    const g = el("g", {});
    el("rect", {x: ML, y: y0, width: W - ML - MR, height: h, fill: "#fff", stroke: "#999"}, g);
    for (const v of ticks(-lim, lim, 4)) {
      el("line", {x1: ML, x2: W - MR, y1: ys(v), y2: ys(v), stroke: "#eee"}, g);
      el("text", {x: ML - 4, y: ys(v) + 4, "text-anchor": "end"}, g).textContent = +v.toPrecision(3);
    }
    for (const v of ticks(0, dur, 6)) {
      el("line", {x1: xs(v), x2: xs(v), y1: y0, y2: y0 + h, stroke: "#f2f2f2"}, g);
      el("text", {x: xs(v), y: y0 + h + 13, "text-anchor": "middle"}, g).textContent = v;
    }
    el("text", {x: ML, y: y0 - 5}, g).textContent = D.ylabel[j];
    el("text", {x: W - MR, y: y0 + h + 26, "text-anchor": "end"}, g).textContent = "t [s]";
    if (D.mode === "xi") {
      for (const v of [-1, 1]) el("line", {x1: ML, x2: W - MR, y1: ys(v), y2: ys(v), stroke: "#000",
                                          "stroke-dasharray": "5 3"}, g);
    }
    for (const r of D.runs) {
      if (D.mode === "e" && r.rho_band) {
        for (const sgn of [-1, 1]) {
          const pts = r.rho_band.t.map((tt, k) => `${xs(tt).toFixed(1)},${ys(sgn * r.rho_band.v[j][k]).toFixed(1)}`);
          el("polyline", {points: pts.join(" "), fill: "none", stroke: r.colour, "stroke-dasharray": "4 3",
                          "stroke-width": 1}, g);
        }
      }
      const b = r.band, pts = [];
      for (let k = 0; k < b.t.length; k++) {
        pts.push(`${xs(b.t[k]).toFixed(1)},${ys(b.lo[j][k]).toFixed(1)}`);
        pts.push(`${xs(b.t[k]).toFixed(1)},${ys(b.hi[j][k]).toFixed(1)}`);
      }
      el("polyline", {points: pts.join(" "), fill: "none", stroke: r.colour, "stroke-width": 1.2,
                      "stroke-linejoin": "round", class: "series"}, g);
    }
    const cursor = el("line", {x1: ML, x2: ML, y1: y0, y2: y0 + h, stroke: "#000", "stroke-width": 1.5,
                               id: `cursor-${j}`, class: "cursor"}, g);
    const dots = D.runs.map(r => el("circle", {r: 3.5, fill: r.colour, stroke: "#000", "stroke-width": 0.6}, g));
    panels.push({cursor, dots, ys});
  }
  svg.addEventListener("click", ev => {
    const box = svg.getBoundingClientRect(), x = (ev.clientX - box.left) * W / box.width;
    seek((x - ML) / (W - ML - MR) * dur);
  });

  // ---- readout at the shown time ----
  const readout = document.getElementById("readout");
  const rows = D.runs.map(r => {
    const tr = document.createElement("tr");
    tr.innerHTML = `<td><span class="swatch" style="background:${r.colour}"></span>${r.label}</td>` +
      D.joints.map(() => "<td></td>").join("");
    return tr;
  });
  const table = document.createElement("table");
  table.innerHTML = "<tr><th>run</th>" + D.joints.map((n, j) => `<th>${D.readout_head[j]}</th>`).join("") + "</tr>";
  rows.forEach(tr => table.appendChild(tr));
  readout.appendChild(table);

  function valueAt(r, j, tt) {
    const f = r.frames, k = Math.min(f.length - 1, Math.max(0, Math.round(Math.min(tt, r.duration) * D.fps)));
    return f[k] ? f[k][j] : null;
  }
  function show(tt) {
    t = Math.max(0, Math.min(dur, tt));
    slider.value = t;
    label.textContent = `t = ${t.toFixed(3)} s / ${dur.toFixed(3)} s`;
    const x = xs(t);
    for (let j = 0; j < nj; j++) {
      const p = panels[j];
      p.cursor.setAttribute("x1", x); p.cursor.setAttribute("x2", x);
      D.runs.forEach((r, i) => {
        const v = valueAt(r, j, t), d = p.dots[i];
        d.setAttribute("cx", xs(Math.min(t, r.duration)));
        d.setAttribute("cy", v === null ? -100 : p.ys(v));
      });
    }
    D.runs.forEach((r, i) => {
      const cells = rows[i].children;
      for (let j = 0; j < nj; j++) {
        const v = valueAt(r, j, t);
        cells[j + 1].textContent = v === null ? "–" : v.toPrecision(3);
        cells[j + 1].style.color = (D.mode === "xi" && v !== null && Math.abs(v) >= 1) ? "#b00" : "";
      }
    });
  }
  function seek(tt) {
    show(tt);
    A.seek(t);
    A.display_progress(t);
    viewer.set_dirty();
  }
  function play() {
    if (t >= dur - 1e-9) seek(0);
    A.pause();  // the page, not Meshcat's clock, advances the time
    playing = true; last = null; btn.innerHTML = "&#10074;&#10074; Pause";
  }
  function pause() { playing = false; btn.innerHTML = "&#9654; Play"; }
  function tick(now) {
    if (playing) {
      if (last !== null) seek(t + (now - last) / 1000 * parseFloat(speedSel.value));
      last = now;
      if (t >= dur) pause();
    } else if (A.playing) {  // Meshcat's own controls are playing: follow them
      show(A.time);
    }
    requestAnimationFrame(tick);
  }
  btn.addEventListener("click", () => (playing ? pause() : play()));
  slider.addEventListener("input", () => { pause(); seek(parseFloat(slider.value)); });
  document.addEventListener("keydown", ev => {
    if (ev.code === "Space" && ev.target.tagName !== "SELECT") { ev.preventDefault(); playing ? pause() : play(); }
  });
  A.pause();
  seek(0);
  requestAnimationFrame(tick);
  window.REPLAY = {seek, play, pause, time: () => t, playing: () => playing};
})();
window.REPLAY_READY = true;
</script>
</body>
</html>
"""


def _js(obj) -> str:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")


def render_page(title: str, legend: str, notes: str, mainjs: str, commands: list[str], data: dict) -> str:
    """The page; title/legend/notes are HTML (already escaped), commands base64 msgpack strings,
    data the JSON-able dict the script reads as ``window.REPLAY_DATA``."""
    out = _PAGE
    for key, value in (
        ("%%TITLE%%", title),
        ("%%LEGEND%%", legend),
        ("%%NOTES%%", notes),
        ("%%DATA%%", _js(data)),
        ("%%COMMANDS%%", _js(commands)),
    ):
        out = out.replace(key, value)
    return out.replace("%%MAINJS%%", mainjs.replace("</script>", "<\\/script>"))
