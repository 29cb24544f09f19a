'use strict';
// The three slice views: each slice comes from /api/slice as values (in the volume's
// integer type for exact slices, else float32; NaN outside the volume) in display
// orientation (radiological: patient's left on the right), decoded by the server through
// random access; window/level is applied here, so changing it costs no request.

W.slices = {
  axes: ['axial', 'coronal', 'sagittal'],
  view: {},      // axis -> {canvas, index, want, busy, data: {w, h, values}, t0}
  wl: { window: 80, level: 40 },
  presets: { brain: [80, 40], bone: [2000, 500], lung: [1500, -600] },
  crosshair: null,  // patient point

  init() {
    for (const axis of this.axes) {
      const canvas = document.getElementById('slice-' + axis);
      const slider = document.getElementById('slider-' + axis);
      const v = { axis, canvas, slider, index: -1, want: 0, busy: false, data: null, t0: null };
      this.view[axis] = v;
      canvas.addEventListener('wheel', (e) => {
        e.preventDefault();
        this.step(axis, e.deltaY > 0 ? 1 : -1, performance.now());
      }, { passive: false });
      slider.addEventListener('input', () => this.go(axis, Number(slider.value), performance.now()));
      canvas.addEventListener('pointerdown', (e) => this.click(axis, e));
      canvas.addEventListener('pointermove', (e) => this.readout(axis, e));
    }
  },

  geometry(axis) { return W.state.facts.slices[axis]; },

  reset() {
    const f = W.state.facts;
    const [lo, hi] = f.value_range;
    this.presets.full = [Math.max(1, hi - lo), (hi + lo) / 2];
    for (const axis of this.axes) {
      const g = this.geometry(axis), v = this.view[axis];
      v.slider.max = String(g.count - 1);
      v.index = -1;
      v.data = null;
      this.go(axis, Math.floor(g.count / 2), null);
    }
    this.crosshair = this.centre();
  },

  centre() {
    const pts = this.axes.map((a) => this.planePoint(a, this.view[a].want, this.geometry(a).width / 2, this.geometry(a).height / 2));
    // The axial plane gives z, the coronal y, the sagittal x (for any orientation, take each
    // plane's own normal component).
    return pts[0].map((_, k) => (pts[0][k] + pts[1][k] + pts[2][k]) / 3);
  },

  planePoint(axis, index, u, v) {
    const g = this.geometry(axis);
    return [0, 1, 2].map((k) => g.corner[k] + index * g.normal[k] + u * g.right[k] + v * g.down[k]);
  },

  step(axis, d, t) { this.go(axis, this.view[axis].want + d, t); },

  go(axis, index, t) {
    const g = this.geometry(axis), v = this.view[axis];
    index = Math.max(0, Math.min(g.count - 1, Math.round(index)));
    if (index === v.want && v.data && v.index === index) return;
    v.want = index;
    v.slider.value = String(index);
    if (t !== null && v.t0 === null) v.t0 = t;
    this.fetch(axis);
  },

  async fetch(axis) {
    const v = this.view[axis];
    if (v.busy) return;
    v.busy = true;
    try {
      while (v.index !== v.want) {
        const index = v.want;
        const r = await W.api(`/api/slice?v=${W.state.volumeIndex}&axis=${axis}&i=${index}`);
        if (!r.ok) throw new Error(await r.text());
        const w = Number(r.headers.get('X-Wvol-Width')), h = Number(r.headers.get('X-Wvol-Height'));
        const kinds = { i16: Int16Array, u16: Uint16Array, u8: Uint8Array, f32: Float32Array };
        const values = new (kinds[r.headers.get('X-Wvol-Type')] || Float32Array)(await r.arrayBuffer());
        v.data = { w, h, values, cells: Number(r.headers.get('X-Wvol-Cells')) };
        v.index = index;
        if (index === v.want) {
          this.draw(axis);
          if (v.t0 !== null) {
            W.frames.latency.slice.push(performance.now() - v.t0);
            v.t0 = null;
          }
        }
      }
    } catch (e) {
      W.showError('slice: ' + e.message);
    } finally {
      v.busy = false;
      W.state.notifyIdle();
    }
  },

  drawAll() { for (const a of this.axes) this.draw(a); },

  // Values to grey through the window, then onto the canvas with the pixels' true aspect.
  draw(axis) {
    const v = this.view[axis];
    if (!v.data) return;
    const { w, h, values } = v.data, g = this.geometry(axis);
    if (!v.image || v.image.width !== w || v.image.height !== h) {
      v.image = new ImageData(w, h);
      v.buffer = document.createElement('canvas');
      v.buffer.width = w;
      v.buffer.height = h;
    }
    const px = v.image.data, lo = this.wl.level - this.wl.window / 2, k = 255 / this.wl.window;
    for (let i = 0, o = 0; i < values.length; ++i, o += 4) {
      const x = values[i];
      const g8 = x !== x ? 0 : Math.max(0, Math.min(255, (x - lo) * k));  // NaN: outside the volume
      px[o] = px[o + 1] = px[o + 2] = g8;
      px[o + 3] = 255;
    }
    v.buffer.getContext('2d').putImageData(v.image, 0, 0);
    const ctx = v.canvas.getContext('2d');
    const mmW = w * W.v3.len(g.right), mmH = h * W.v3.len(g.down);
    const fit = Math.min(v.canvas.width / mmW, v.canvas.height / mmH);
    v.rect = { x: (v.canvas.width - mmW * fit) / 2, y: (v.canvas.height - mmH * fit) / 2, w: mmW * fit, h: mmH * fit };
    ctx.fillStyle = '#000';
    ctx.fillRect(0, 0, v.canvas.width, v.canvas.height);
    ctx.imageSmoothingEnabled = true;
    ctx.drawImage(v.buffer, v.rect.x, v.rect.y, v.rect.w, v.rect.h);
    this.drawCrosshair(axis);
    const label = document.getElementById('label-' + axis);
    label.textContent = `${v.index + 1}/${g.count}`;
  },

  // Slice pixel (fractional) of patient point p in this axis' plane.
  pixelOf(axis, p) {
    const g = this.geometry(axis), d = W.v3.sub(p, g.corner);
    return [W.v3.dot(d, g.right) / W.v3.dot(g.right, g.right), W.v3.dot(d, g.down) / W.v3.dot(g.down, g.down)];
  },

  drawCrosshair(axis) {
    const v = this.view[axis];
    if (!this.crosshair || !v.rect || !v.data) return;
    const [u, w] = this.pixelOf(axis, this.crosshair);
    const x = v.rect.x + (u / v.data.w) * v.rect.w, y = v.rect.y + (w / v.data.h) * v.rect.h;
    const ctx = v.canvas.getContext('2d');
    ctx.strokeStyle = 'rgba(255, 200, 0, 0.7)';
    ctx.beginPath();
    ctx.moveTo(x, v.rect.y); ctx.lineTo(x, v.rect.y + v.rect.h);
    ctx.moveTo(v.rect.x, y); ctx.lineTo(v.rect.x + v.rect.w, y);
    ctx.stroke();
  },

  // The slice pixel under a pointer event, or null off the image.
  pixelAt(axis, e) {
    const v = this.view[axis];
    if (!v.rect || !v.data) return null;
    const b = v.canvas.getBoundingClientRect();
    const u = ((e.clientX - b.left - v.rect.x) / v.rect.w) * v.data.w, w = ((e.clientY - b.top - v.rect.y) / v.rect.h) * v.data.h;
    if (u < 0 || w < 0 || u >= v.data.w || w >= v.data.h) return null;
    return [u, w];
  },

  click(axis, e) {
    const px = this.pixelAt(axis, e);
    if (!px) return;
    const p = this.planePoint(axis, this.view[axis].index, px[0], px[1]);
    this.crosshair = p;
    const t = performance.now();
    for (const other of this.axes) {
      if (other === axis) continue;
      const g = this.geometry(other);
      const idx = W.v3.dot(W.v3.sub(p, g.corner), g.normal) / W.v3.dot(g.normal, g.normal);
      this.go(other, idx, t);
    }
    this.drawAll();
    W.drawOverlay();
  },

  readout(axis, e) {
    const px = this.pixelAt(axis, e), v = this.view[axis], el = document.getElementById('cursor-readout');
    if (!px) { el.textContent = '\u00a0'; return; }
    const u = Math.floor(px[0]), w = Math.floor(px[1]);
    const value = v.data.values[w * v.data.w + u];
    const p = this.planePoint(axis, v.index, u, w);
    const unit = W.state.facts.type === 'i16' ? ' HU' : '';
    el.textContent = `${axis} (${u}, ${w}) · LPS ${p.map((x) => x.toFixed(1)).join(', ')} mm · ` +
      (value !== value ? 'outside' : `${Number(value.toPrecision(6))}${unit}`);
  },

  setPreset(name) {
    const [window, level] = this.presets[name] || this.presets.brain;
    this.wl = { window, level };
    this.drawAll();
  },

  idle() { return this.axes.every((a) => { const v = this.view[a]; return !v.busy && v.data && v.index === v.want; }); },
};
