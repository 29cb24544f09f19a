'use strict';
// The transfer-function editor: the volume's histogram (log counts, from the cell
// averages: no full decode) under the opacity curve, whose points are dragged, added
// (double-click) and removed (right-click); the colour map runs along the bottom.

W.tfEditor = {
  canvas: null,
  histogram: null,
  drag: -1,
  range: [0, 1],  // value axis shown

  init() {
    const c = (this.canvas = document.getElementById('tf-editor'));
    c.addEventListener('pointerdown', (e) => this.down(e));
    c.addEventListener('pointermove', (e) => this.move(e));
    c.addEventListener('pointerup', () => this.up());
    c.addEventListener('dblclick', (e) => this.add(e));
    c.addEventListener('contextmenu', (e) => { e.preventDefault(); this.remove(e); });
  },

  setHistogram(h) {
    this.histogram = h;
    this.range = [h.lo, h.hi > h.lo ? h.hi : h.lo + 1];
    this.draw();
  },

  plot() { return { x0: 4, y0: 4, w: this.canvas.width - 8, h: this.canvas.height - 22 }; },
  toX(value) { const p = this.plot(); return p.x0 + ((value - this.range[0]) / (this.range[1] - this.range[0])) * p.w; },
  toY(a) { const p = this.plot(); return p.y0 + (1 - a) * p.h; },
  fromX(x) { const p = this.plot(); return this.range[0] + ((x - p.x0) / p.w) * (this.range[1] - this.range[0]); },
  fromY(y) { const p = this.plot(); return Math.max(0, Math.min(1, 1 - (y - p.y0) / p.h)); },

  colorAt(x) {
    const pts = W.state.tf.color;
    if (x <= pts[0][0]) return pts[0].slice(1);
    for (let i = 1; i < pts.length; ++i) {
      if (x <= pts[i][0]) {
        const a = pts[i - 1], b = pts[i], t = b[0] > a[0] ? (x - a[0]) / (b[0] - a[0]) : 1;
        return [1, 2, 3].map((k) => a[k] + t * (b[k] - a[k]));
      }
    }
    return pts[pts.length - 1].slice(1);
  },

  draw() {
    const c = this.canvas, ctx = c.getContext('2d'), p = this.plot();
    ctx.fillStyle = '#000';
    ctx.fillRect(0, 0, c.width, c.height);
    if (this.histogram) {
      const n = this.histogram.counts.length, top = Math.log1p(Math.max(...this.histogram.counts));
      ctx.fillStyle = '#444';
      for (let i = 0; i < n; ++i) {
        const hgt = (Math.log1p(this.histogram.counts[i]) / top) * p.h;
        ctx.fillRect(p.x0 + (i / n) * p.w, p.y0 + p.h - hgt, Math.ceil(p.w / n), hgt);
      }
    }
    if (!W.state.tf) return;
    for (let x = 0; x < p.w; ++x) {
      const rgb = this.colorAt(this.fromX(p.x0 + x));
      ctx.fillStyle = `rgb(${rgb.map((v) => Math.round(v * 255)).join(',')})`;
      ctx.fillRect(p.x0 + x, p.y0 + p.h + 4, 1, 12);
    }
    const pts = W.state.tf.opacity;
    ctx.strokeStyle = '#fff';
    ctx.beginPath();
    ctx.moveTo(p.x0, this.toY(pts[0][1]));
    for (const q of pts) ctx.lineTo(this.toX(q[0]), this.toY(q[1]));
    ctx.lineTo(p.x0 + p.w, this.toY(pts[pts.length - 1][1]));
    ctx.stroke();
    ctx.fillStyle = '#6cf';
    for (const q of pts) ctx.fillRect(this.toX(q[0]) - 3, this.toY(q[1]) - 3, 6, 6);
  },

  pointAt(e) {
    const b = this.canvas.getBoundingClientRect(), x = e.clientX - b.left, y = e.clientY - b.top;
    const pts = W.state.tf.opacity;
    let best = -1, bestD = 8;
    pts.forEach((q, i) => { const d = Math.hypot(this.toX(q[0]) - x, this.toY(q[1]) - y); if (d < bestD) { best = i; bestD = d; } });
    return { best, x, y };
  },

  down(e) {
    if (e.button !== 0) return;
    this.drag = this.pointAt(e).best;
    if (this.drag >= 0) this.canvas.setPointerCapture(e.pointerId);
  },

  move(e) {
    if (this.drag < 0) return;
    const { x, y } = this.pointAt(e), pts = W.state.tf.opacity, i = this.drag;
    const lo = i > 0 ? pts[i - 1][0] : -Infinity, hi = i + 1 < pts.length ? pts[i + 1][0] : Infinity;
    pts[i] = [Math.max(lo, Math.min(hi, this.fromX(x))), this.fromY(y)];
    this.changed('moving');
  },

  up() {
    if (this.drag < 0) return;
    this.drag = -1;
    this.changed('still');
  },

  add(e) {
    const { x, y } = this.pointAt(e), pts = W.state.tf.opacity, v = this.fromX(x);
    let i = pts.findIndex((q) => q[0] > v);
    if (i < 0) i = pts.length;
    pts.splice(i, 0, [v, this.fromY(y)]);
    this.changed('still');
  },

  remove(e) {
    const { best } = this.pointAt(e), pts = W.state.tf.opacity;
    if (best < 0 || pts.length <= 1) return;
    pts.splice(best, 1);
    this.changed('still');
  },

  changed(quality) {
    W.state.tfEdited = true;
    W.state.tf.name = 'custom';
    this.draw();
    W.frames.input(performance.now());
    if (quality === 'still') W.frames.stillSince = performance.now();
    W.frames.request(quality);
    W.updateCommand();
  },
};
