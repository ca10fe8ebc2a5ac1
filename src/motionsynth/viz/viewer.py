"""``motionsynth view``: one self-contained HTML page that plays motions in 3-D.

No network access is needed to open it: the motions are embedded as JSON (positions in
millimetres, integers) and drawn on a canvas by a small script in the page. Controls: play /
pause, a time slider, playback speed, drag to orbit the camera, and a list to pick motions;
ticking several shows them side by side. A timeline's take shows its current segment beside
its name, and the time slider marks the segment boundaries with their labels.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from motionsynth.core.atomic import write_bytes_atomic
from motionsynth.core.errors import MotionsynthError
from motionsynth.core.motion import Motion, segment_text

_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>motionsynth viewer</title>
<style>
body{margin:0;font:13px sans-serif;display:flex;height:100vh}
#side{width:260px;overflow:auto;border-right:1px solid #ccc;padding:8px;box-sizing:border-box}
#main{flex:1;display:flex;flex-direction:column}
#bar{padding:6px;border-bottom:1px solid #ccc;display:flex;gap:8px;align-items:center}
#view{flex:1;width:100%;background:#fff;cursor:grab}
label{display:block;margin:3px 0}
.labels{color:#666;font-size:11px}
#track{flex:1;position:relative;padding-bottom:16px}
#track input{width:100%;margin:0}
.mark{position:absolute;top:0;height:14px;border-left:2px solid #d62728;font-size:10px;line-height:10px;color:#d62728;padding:16px 0 0 2px;white-space:nowrap;pointer-events:none}
</style></head><body>
<div id="side"><b>Motions</b><div id="list"></div></div>
<div id="main"><div id="bar">
<button id="play">Play</button>
<div id="track"><input id="scrub" type="range" min="0" max="1000" value="0"><div id="marks"></div></div>
<span id="clock">0.00 s</span>
<select id="speed"><option value="0.25">0.25x</option><option value="0.5">0.5x</option><option value="1" selected>1x</option><option value="2">2x</option></select>
</div><canvas id="view"></canvas></div>
<script>
const DATA = __DATA__;
const canvas = document.getElementById("view"), ctx = canvas.getContext("2d");
const list = document.getElementById("list"), scrub = document.getElementById("scrub");
const playButton = document.getElementById("play"), clock = document.getElementById("clock");
let playing = false, time = 0, last = null, azimuth = -1.2, elevation = 0.25, drag = null;
const shown = DATA.motions.map((_, i) => i < 2);
const duration = () => Math.max(...DATA.motions.filter((_, i) => shown[i]).map(m => m.frames / m.fps), 0.001);
function segmentAt(m, t) {
  const s = m.segments.find(s => t >= s.start_s && t < s.end_s);
  return s ? s.label : (m.segments.length ? m.segments[m.segments.length - 1].label : "");
}
function drawMarks() {  // the segment boundaries of the first shown take, on the time slider
  const marks = document.getElementById("marks"); marks.innerHTML = "";
  const take = DATA.motions.find((m, i) => shown[i] && m.segments.length);
  if (!take) return;
  take.segments.forEach(s => {
    const mark = document.createElement("div"); mark.className = "mark";
    mark.style.left = (100 * s.start_s / duration()) + "%"; mark.textContent = s.label;
    marks.appendChild(mark);
  });
}
DATA.motions.forEach((m, i) => {
  const row = document.createElement("label");
  const box = document.createElement("input");
  box.type = "checkbox"; box.checked = shown[i];
  box.addEventListener("change", () => { shown[i] = box.checked; drawMarks(); draw(); });
  row.appendChild(box);
  row.appendChild(document.createTextNode(" " + m.name));
  const small = document.createElement("div"); small.className = "labels"; small.textContent = m.labels;
  row.appendChild(small); list.appendChild(row);
});
function project(p, centre, scale, ox, oy) {
  const x = p[0] - centre[0], y = p[1] - centre[1], z = p[2] - centre[2];
  const ca = Math.cos(azimuth), sa = Math.sin(azimuth), ce = Math.cos(elevation), se = Math.sin(elevation);
  const u = ca * x - sa * y, depth = sa * x + ca * y;
  const v = ce * z - se * depth;
  return [ox + u * scale, oy - v * scale];
}
function draw() {
  canvas.width = canvas.clientWidth; canvas.height = canvas.clientHeight;
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, canvas.width, canvas.height);
  const chosen = DATA.motions.filter((_, i) => shown[i]);
  const n = Math.max(chosen.length, 1), w = canvas.width / n;
  chosen.forEach((m, k) => {
    const f = Math.min(Math.floor(time * m.fps), m.frames - 1);
    const pose = [];
    for (let j = 0; j < m.joints; j++) { const o = (f * m.joints + j) * 3; pose.push([m.data[o] / 1000, m.data[o + 1] / 1000, m.data[o + 2] / 1000]); }
    const scale = Math.min(w, canvas.height) / 2.4, ox = w * k + w / 2, oy = canvas.height * 0.55;
    ctx.strokeStyle = "#ddd"; ctx.lineWidth = 1;
    for (let g = -1; g <= 1; g += 0.5) {
      for (const [a, b] of [[[g, -1, m.floor], [g, 1, m.floor]], [[-1, g, m.floor], [1, g, m.floor]]]) {
        const p = project(a, m.centre, scale, ox, oy), q = project(b, m.centre, scale, ox, oy);
        ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
      }
    }
    ctx.lineWidth = 3;
    m.bones.forEach(([a, b], s) => {
      const p = project(pose[a], m.centre, scale, ox, oy), q = project(pose[b], m.centre, scale, ox, oy);
      ctx.strokeStyle = m.colours[s]; ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
    });
    ctx.fillStyle = "#222"; ctx.fillText(m.name + "  " + m.labels, w * k + 8, 16);
    if (m.segments.length) { ctx.fillStyle = "#d62728"; ctx.fillText("now: " + segmentAt(m, time), w * k + 8, 32); }
  });
  clock.textContent = time.toFixed(2) + " s";
  scrub.value = Math.round(1000 * time / duration());
}
function tick(now) {
  if (playing) {
    if (last !== null) time = (time + (now - last) / 1000 * Number(document.getElementById("speed").value)) % duration();
    last = now; draw(); requestAnimationFrame(tick);
  }
}
playButton.addEventListener("click", () => {
  playing = !playing; playButton.textContent = playing ? "Pause" : "Play"; last = null;
  if (playing) requestAnimationFrame(tick);
});
scrub.addEventListener("input", () => { time = duration() * scrub.value / 1000; draw(); });
canvas.addEventListener("mousedown", e => { drag = [e.clientX, e.clientY, azimuth, elevation]; });
window.addEventListener("mouseup", () => { drag = null; });
window.addEventListener("mousemove", e => {
  if (!drag) return;
  azimuth = drag[2] + (e.clientX - drag[0]) * 0.01;
  elevation = Math.max(-1.4, Math.min(1.4, drag[3] + (e.clientY - drag[1]) * 0.01)); draw();
});
window.addEventListener("resize", draw);
drawMarks(); draw();
</script></body></html>
"""


def _entry(motion: Motion, index: int) -> dict:
    s = motion.skeleton
    p = motion.positions.astype(np.float64)
    colours = [
        "#1f77b4" if "left" in s.joint_names[b] else "#d62728" if "right" in s.joint_names[b] else "#222"
        for _, b in s.bones
    ]
    labels = ", ".join(f"{k}={v}" for k, v in sorted(motion.labels.items()))
    return {
        "name": f"{index}: {motion.subject or motion.source or 'motion'}",
        "labels": labels,
        "segments": [
            {"label": segment_text(s), "start_s": float(s["start_s"]), "end_s": float(s["end_s"])}
            for s in motion.metadata.get("timeline", [])
        ],
        "fps": motion.fps,
        "frames": motion.num_frames,
        "joints": s.num_joints,
        "bones": [list(b) for b in s.bones],
        "colours": colours,
        "centre": [float(v) for v in (p.reshape(-1, 3).min(0) + p.reshape(-1, 3).max(0)) / 2],
        "floor": float(p[..., 2].min()),
        "data": np.round(p * 1000).astype(np.int64).ravel().tolist(),
    }


def viewer_page(motions: Sequence[Motion]) -> str:
    if not motions:
        raise MotionsynthError("no motions to show")
    data = json.dumps({"motions": [_entry(m, i) for i, m in enumerate(motions)]}, separators=(",", ":"))
    return _PAGE.replace("__DATA__", data.replace("</", "<\\/"))


def write_viewer(motions: Sequence[Motion], out: str | Path) -> Path:
    out = Path(out)
    if out.suffix.lower() not in (".html", ".htm"):
        raise MotionsynthError(f"the viewer page must end in .html, got {out.name}")
    write_bytes_atomic(out, viewer_page(motions).encode())
    return out
