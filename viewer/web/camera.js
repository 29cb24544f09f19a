'use strict';
// Cameras in the patient frame (LPS, mm), as the renderer takes them: eye, at, up, a
// vertical field of view or an orthographic half height (scale).
const W = {};

W.v3 = {
  add: (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]],
  sub: (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]],
  mul: (a, s) => [a[0] * s, a[1] * s, a[2] * s],
  dot: (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2],
  cross: (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]],
  len: (a) => Math.hypot(a[0], a[1], a[2]),
  norm: (a) => { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; },
  // Rodrigues: v turned by `angle` radians about the unit axis k.
  rotate: (v, k, angle) => {
    const c = Math.cos(angle), s = Math.sin(angle), d = W.v3.dot(k, v) * (1 - c), x = W.v3.cross(k, v);
    return [v[0] * c + x[0] * s + k[0] * d, v[1] * c + x[1] * s + k[1] * d, v[2] * c + x[2] * s + k[2] * d];
  },
};

W.camera = {
  copy: (c) => JSON.parse(JSON.stringify(c)),

  basis(c) {
    const f = W.v3.norm(W.v3.sub(c.at, c.eye));
    const r = W.v3.norm(W.v3.cross(f, c.up));
    return { f, r, u: W.v3.cross(r, f) };
  },

  // Turntable: horizontal drags turn about the patient's superior axis (+z), vertical ones
  // about the camera's right; the up vector turns with it, so the view never flips.
  orbit(c, dxRad, dyRad) {
    const z = [0, 0, 1];
    let off = W.v3.sub(c.eye, c.at), up = c.up;
    off = W.v3.rotate(off, z, -dxRad);
    up = W.v3.rotate(up, z, -dxRad);
    const r = W.v3.norm(W.v3.cross(W.v3.mul(off, -1), up));
    off = W.v3.rotate(off, r, -dyRad);
    up = W.v3.rotate(up, r, -dyRad);
    return { ...c, eye: W.v3.add(c.at, off), up: W.v3.norm(up) };
  },

  // factor < 1 moves closer (or narrows the orthographic view).
  zoom(c, factor) {
    if (c.ortho) return { ...c, scale: Math.min(1e6, Math.max(1e-3, c.scale * factor)) };
    const off = W.v3.sub(c.eye, c.at);
    const d = Math.min(1e6, Math.max(1e-2, W.v3.len(off) * factor));
    return { ...c, eye: W.v3.add(c.at, W.v3.mul(W.v3.norm(off), d)) };
  },

  // Pans by pixels of a view `height` px tall.
  pan(c, dxPx, dyPx, height) {
    const b = W.camera.basis(c);
    const halfH = c.ortho ? c.scale : W.v3.len(W.v3.sub(c.at, c.eye)) * Math.tan((c.fov * Math.PI) / 360);
    const mmPerPx = (2 * halfH) / height;
    const move = W.v3.add(W.v3.mul(b.r, -dxPx * mmPerPx), W.v3.mul(b.u, dyPx * mmPerPx));
    return { ...c, eye: W.v3.add(c.eye, move), at: W.v3.add(c.at, move) };
  },

  // Moves the orbit centre to p, keeping the direction and distance of view.
  recenter(c, p) {
    const off = W.v3.sub(c.eye, c.at);
    return { ...c, at: p.slice(), eye: W.v3.add(p, off) };
  },

  // Pixel position of patient point p in a width x height view, or null behind the eye.
  project(c, p, width, height) {
    const b = W.camera.basis(c), d = W.v3.sub(p, c.eye);
    const z = W.v3.dot(d, b.f);
    let x = W.v3.dot(d, b.r), y = W.v3.dot(d, b.u), halfH;
    if (c.ortho) {
      halfH = c.scale;
    } else {
      if (z <= 1e-6) return null;
      halfH = Math.tan((c.fov * Math.PI) / 360);
      x /= z;
      y /= z;
    }
    const halfW = (halfH * width) / height;
    return [((x / halfW + 1) * width) / 2, ((1 - y / halfH) * height) / 2];
  },
};
