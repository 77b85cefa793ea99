"""A replay as one self-contained HTML page: no server, no network, no library; opens in any browser.

:func:`to_html` writes a :class:`tmo.viz.trace.Trace` as a single ``.html`` file: the floor, chutes coloured
by destination (the colours of :mod:`tmo.viz.colors`), closed chutes crossed out step by step, robots coloured
by the destination they carry (white when they carry nothing), play, pause, step, scrub and speed controls, a
legend and the running throughput. The recording is embedded as base64 arrays (cells as 16-bit integers).

The page's state is open to scripts and tests: ``window.tmoReplay`` has ``seek(t)``, ``step(k)``, ``play()``,
``pause()`` and ``state()`` (``{t, cells, carrying, closed, finished, throughput}`` of the row shown), and the
element ``#state`` holds the same as JSON after every redraw. A fragment ``#t=40&steps=3`` seeks to row 40 on
load and then presses the step button three times (how the headless-browser test drives it).

Example:
    >>> import tmo
    >>> from tmo.viz import html, trace
    >>> problem = tmo.Problem(tmo.Floor.small(), 6, 20, 100)
    >>> tr = trace.trace(tmo.mapping.min_dist(problem), horizon=30)
    >>> html.to_html(tr, "replay.html")  # doctest: +SKIP
"""

from __future__ import annotations

import base64
import html as html_escape
import json
from pathlib import Path
from typing import Any

import numpy as np

from tmo.problem.codes import destination_label
from tmo.viz.colors import (
    CELL_COLORS,
    DISABLED_COLOR,
    RECIRCULATION_COLOR,
    ROBOT_EDGE,
    ROBOT_EMPTY,
    destination_colors,
    top_destinations,
)
from tmo.viz.trace import Trace

__all__ = ["page_data", "to_html"]


def _b64(a: np.ndarray[Any, Any]) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def page_data(tr: Trace, *, top: int = 10) -> dict[str, Any]:
    """The data the page embeds (JSON-ready): floor, colours, legend and the recording.

    Args:
        tr: The trace.
        top: How many destinations get their own colour (the others are greys).

    Returns:
        A dict; ``positions`` and ``carrying`` are base64 little-endian ``uint16`` ``[T + 1, N_a]``
        (carrying ``65535``: nothing), ``closed`` base64 ``uint8`` ``[T + 1, M]`` (1: closed),
        ``finished`` the cumulative tasks counted towards throughput per row.
    """
    problem = tr.mapping.problem
    floor = problem.floor
    colors = destination_colors(problem, top)
    weights = problem.weights
    tops = top_destinations(problem, top).tolist()
    legend = [
        {"color": colors[d], "label": f"{destination_label(problem, d)} ({100 * weights[d]:.1f}% of volume)"}
        for d in tops
    ]
    n = problem.n_destinations
    if n - 1 > len(tops):
        legend.append({"color": colors[next(d for d in range(n - 1) if d not in tops)], "label": "other"})
    recirculation = f"recirculation ({destination_label(problem, n - 1)})"
    legend.append({"color": RECIRCULATION_COLOR, "label": recirculation})
    if problem.disabled:
        legend.append({"color": DISABLED_COLOR, "label": "out of service"})
    carrying = np.where(tr.carrying < 0, 65535, tr.carrying).astype("<u2")
    return {
        "name": floor.name,
        "rows": floor.rows,
        "cols": floor.cols,
        "layout": list(floor.layout),
        "cellColors": CELL_COLORS,
        "chutes": floor.chutes.tolist(),
        "theta": np.asarray(tr.mapping.theta).tolist(),
        "disabledColor": DISABLED_COLOR,
        "destColors": colors,
        "recirculation": n - 1,
        "robotEmpty": ROBOT_EMPTY,
        "robotEdge": ROBOT_EDGE,
        "legend": legend,
        "horizon": tr.horizon,
        "nAgents": int(tr.positions.shape[1]),
        "seed": tr.seed,
        "positions": _b64(tr.positions.astype("<u2")),
        "carrying": _b64(carrying),
        "closed": _b64((~tr.chute_open).astype(np.uint8)),
        "finished": tr.finished_by_row().tolist(),
        "throughput": tr.throughput,
    }


def to_html(tr: Trace, path: str | Path, *, top: int = 10, title: str | None = None) -> Path:
    """Writes the trace as a self-contained HTML replay (see the module documentation).

    Args:
        tr: The trace, from :func:`tmo.viz.trace.trace`.
        path: Where to write the page.
        top: How many destinations get their own colour.
        title: The page's title (default: floor, robots and horizon).

    Returns:
        The path written.
    """
    data = page_data(tr, top=top)
    heading = title or f"{data['name']}: {data['nAgents']} robots, T = {data['horizon']}, seed {tr.seed}"
    # "</" cannot end the script element early: JSON escapes it as "<\/"
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    page = _TEMPLATE.replace("__TITLE__", html_escape.escape(heading)).replace("__DATA__", payload)
    out = Path(path)
    out.write_text(page, encoding="utf-8")
    return out


_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>__TITLE__</title>
<style>
body { font: 14px system-ui, sans-serif; margin: 12px; color: #222; }
#bar { display: flex; gap: 8px; align-items: center; flex-wrap: wrap; margin: 8px 0; }
#bar button { min-width: 4em; }
#scrub { flex: 1; min-width: 200px; }
#wrap { display: flex; gap: 16px; align-items: flex-start; flex-wrap: wrap; }
canvas { border: 1px solid #ccc; image-rendering: pixelated; }
#legend div { display: flex; align-items: center; gap: 6px; margin: 2px 0; }
.sw { width: 14px; height: 14px; border: 1px solid #555; display: inline-block; }
.dot { width: 12px; height: 12px; border-radius: 50%; border: 2px solid #000; display: inline-block; }
#stats { font-variant-numeric: tabular-nums; margin: 4px 0 10px; }
#state { display: none; }
</style>
</head>
<body>
<h3>__TITLE__</h3>
<div id="bar">
  <button id="play">play</button>
  <button id="back" title="one step back">&#9664;</button>
  <button id="step" title="one step forward">&#9654;</button>
  <input id="scrub" type="range" min="0" value="0" step="1">
  <label>speed <select id="speed"><option value="2">2/s</option><option value="10" selected>10/s</option>
  <option value="30">30/s</option><option value="100">100/s</option></select></label>
</div>
<div id="stats"></div>
<div id="wrap"><canvas id="floor"></canvas><div id="legend"></div></div>
<pre id="state"></pre>
<script id="data" type="application/json">__DATA__</script>
<script>
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("data").textContent);
  const decode = (s, Type) => {
    const bin = atob(s), bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Type(bytes.buffer);
  };
  const pos = decode(D.positions, Uint16Array), carry = decode(D.carrying, Uint16Array);
  const closed = decode(D.closed, Uint8Array);
  const nA = D.nAgents, M = D.chutes.length, T = D.horizon;
  const canvas = document.getElementById("floor"), ctx = canvas.getContext("2d");
  const px = Math.max(4, Math.min(28, Math.floor(Math.min(1100 / D.cols, 800 / D.rows))));
  canvas.width = D.cols * px; canvas.height = D.rows * px;
  // the static floor, drawn once
  const bg = document.createElement("canvas"); bg.width = canvas.width; bg.height = canvas.height;
  const b = bg.getContext("2d");
  D.layout.forEach((row, r) => { for (let c = 0; c < row.length; c++) {
    b.fillStyle = D.cellColors[row[c]] || D.cellColors["."]; b.fillRect(c * px, r * px, px, px); } });
  const cross = (g, r, c, color, w) => { g.strokeStyle = color; g.lineWidth = w; g.beginPath();
    g.moveTo(c * px + 2, r * px + 2); g.lineTo(c * px + px - 2, r * px + px - 2);
    g.moveTo(c * px + px - 2, r * px + 2); g.lineTo(c * px + 2, r * px + px - 2); g.stroke(); };
  D.chutes.forEach((cell, i) => { const r = Math.floor(cell / D.cols), c = cell % D.cols, d = D.theta[i];
    b.fillStyle = d < 0 ? D.disabledColor : D.destColors[d]; b.fillRect(c * px, r * px, px, px);
    if (d === D.recirculation) cross(b, r, c, "#ffffff", Math.max(1, px / 8)); });
  // legend
  const lg = document.getElementById("legend");
  const item = (html) => { const e = document.createElement("div"); e.innerHTML = html; lg.appendChild(e); };
  item("<b>chutes</b>");
  D.legend.forEach(l => { // the label as text: destination codes are the user's
    item('<span class="sw" style="background:' + l.color + '"></span>');
    lg.lastChild.appendChild(document.createTextNode(l.label)); });
  item('<span class="sw" style="background:#9a9a9a;position:relative"><svg width="14" height="14" ' +
       'style="position:absolute;left:-1px;top:-1px"><path d="M2 2L12 12M12 2L2 12" stroke="#000" ' +
       'stroke-width="2.5"/></svg></span>closed (full, emptying)');
  item("<b>robots</b>");
  item('<span class="dot" style="background:' + D.robotEmpty + '"></span>' +
       "carrying nothing (to a workstation)");
  item('<span class="dot" style="background:' + D.destColors[0] + '"></span>carrying a package: its ' +
       "destination's colour");
  D.layout.length && item('<span class="sw" style="background:' + D.cellColors.w + '"></span>workstation ' +
       '<span class="sw" style="background:' + D.cellColors.e + '"></span>endpoint ' +
       '<span class="sw" style="background:' + D.cellColors.T + '"></span>obstacle');
  const scrub = document.getElementById("scrub"); scrub.max = T;
  const stats = document.getElementById("stats"), stateEl = document.getElementById("state");
  const playBtn = document.getElementById("play");
  let t = 0, timer = null;
  function state() {
    const cells = Array.from(pos.subarray(t * nA, (t + 1) * nA));
    const carrying = Array.from(carry.subarray(t * nA, (t + 1) * nA), v => v === 65535 ? -1 : v);
    const cl = []; for (let i = 0; i < M; i++) if (closed[t * M + i]) cl.push(i);
    return { t: t, cells: cells, carrying: carrying, closed: cl, finished: D.finished[t],
             throughput: t > 0 ? D.finished[t] / t : 0 };
  }
  function draw() {
    ctx.drawImage(bg, 0, 0);
    for (let i = 0; i < M; i++) if (closed[t * M + i]) {
      const cell = D.chutes[i];
      cross(ctx, Math.floor(cell / D.cols), cell % D.cols, "#000000", Math.max(1.5, px / 5));
    }
    const rad = px * 0.42;
    for (let a = 0; a < nA; a++) {
      const cell = pos[t * nA + a], d = carry[t * nA + a], r = Math.floor(cell / D.cols), c = cell % D.cols;
      ctx.beginPath(); ctx.arc(c * px + px / 2, r * px + px / 2, rad, 0, 2 * Math.PI);
      ctx.fillStyle = d === 65535 ? D.robotEmpty : D.destColors[d]; ctx.fill();
      ctx.lineWidth = Math.max(1, px / 9); ctx.strokeStyle = D.robotEdge; ctx.stroke();
    }
    const s = state();
    scrub.value = t;
    stats.textContent = "t = " + t + " of " + T + " | tasks finished " + s.finished + " | throughput " +
      s.throughput.toFixed(3) + " tasks per timestep | closed chutes " + s.closed.length + " of " + M;
    stateEl.textContent = JSON.stringify(s);
  }
  function seek(k) { t = Math.max(0, Math.min(T, Math.floor(Number(k)) || 0)); draw(); }
  function step(k) { seek(t + (k === undefined ? 1 : k)); if (t >= T) pause(); }
  function pause() { if (timer) clearInterval(timer); timer = null; playBtn.textContent = "play"; }
  function play() { pause(); if (t >= T) seek(0);
    timer = setInterval(() => step(1), 1000 / Number(document.getElementById("speed").value));
    playBtn.textContent = "pause"; }
  playBtn.onclick = () => timer ? pause() : play();
  document.getElementById("step").onclick = () => { pause(); step(1); };
  document.getElementById("back").onclick = () => { pause(); step(-1); };
  scrub.oninput = () => { pause(); seek(scrub.value); };
  document.getElementById("speed").onchange = () => { if (timer) play(); };
  window.tmoReplay = { seek: seek, step: step, play: play, pause: pause, state: state, horizon: T };
  const h = new URLSearchParams(location.hash.slice(1));
  seek(h.get("t") || 0);
  for (let i = 0; i < Number(h.get("steps") || 0); i++) document.getElementById("step").click();
})();
</script>
</body>
</html>
"""
