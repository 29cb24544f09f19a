'use strict';
// The page's state and wiring: the volume, the camera, the transfer function, input
// events, the panels, and the hooks the end-to-end test reads (window.wvolTest).

const params = new URLSearchParams(location.search);
W.state = {
  token: params.get('t') || '',
  tab: (crypto.randomUUID ? crypto.randomUUID() : String(Math.random()).slice(2)).replace(/[^A-Za-z0-9_-]/g, ''),
  canvas: document.getElementById('view3d'),
  volumes: [], volumeIndex: 0, facts: null,
  camera: null, viewName: 'front', tf: null, tfPreset: 'skin', tfEdited: false, presets: [],
  notifyIdle() {},
};

W.api = (path, init = {}) =>
  fetch(path, { ...init, headers: { 'X-Wvol-Token': W.state.token, ...(init.headers || {}) }, cache: 'no-store' });

W.showError = (message) => { document.getElementById('error').textContent = message; };

function row(table, cells) {
  const tr = table.insertRow();
  for (const c of cells) tr.insertCell().textContent = c;
}

const human = (b) => (b >= 1 << 30 ? (b / (1 << 30)).toFixed(2) + ' GiB' : b >= 1 << 20 ? (b / (1 << 20)).toFixed(1) + ' MiB' : (b / 1024).toFixed(1) + ' KiB');

function showFacts(f) {
  const t = document.getElementById('facts');
  t.innerHTML = '';
  row(t, ['file', f.name]);
  row(t, ['dims', f.dims.join(' × ') + ' ' + f.type]);
  row(t, ['spacing', f.spacing.map((s) => +s.toPrecision(4)).join(' × ') + ' mm']);
  row(t, ['origin', f.origin.map((s) => +s.toFixed(2)).join(', ') + ' (LPS)']);
  row(t, ['size', `${human(f.file_bytes)} of ${human(f.original_bytes)} (${f.ratio.toFixed(1)}:1, ${f.bits_per_voxel.toFixed(2)} bpv)`]);
  row(t, ['coding', f.lossless ? 'lossless' : `lossy, keep ${f.keep_percent}%`]);
  row(t, ['PSNR', 'not stored in the file (wvol report FILE ORIGINAL)']);
  row(t, ['scene', f.scene.length ? f.scene.join(', ') : 'none']);
  row(t, ['values', f.value_range.map((v) => +v.toPrecision(6)).join(' .. ')]);
}

W.showStats = (shown) => {
  const t = document.getElementById('stats'), s = shown.stats || {};
  t.innerHTML = '';
  const levels = s.samples_at_level || [0, 0, 0], total = levels.reduce((a, b) => a + b, 0) || 1;
  row(t, ['frame', `${shown.quality} ${s.width}×${s.height}`]);
  row(t, ['render', `${(s.render_ms || 0).toFixed(1)} ms + encode ${(s.encode_ms || 0).toFixed(1)} ms, ${human(s.bytes || 0)}`]);
  row(t, ['samples', `${(s.samples || 0).toLocaleString()}`]);
  row(t, ['cells', `${(s.cells || 0).toLocaleString()} decoded`]);
  row(t, ['levels', levels.map((n, l) => `L${l} ${((100 * n) / total).toFixed(0)}%`).join(' · ')]);
  const m = W.frames.latency.moving, sorted = [...m].sort((a, b) => a - b);
  if (sorted.length) row(t, ['input→frame', `${sorted[Math.floor(sorted.length / 2)].toFixed(0)} ms median (${sorted.length})`]);
  document.getElementById('frame-badge').textContent = shown.quality === 'still' ? '' : 'moving';
};

W.drawOverlay = () => {
  const o = document.getElementById('overlay3d'), ctx = o.getContext('2d');
  ctx.clearRect(0, 0, o.width, o.height);
  const p = W.slices.crosshair && W.state.camera && W.camera.project(W.state.camera, W.slices.crosshair, o.width, o.height);
  if (!p) return;
  ctx.strokeStyle = 'rgba(255, 200, 0, 0.8)';
  ctx.beginPath();
  ctx.moveTo(p[0] - 8, p[1]); ctx.lineTo(p[0] + 8, p[1]);
  ctx.moveTo(p[0], p[1] - 8); ctx.lineTo(p[0], p[1] + 8);
  ctx.stroke();
};

// The `wvol render` command that remakes the displayed still exactly.
W.commandArgs = () => {
  const s = W.state, c = s.camera, f = (v) => v.map((x) => String(+x.toPrecision(17))).join(',');
  const args = ['render', s.facts.path, '--tf', s.tfEdited ? 'view-tf.json' : s.tfPreset,
    '--size', `${s.canvas.width}x${s.canvas.height}`, '--eye', f(c.eye), '--at', f(c.at), '--up', f(c.up)];
  if (c.ortho) args.push('--ortho', '--ortho-scale', String(c.scale));
  else args.push('--fov', String(c.fov));
  args.push('-o', 'view.png');
  return args;
};
W.command = () => 'wvol ' + W.commandArgs().map((a) => (/^[\w.,\/:=+-]+$/.test(a) ? a : `'${a.replace(/'/g, `'\\''`)}'`)).join(' ');
W.updateCommand = () => { if (W.state.camera) document.getElementById('command').value = W.command(); };

// ParaView's JSON preset form of the current transfer function (for --tf).
function tfAsParaView(tf) {
  return JSON.stringify([{ Name: tf.name, ColorSpace: 'RGB', RGBPoints: tf.color.flat(),
    Points: tf.opacity.flatMap((q) => [q[0], q[1], 0.5, 0]) }], null, 1);
}

function download(blob, name) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

function setCamera(c, quality, t = performance.now()) {
  W.state.camera = c;
  W.frames.input(t);
  W.frames.request(quality);
  W.drawOverlay();
  W.updateCommand();
}

function namedView(name) {
  const v = W.state.facts.views[name], ortho = document.getElementById('ortho').checked;
  return { eye: v.eye, at: v.at, up: v.up, fov: v.fov, ortho, scale: v.scale };
}

function wirePointer() {
  const canvas = W.state.canvas, pointers = new Map();
  let last = null, pinch = null, stillTimer = null;
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    canvas.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, [e.clientX, e.clientY]);
    last = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
    if (pointers.size === 2) {
      const [a, b] = [...pointers.values()];
      pinch = Math.hypot(a[0] - b[0], a[1] - b[1]);
    }
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!pointers.has(e.pointerId) || !last) return;
    const t = performance.now();
    pointers.set(e.pointerId, [e.clientX, e.clientY]);
    if (pointers.size === 2 && pinch) {
      const [a, b] = [...pointers.values()], d = Math.hypot(a[0] - b[0], a[1] - b[1]);
      setCamera(W.camera.zoom(W.state.camera, pinch / d), 'moving', t);
      pinch = d;
      return;
    }
    const dx = e.clientX - last.x, dy = e.clientY - last.y;
    last.x = e.clientX;
    last.y = e.clientY;
    if (!dx && !dy) return;
    const c = last.pan ? W.camera.pan(W.state.camera, dx, dy, canvas.height)
      : W.camera.orbit(W.state.camera, (dx / canvas.height) * Math.PI, (dy / canvas.height) * Math.PI);
    setCamera(c, 'moving', t);
  });
  const end = (e) => {
    if (!pointers.delete(e.pointerId)) return;
    if (pointers.size === 0) {
      last = null;
      pinch = null;
      W.frames.stillSince = performance.now();
      W.frames.request('still');
    }
  };
  canvas.addEventListener('pointerup', end);
  canvas.addEventListener('pointercancel', end);
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    setCamera(W.camera.zoom(W.state.camera, Math.exp(e.deltaY * 0.001)), 'moving');
    clearTimeout(stillTimer);
    stillTimer = setTimeout(() => W.frames.request('still'), 150);
  }, { passive: false });
}

function selectTf(name) {
  const p = W.state.presets.find((q) => q.name === name);
  if (!p) return;
  W.state.tf = JSON.parse(JSON.stringify(p));
  W.state.tfPreset = name;
  W.state.tfEdited = false;
  W.tfEditor.draw();
  W.frames.request('still');
  W.updateCommand();
}

function wirePanel() {
  const $ = (id) => document.getElementById(id);
  $('tf').addEventListener('change', () => selectTf($('tf').value));
  $('view').addEventListener('change', () => { W.state.viewName = $('view').value; setCamera(namedView($('view').value), 'still'); });
  $('ortho').addEventListener('change', () => setCamera({ ...namedView(W.state.viewName), ...{ ortho: $('ortho').checked } }, 'still'));
  $('center-crosshair').addEventListener('click', () => W.slices.crosshair && setCamera(W.camera.recenter(W.state.camera, W.slices.crosshair), 'still'));
  $('wl').addEventListener('change', () => W.slices.setPreset($('wl').value));
  $('volume').addEventListener('change', () => loadVolume(Number($('volume').value)));
  $('save-png').addEventListener('click', () => W.frames.stillBlob && download(W.frames.stillBlob, 'view.png'));
  $('save-tf').addEventListener('click', () => download(new Blob([tfAsParaView(W.state.tf)], { type: 'application/json' }), 'view-tf.json'));
  $('copy-command').addEventListener('click', () => {
    const text = W.command();
    $('command').value = text;
    (navigator.clipboard ? navigator.clipboard.writeText(text) : Promise.reject()).catch(() => { $('command').select(); document.execCommand('copy'); });
  });
  document.body.addEventListener('dragover', (e) => { e.preventDefault(); document.body.classList.add('dragover'); });
  document.body.addEventListener('dragleave', () => document.body.classList.remove('dragover'));
  document.body.addEventListener('drop', async (e) => {
    e.preventDefault();
    document.body.classList.remove('dragover');
    const file = e.dataTransfer.files[0];
    if (!file) return;
    const r = await W.api('/api/tf', { method: 'POST', body: await file.text() });
    if (!r.ok) { $('tf-message').textContent = `${file.name}: ${await r.text()}`; return; }
    W.state.tf = await r.json();
    W.state.tfEdited = true;
    $('tf-message').textContent = `${file.name}: ${W.state.tf.name}`;
    W.tfEditor.draw();
    W.frames.request('still');
    W.updateCommand();
  });
}

async function loadVolume(index) {
  const s = W.state;
  s.volumeIndex = index;
  s.facts = s.volumes[index];
  showFacts(s.facts);
  s.camera = namedView(s.viewName);
  W.frames.request('still');
  W.slices.reset();
  W.updateCommand();
  const h = await W.api(`/api/histogram?v=${index}`);
  if (h.ok) W.tfEditor.setHistogram(await h.json());
}

function sizeCanvases() {
  const size = Number(params.get('size'));
  const side = size > 0 ? Math.min(4096, size) : Math.max(256, Math.min(window.innerWidth - 380, window.innerHeight - 330));
  for (const id of ['view3d', 'overlay3d']) {
    const c = document.getElementById(id);
    c.width = c.height = side;
    c.style.width = c.style.height = side + 'px';
  }
}

async function main() {
  sizeCanvases();
  W.slices.init();
  W.tfEditor.init();
  const [volumes, presets] = await Promise.all([W.api('/api/volumes'), W.api('/api/presets')]);
  if (!volumes.ok) { W.showError(`cannot load: ${volumes.status} ${await volumes.text()}`); return; }
  W.state.volumes = await volumes.json();
  W.state.presets = await presets.json();
  const vs = document.getElementById('volume');
  W.state.volumes.forEach((v, i) => vs.add(new Option(v.name, String(i))));
  const tfs = document.getElementById('tf');
  for (const p of W.state.presets) tfs.add(new Option(p.name, p.name));
  tfs.value = 'skin';
  selectTfSilently('skin');
  wirePointer();
  wirePanel();
  W.slices.setPreset(document.getElementById('wl').value);
  await loadVolume(0);
}

function selectTfSilently(name) {
  const p = W.state.presets.find((q) => q.name === name) || W.state.presets[0];
  W.state.tf = JSON.parse(JSON.stringify(p));
  W.state.tfPreset = p.name;
}

window.wvolTest = {
  get firstFrameEpochMs() { return W.frames.firstFrameEpochMs; },
  get latency() { return W.frames.latency; },
  reset() { W.frames.latency = { moving: [], still: [], slice: [] }; },
  idle() {
    const f = W.frames;
    return f.inFlight === 0 && !f.dirty && f.unsent.length === 0 && f.shown.quality === 'still' &&
      f.shownSeq === f.seq && W.slices.idle();
  },
  commandArgs: () => W.commandArgs(),
  command: () => W.command(),
  frameDataURL: () => W.state.canvas.toDataURL('image/png'),
  frameInfo: () => W.frames.shown,
};

main().catch((e) => W.showError(e.message));
