// The plan view: the tank from above on a 2D canvas (no WebGL): x along the tank from the
// LRF end to the right, δ (+ starboard) downwards, so starboard is at the bottom; δ is drawn
// to a larger scale than x, so that centimetres show. The walls, the track setpoint, the
// allowance band (±B/4 in waves, ±B/10 in calm water: the paper's), the twin's predicted
// track dashed with its band (docs/TWIN.md), the trajectory so far and the model now.

export class PlanView {
  constructor(canvas) {
    this.canvas = canvas;
    this.tank = null;    // {length_m, width_m}
    this.beam = null;    // B (m)
    this.offset = 0;     // track setpoint (m)
    this.waves = true;   // band ±B/4 (waves) or ±B/10 (calm)
    this.track = [];     // [[x, δ], ...]
    this.pose = null;    // {x, delta}
    this.prediction = null; // {x: [...], delta: [...], band} from the twin
    this.pending = false;
  }

  /** The twin's predicted δ(x), drawn dashed with its ±band; null clears it. */
  setPrediction(xs, deltas, band) {
    this.prediction = xs ? { x: xs, delta: deltas, band } : null;
    this.canvas.dataset.predicted = String(xs ? xs.length : 0);
    this.schedule();
  }

  setRun(tank, beam, offset, waves) {
    Object.assign(this, { tank, beam, offset, waves });
    this.schedule();
  }

  add(x, delta) {
    if (!Number.isFinite(x) || !Number.isFinite(delta)) return;
    const last = this.track[this.track.length - 1];
    if (last && x < last[0] - 5) this.track = []; // a new run from the start zone
    if (!last || Math.abs(x - last[0]) > 0.02 || Math.abs(delta - last[1]) > 0.005) this.track.push([x, delta]);
    if (this.track.length > 20000) this.track.splice(0, this.track.length - 20000);
    this.pose = { x, delta };
    this.canvas.dataset.points = String(this.track.length);
    this.canvas.dataset.x = x.toFixed(3);
    this.schedule();
  }

  clearTrack() { this.track = []; this.pose = null; this.schedule(); }

  schedule() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => { this.pending = false; this.draw(); });
  }

  draw() {
    const c = this.canvas, w = c.clientWidth || 600, h = 170, dpr = window.devicePixelRatio || 1;
    if (c.width !== Math.round(w * dpr)) { c.width = Math.round(w * dpr); c.height = Math.round(h * dpr); c.style.height = `${h}px`; }
    const g = c.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    g.font = "12px system-ui, sans-serif";
    if (!this.tank) { g.fillText("no tank: choose a run", 8, 20); return; }
    const L = this.tank.length_m, W = this.tank.width_m, m = 14;
    // x is scaled to the width; y is exaggerated so that a few cm of δ show
    const X = (x) => m + (x / L) * (w - 2 * m);
    const Y = (y) => h / 2 + (y / (W / 2)) * (h / 2 - m);
    g.fillStyle = "#e6f0ff"; g.fillRect(X(0), Y(-W / 2), X(L) - X(0), Y(W / 2) - Y(-W / 2));
    g.strokeStyle = "#000"; g.lineWidth = 3;
    g.strokeRect(X(0), Y(-W / 2), X(L) - X(0), Y(W / 2) - Y(-W / 2));
    if (this.beam) {
      const half = this.beam / (this.waves ? 4 : 10);
      g.fillStyle = "rgba(0, 107, 27, 0.22)";
      g.fillRect(X(0), Y(this.offset - half), X(L) - X(0), Y(this.offset + half) - Y(this.offset - half));
      g.fillStyle = "#000";
      g.fillText(`±B/${this.waves ? 4 : 10} = ±${half.toFixed(3)} m`, X(0) + 4, Y(-W / 2) + 14);
    }
    g.setLineDash([8, 6]); g.strokeStyle = "#003f9e"; g.lineWidth = 1.5;
    g.beginPath(); g.moveTo(X(0), Y(this.offset)); g.lineTo(X(L), Y(this.offset)); g.stroke();
    g.setLineDash([]);
    g.fillText("port", X(L) - 30, Y(-W / 2) + 14);
    g.fillText("starboard", X(L) - 62, Y(W / 2) - 4);
    if (this.prediction && this.prediction.x.length > 1) {
      const { x: px, delta: pd, band } = this.prediction;
      const line = (dy) => {
        g.beginPath(); g.moveTo(X(px[0]), Y(pd[0] + dy));
        for (let i = 1; i < px.length; i++) g.lineTo(X(px[i]), Y(pd[i] + dy));
        g.stroke();
      };
      g.strokeStyle = "#6a00a8"; g.lineWidth = 2; g.setLineDash([6, 4]); line(0);
      g.lineWidth = 1; g.setLineDash([2, 4]); line(band); line(-band);
      g.setLineDash([]);
      g.fillStyle = "#6a00a8"; g.fillText("twin (dashed)", X(0) + 4, Y(W / 2) - 4);
    }
    if (this.track.length > 1) {
      g.strokeStyle = "#b00000"; g.lineWidth = 2; g.beginPath();
      g.moveTo(X(this.track[0][0]), Y(this.track[0][1]));
      for (const [x, y] of this.track) g.lineTo(X(x), Y(y));
      g.stroke();
    }
    if (this.pose) {
      const { x, delta } = this.pose;
      g.fillStyle = "#000";
      g.beginPath(); g.arc(X(x), Y(delta), 6, 0, 2 * Math.PI); g.fill();
      g.fillText(`x ${x.toFixed(2)} m, δ ${delta.toFixed(3)} m`, Math.min(X(x) + 8, w - 140), Y(delta) - 8);
    }
  }
}
