'use strict';
// The 3D view's frames: requests to /api/frame, the newest shown.
// While the camera moves, frames are rendered under a budget at reduced resolution (JPEG)
// and scaled up; when it stops, one full-quality frame (PNG) replaces them.

W.frames = {
  seq: 0,
  shownSeq: 0,
  inFlight: 0,
  movingInFlight: 0,
  dirty: null,          // 'moving' | 'still' | null: a request waiting for the frame in flight
  scale: 0.5,           // moving frames' resolution, adapted to the budget
  // The renderer's budget for a moving frame. A drag's input waits for the frame in flight
  // and then for its own, so input to display is about twice a frame: 16 ms of server
  // time leaves room for transport, decoding and drawing within 50 ms.
  budgetMs: 16,
  inputs: [],           // {t, seq}: inputs sent in a request but not yet displayed
  unsent: [],           // input times not yet in any request
  stillSince: null,     // time of the pointerup awaiting its still frame
  shown: { quality: null, width: 0, height: 0, stats: null, tf: null },
  stillBlob: null,
  latency: { moving: [], still: [], slice: [] },
  firstFrameEpochMs: null,

  input(t) { this.unsent.push(t); },

  // A moving frame waits for the one in flight and then shows the latest camera: were
  // each move to cancel the frame before it, a steady drag would never see one. Anything
  // else (the still when the mouse stops, a new transfer function or view) goes at once,
  // and the server cancels whatever this tab has in flight.
  request(quality) {
    if (quality === 'moving' && this.movingInFlight > 0) {
      if (this.dirty !== 'still') this.dirty = quality;
      return;
    }
    this.dirty = null;
    this.send(quality);
  },

  async send(quality) {
    const s = W.state, canvas = s.canvas;
    const seq = ++this.seq;
    for (const t of this.unsent) this.inputs.push({ t, seq });
    this.unsent = [];
    const k = quality === 'still' ? 1 : this.scale;
    const width = Math.max(16, Math.round(canvas.width * k)), height = Math.max(16, Math.round(canvas.height * k));
    const body = {
      volume: s.volumeIndex, tab: s.tab, seq, quality, width, height,
      camera: s.camera, tf: s.tf,
    };
    if (quality === 'moving') body.budget_ms = this.budgetMs;
    this.inFlight++;
    if (quality === 'moving') this.movingInFlight++;
    try {
      const r = await W.api('/api/frame', { method: 'POST', body: JSON.stringify(body) });
      if (r.status === 409) return;  // superseded by a newer request of ours
      if (!r.ok) throw new Error(await r.text());
      const stats = JSON.parse(r.headers.get('X-Wvol-Stats') || '{}');
      const blob = await r.blob();
      if (seq < this.shownSeq) return;
      const bitmap = await createImageBitmap(blob);
      if (seq < this.shownSeq) return;
      this.draw(bitmap, seq, quality, stats, blob);
    } catch (e) {
      W.showError('frame: ' + e.message);
    } finally {
      this.inFlight--;
      if (quality === 'moving') this.movingInFlight--;
      if (this.dirty) this.request(this.dirty);
      W.state.notifyIdle();
    }
  },

  draw(bitmap, seq, quality, stats, blob) {
    const s = W.state, ctx = s.canvas.getContext('2d');
    ctx.imageSmoothingEnabled = quality !== 'still';
    ctx.clearRect(0, 0, s.canvas.width, s.canvas.height);
    ctx.drawImage(bitmap, 0, 0, s.canvas.width, s.canvas.height);
    bitmap.close();
    const now = performance.now();
    this.shownSeq = seq;
    // One figure per displayed frame: the age of the oldest input it is the first to show.
    const covered = this.inputs.filter((i) => i.seq <= seq);
    if (covered.length && quality === 'moving') this.latency.moving.push(now - Math.min(...covered.map((i) => i.t)));
    this.inputs = this.inputs.filter((i) => i.seq > seq);
    if (quality === 'still') {
      this.stillBlob = blob;
      if (this.stillSince !== null && seq === this.seq) {
        this.latency.still.push(now - this.stillSince);
        this.stillSince = null;
      }
    }
    if (this.firstFrameEpochMs === null) this.firstFrameEpochMs = Date.now();
    if (quality === 'moving') this.adapt(stats);
    this.shown = { quality, width: stats.width, height: stats.height, stats, tf: s.tf.name };
    W.showStats(this.shown);
    W.drawOverlay();
  },

  // Keeps the moving frames' server time near the budget by their resolution.
  adapt(stats) {
    const ms = (stats.render_ms || 0) + (stats.encode_ms || 0);
    if (ms > 1.2 * this.budgetMs) this.scale = Math.max(0.2, this.scale * 0.85);
    else if (ms < 0.6 * this.budgetMs) this.scale = Math.min(1, this.scale * 1.08);
  },
};
