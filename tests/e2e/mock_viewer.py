#!/usr/bin/env python3
"""A stand-in for `wvol view`, for testing the harness (viewer_e2e.py) itself: the same
command line, first stdout line, page elements and window.wvolTest hooks as the viewer's
contract, but every 3D frame is a `wvol render` run (azimuth, elevation and field of view
only) and the slices are synthetic. Not a viewer: slow, and nothing beyond the contract.

Usage: mock_viewer.py [--fault NAME] WVOL FILE.wvol --port 0 --no-browser

--fault breaks one thing, for seeing the harness fail: psnr (the frames are rendered 3
degrees off what commandArgs() says), orbit (dragging does nothing), blank-slice (the
sagittal slice stays black), exit (exit status 3 on SIGTERM), exception (a page exception
on the first orbit).
"""
import http.server
import json
import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import urllib.parse

sys.dont_write_bytecode = True   # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np  # noqa: E402

import png  # noqa: E402

PAGE = r"""<!doctype html><meta charset=utf-8><title>mock wvol view</title>
<style>body{margin:0;background:#222;color:#ddd;font:12px sans-serif}#row{display:flex;gap:8px}
canvas{background:#000;display:block}</style>
<div><select id=tf><option>skin<option>bone<option>muscle</select>
<select id=view><option>front<option>back<option>left<option>right<option>top<option>bottom</select>
<select id=wl><option>brain<option>bone<option>lung</select></div>
<div id=row><canvas id=view3d></canvas><div>
<canvas id=slice-axial width=128 height=128></canvas><input type=range id=slider-axial>
<canvas id=slice-coronal width=128 height=128></canvas><input type=range id=slider-coronal>
<canvas id=slice-sagittal width=128 height=128></canvas><input type=range id=slider-sagittal>
</div></div>
<script>
const FILE = %(file)s, DIMS = %(dims)s, FAULT = %(fault)s, token = new URLSearchParams(location.search).get('t');
const size = Number(new URLSearchParams(location.search).get('size') || 512);
const c3 = document.getElementById('view3d');
c3.width = size; c3.height = size; c3.style.width = size + 'px'; c3.style.height = size + 'px';
const g3 = c3.getContext('2d');
const VIEWS = {front: [0, 0], back: [180, 0], left: [90, 0], right: [-90, 0], top: [0, 80], bottom: [0, -80]};
const S = {tf: 'skin', az: 0, el: 0, fov: 30, wl: 'brain'};
const T = {firstFrameEpochMs: null, latency: {moving: [], still: [], slice: []},
           reset() { this.latency = {moving: [], still: [], slice: []}; }};
window.wvolTest = T;
let quality = null, inflight = 0, dirty = false, pendingInput = null, stillFrom = null, dragging = null;
let shown = {w: 0, h: 0, tf: null};
function args(w, h) {
  return ['render', FILE, '--tf', S.tf, '--size', w + 'x' + h, '--azimuth', String(S.az),
          '--elevation', String(S.el), '--fov', String(S.fov), '-o', 'view.png'];
}
T.commandArgs = () => args(size, size);
T.command = () => 'wvol ' + T.commandArgs().join(' ');
T.frameDataURL = () => c3.toDataURL('image/png');
T.frameInfo = () => ({quality, width: c3.width, height: c3.height, tf: shown.tf, stats: {}});
T.idle = () => !inflight && !dirty && !dragging && quality === 'still' && slicesPending === 0;
async function draw(moving) {
  if (inflight) { dirty = true; return; }
  dirty = false; inflight++;
  const since = pendingInput; pendingInput = null;
  const w = moving ? size / 4 : size, q = new URLSearchParams({t: token, a: JSON.stringify(args(w, w))});
  try {
    const blob = await (await fetch('/frame?' + q)).blob();
    const bmp = await createImageBitmap(blob);
    g3.fillStyle = '#000'; g3.fillRect(0, 0, size, size);
    g3.imageSmoothingEnabled = true; g3.drawImage(bmp, 0, 0, size, size);
    quality = moving ? 'moving' : 'still'; shown.tf = S.tf;
    const now = performance.now();
    if (T.firstFrameEpochMs === null) T.firstFrameEpochMs = Date.now();
    if (moving && since !== null) T.latency.moving.push(now - since);
    if (!moving && stillFrom !== null) { T.latency.still.push(now - stillFrom); stillFrom = null; }
  } finally { inflight--; }
  if (dirty) draw(!!dragging);
}
c3.addEventListener('contextmenu', e => e.preventDefault());
c3.addEventListener('pointerdown', e => { dragging = {x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey};
  c3.setPointerCapture(e.pointerId); });
c3.addEventListener('pointermove', e => {
  if (!dragging) return;
  const dx = e.clientX - dragging.x, dy = e.clientY - dragging.y; dragging.x = e.clientX; dragging.y = e.clientY;
  if (FAULT === 'exception' && !dragging.pan) throw new Error('mock fault: exception');
  if (dragging.pan) S.az += dx * 0.05;
  else if (FAULT !== 'orbit') { S.az -= dx * 0.5; S.el = Math.max(-80, Math.min(80, S.el + dy * 0.5)); }
  if (pendingInput === null) pendingInput = performance.now();
  draw(true);
});
c3.addEventListener('pointerup', () => { dragging = null; stillFrom = performance.now(); draw(false); });
c3.addEventListener('wheel', e => { e.preventDefault(); S.fov = Math.max(5, Math.min(90, S.fov * (e.deltaY > 0 ? 1.1 : 0.9)));
  stillFrom = performance.now(); draw(false); }, {passive: false});
document.getElementById('tf').onchange = e => { S.tf = e.target.value; stillFrom = performance.now(); draw(false); };
document.getElementById('view').onchange = e => { [S.az, S.el] = VIEWS[e.target.value]; draw(false); };
document.getElementById('wl').onchange = e => { S.wl = e.target.value; for (const a of AX) slice(a, null); };
const AX = ['axial', 'coronal', 'sagittal'], N = {axial: DIMS[2], coronal: DIMS[1], sagittal: DIMS[0]};
let slicesPending = 0;
async function slice(axis, since) {
  slicesPending++;
  const s = document.getElementById('slider-' + axis), cv = document.getElementById('slice-' + axis);
  try {
    const q = new URLSearchParams({t: token, axis, i: s.value, wl: S.wl});
    const bmp = await createImageBitmap(await (await fetch('/slice?' + q)).blob());
    if (!(FAULT === 'blank-slice' && axis === 'sagittal')) cv.getContext('2d').drawImage(bmp, 0, 0, cv.width, cv.height);
    if (since !== null) T.latency.slice.push(performance.now() - since);
  } finally { slicesPending--; }
}
for (const a of AX) {
  const s = document.getElementById('slider-' + a);
  s.min = 0; s.max = N[a] - 1; s.value = Math.floor(N[a] / 2);
  s.oninput = () => slice(a, performance.now());
  document.getElementById('slice-' + a).addEventListener('wheel', e => {
    e.preventDefault(); const t = performance.now();
    s.value = Number(s.value) + (e.deltaY > 0 ? 1 : -1); slice(a, t); }, {passive: false});
  slice(a, null);
}
stillFrom = null; draw(false);
</script>"""

WL = {"brain": (40, 80), "bone": (400, 1800), "lung": (-600, 1500)}


def main(argv):
    fault = None
    if argv[:1] == ["--fault"]:
        fault, argv = argv[1], argv[2:]
    argv = [a for a in argv if a != "--no-browser"][:2]   # --port 0: any port, always
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    wvol, file = argv[0], os.path.abspath(argv[1])
    info = json.loads(subprocess.run([wvol, "info", file, "--json"], check=True,
                                     stdout=subprocess.PIPE).stdout)
    dims = info.get("dims") or info.get("dimensions") or [96, 96, 96]
    token = secrets.token_hex(8)
    tmp = tempfile.mkdtemp(prefix="mock-view-")
    lock = threading.Lock()

    class Handler(http.server.BaseHTTPRequestHandler):
        def log_message(self, *a):
            pass

        def send(self, code, body, kind):
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def do_GET(self):
            url = urllib.parse.urlparse(self.path)
            q = dict(urllib.parse.parse_qsl(url.query))
            if q.get("t") != token:
                return self.send(403, b"token", "text/plain")
            if url.path == "/":
                page = PAGE % {"file": json.dumps(file), "dims": json.dumps(dims), "fault": json.dumps(fault)}
                return self.send(200, page.encode(), "text/html; charset=utf-8")
            if url.path == "/frame":
                a = json.loads(q["a"])
                with lock:
                    out = os.path.join(tmp, "f.png")
                    a[a.index("-o") + 1] = out
                    if fault == "psnr":
                        i = a.index("--azimuth") + 1
                        a[i] = str(float(a[i]) + 3)
                    subprocess.run([wvol, *a, "-f"], check=True, stdout=subprocess.DEVNULL)
                    with open(out, "rb") as f:
                        return self.send(200, f.read(), "image/png")
            if url.path == "/slice":
                i = int(q["i"])
                level, width = WL[q["wl"]]
                y, x = np.mgrid[0:128, 0:128]
                v = (np.sin(x / 9.0 + i / 5.0) * 400 + np.cos(y / 7.0) * 300 + (i * 3 % 200))
                g = np.clip((v - (level - width / 2)) / width * 255, 0, 255).astype(np.uint8)
                rgba = np.dstack([g, g, g, np.full_like(g, 255)])
                return self.send(200, png.encode(rgba), "image/png")
            return self.send(404, b"no", "text/plain")

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    print(f"wvol view: http://127.0.0.1:{server.server_address[1]}/?t={token}", flush=True)
    signal.signal(signal.SIGTERM, lambda *_: threading.Thread(target=server.shutdown).start())
    signal.signal(signal.SIGINT, lambda *_: threading.Thread(target=server.shutdown).start())
    try:
        server.serve_forever()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 3 if fault == "exit" else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
