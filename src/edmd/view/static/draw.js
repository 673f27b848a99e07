// edmd live view: decoding frames and drawing them, shared by the page and the notebook widget.
// No imports, so that the widget can ship this file and its own glue as one module.
//
// Frame layout (little-endian, see edmd/view/frames.py): "EDMF", u16 version, u16 flags,
// u32 n, u32 frame number, f32 Lx, Ly, c, t, then f32 x,y (2n), f32 radius (n), u8 colour (n).

export const FRAME_VERSION = 1;
const HEADER_BYTES = 32;

// A frame's fields as typed arrays over the received bytes (an ArrayBuffer, or a DataView as
// Jupyter widgets deliver binary traits).
export function decodeFrame(data) {
  let buffer = data, offset = 0;
  if (ArrayBuffer.isView(data)) {
    buffer = data.buffer;
    offset = data.byteOffset;
    if (offset % 4 !== 0) {  // typed float arrays need aligned starts: copy once
      buffer = buffer.slice(offset, offset + data.byteLength);
      offset = 0;
    }
  }
  const dv = new DataView(buffer, offset);
  const magic = String.fromCharCode(dv.getUint8(0), dv.getUint8(1), dv.getUint8(2), dv.getUint8(3));
  if (magic !== "EDMF" || dv.getUint16(4, true) !== FRAME_VERSION) {
    throw new Error("not an edmd view frame of version " + FRAME_VERSION);
  }
  const n = dv.getUint32(8, true);
  const start = offset + HEADER_BYTES;
  return {
    categorical: (dv.getUint16(6, true) & 1) === 1,
    n: n,
    number: dv.getUint32(12, true),
    lx: dv.getFloat32(16, true),
    ly: dv.getFloat32(20, true),
    c: dv.getFloat32(24, true),
    t: dv.getFloat32(28, true),
    xy: new Float32Array(buffer, start, 2 * n),
    radius: new Float32Array(buffer, start + 8 * n, n),
    colour: new Uint8Array(buffer, start + 12 * n, n),
  };
}

function css(rgb) {
  return "rgb(" + rgb[0] + "," + rgb[1] + "," + rgb[2] + ")";
}

// Disks to scale on a 2D canvas. Why a canvas and not WebGL: it draws 10^4 disks well within a
// frame's time, also in browsers without GPU access (remote desktops, headless test browsers).
// Disks of one colour are filled as one path (32 colour levels for the continuous scales), so
// a frame costs a few dozen fills instead of one per disk.
export class ParticleView {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.levels = 32;
    this.order = new Uint32Array(0);
  }

  draw(frame, palette) {
    const canvas = this.canvas, ctx = this.ctx;
    const ratio = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * ratio));
    const h = Math.max(1, Math.round(canvas.clientHeight * ratio));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
    }
    const scale = Math.min(w / frame.lx, h / frame.ly);
    const ox = 0.5 * (w - scale * frame.lx), oy = 0.5 * (h - scale * frame.ly);
    ctx.fillStyle = "#f4f4f4";
    ctx.fillRect(0, 0, w, h);
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(ox, oy, scale * frame.lx, scale * frame.ly);

    // counting sort of the disks by colour level
    const n = frame.n, levels = frame.categorical ? 10 : this.levels;
    const shift = frame.categorical ? 0 : 3;  // 256 palette entries -> 32 levels
    const start = new Uint32Array(levels + 1);
    for (let i = 0; i < n; i++) start[Math.min(frame.colour[i] >> shift, levels - 1) + 1]++;
    for (let b = 0; b < levels; b++) start[b + 1] += start[b];
    if (this.order.length < n) this.order = new Uint32Array(n);
    const fill = start.slice(0, levels), order = this.order;
    for (let i = 0; i < n; i++) order[fill[Math.min(frame.colour[i] >> shift, levels - 1)]++] = i;

    const xy = frame.xy, radius = frame.radius, lx = frame.lx, ly = frame.ly;
    ctx.save();
    ctx.beginPath();
    ctx.rect(ox, oy, scale * lx, scale * ly);
    ctx.clip();  // periodic copies are drawn beyond the edges and cut here
    for (let b = 0; b < levels; b++) {
      if (start[b + 1] === start[b]) continue;
      const entry = frame.categorical ? b : Math.min(255, (b << shift) + (1 << (shift - 1)));
      ctx.fillStyle = css(palette[entry]);
      ctx.beginPath();
      for (let k = start[b]; k < start[b + 1]; k++) {
        const i = order[k];
        const r = radius[i];
        const x = xy[2 * i], y = xy[2 * i + 1];
        // a disk that crosses an edge of the periodic box shows on the other side too
        const sx = x < r ? 1 : (x > lx - r ? -1 : 0);
        const sy = y < r ? 1 : (y > ly - r ? -1 : 0);
        this.disk(ox + scale * x, oy + scale * (ly - y), scale * r);
        if (sx !== 0) this.disk(ox + scale * (x + sx * lx), oy + scale * (ly - y), scale * r);
        if (sy !== 0) this.disk(ox + scale * x, oy + scale * (ly - y - sy * ly), scale * r);
        if (sx !== 0 && sy !== 0) {
          this.disk(ox + scale * (x + sx * lx), oy + scale * (ly - y - sy * ly), scale * r);
        }
      }
      ctx.fill();
    }
    ctx.restore();
    ctx.strokeStyle = "#888";
    ctx.lineWidth = 1;
    ctx.strokeRect(ox, oy, scale * lx, scale * ly);
  }

  disk(x, y, r) {
    if (r < 0.75) {  // below a pixel an arc is a dot: a square is as good and much cheaper
      this.ctx.rect(x - r, y - r, 2 * r, 2 * r);
    } else {
      this.ctx.moveTo(x + r, y);
      this.ctx.arc(x, y, r, 0, 2 * Math.PI);
    }
  }
}

// A small line/bar plot: series of {x, y, color, dash, bars, width, guide}; optional log y
// axis. The axes fit the data series; guides (theory lines) are drawn where they fall.
export class Plot {
  constructor(canvas, options) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.options = options;
  }

  draw(series) {
    const canvas = this.canvas, ctx = this.ctx, opt = this.options;
    const ratio = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * ratio));
    const h = Math.max(1, Math.round(canvas.clientHeight * ratio));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
    }
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    const W = w / ratio, H = h / ratio;
    const left = 48, right = 8, top = 18, bottom = 26;
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, W, H);
    const ty = (v) => (opt.logy ? (v > 0 ? Math.log10(v) : NaN) : v);
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (const s of series) {
      if (s.guide) continue;  // a guide line (theory) is drawn where it falls, not fitted in
      for (let i = 0; i < s.x.length; i++) {
        const y = ty(s.y[i]);
        if (!isFinite(y) || !isFinite(s.x[i])) continue;
        x0 = Math.min(x0, s.x[i]); x1 = Math.max(x1, s.x[i]);
        y0 = Math.min(y0, y); y1 = Math.max(y1, y);
      }
    }
    if (opt.xmin !== undefined) x0 = opt.xmin;
    if (opt.xmax !== undefined) x1 = opt.xmax;
    if (opt.ymin !== undefined) y0 = Math.max(y0, opt.ymin);
    if (!isFinite(x0) || !isFinite(y0)) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
    if (x1 <= x0) x1 = x0 + 1;
    if (y1 - y0 < 1e-12) { y0 -= opt.logy ? 0.5 : Math.max(1e-3, Math.abs(y0) * 0.1); y1 = y0 + (opt.logy ? 1 : 2 * Math.max(1e-3, Math.abs(y0) * 0.1)); }
    const pad = 0.05 * (y1 - y0);
    y0 -= pad; y1 += pad;
    const px = (x) => left + (x - x0) / (x1 - x0) * (W - left - right);
    const py = (y) => top + (1 - (y - y0) / (y1 - y0)) * (H - top - bottom);
    // axes and labels
    ctx.strokeStyle = "#999"; ctx.lineWidth = 1;
    ctx.strokeRect(left, top, W - left - right, H - top - bottom);
    ctx.fillStyle = "#333"; ctx.font = "11px sans-serif";
    ctx.textAlign = "center";
    ctx.fillText(opt.xlabel || "", left + 0.5 * (W - left - right), H - 4);
    ctx.fillText(fmt(x0), left, H - 14);
    ctx.fillText(fmt(x1), W - right - 8, H - 14);
    ctx.textAlign = "left";
    ctx.fillText(opt.title || "", left, 12);
    ctx.textAlign = "right";
    const yl = (v) => (opt.logy ? fmt(Math.pow(10, v)) : fmt(v));
    ctx.fillText(yl(y1), left - 3, top + 8);
    ctx.fillText(yl(y0), left - 3, H - bottom);
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, W - left - right, H - top - bottom);
    ctx.clip();
    for (const s of series) {
      ctx.strokeStyle = s.color; ctx.fillStyle = s.color;
      ctx.setLineDash(s.dash ? [5, 4] : []);
      ctx.lineWidth = 1.5;
      if (s.bars) {
        for (let i = 0; i < s.x.length; i++) {
          const y = ty(s.y[i]);
          if (!isFinite(y)) continue;
          const xa = px(s.x[i] - 0.5 * s.width), xb = px(s.x[i] + 0.5 * s.width);
          ctx.fillRect(xa, py(y), Math.max(1, xb - xa - 1), py(y0) - py(y));
        }
        continue;
      }
      ctx.beginPath();
      let open = false;
      for (let i = 0; i < s.x.length; i++) {
        const y = ty(s.y[i]);
        if (!isFinite(y)) { open = false; continue; }
        if (open) ctx.lineTo(px(s.x[i]), py(y)); else ctx.moveTo(px(s.x[i]), py(y));
        open = true;
      }
      ctx.stroke();
    }
    ctx.restore();
    ctx.setLineDash([]);
  }
}

export function fmt(v) {
  if (!isFinite(v)) return "";
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-2 || a >= 1e4)) return v.toExponential(1);
  return (Math.round(v * 1000) / 1000).toString();
}

// The three live plots of a stats message (see LiveStats in edmd/view/frames.py).
export class StatsPlots {
  constructor(canvases) {
    this.temperature = new Plot(canvases.temperature,
      {title: "T against c (dashed: Haff's law)", xlabel: "c = 2C/N", logy: true});
    this.histogram = new Plot(canvases.histogram,
      {title: "|v|² histogram, MB fit (line)", xlabel: "s = m|v − V_cm|²/T", logy: true,
       xmin: 0, ymin: -4});
    this.a2 = new Plot(canvases.a2, {title: "Sonine a2 against c", xlabel: "c = 2C/N"});
  }

  draw(stats) {
    const hist = stats.history;
    const tSeries = [{x: hist.c, y: hist.temperature, color: "#1f77b4"}];
    if (stats.haff) tSeries.push({x: stats.haff.c, y: stats.haff.temperature, color: "#d62728", dash: true, guide: true});
    this.temperature.draw(tSeries);
    const h = stats.histogram;
    this.histogram.draw([
      {x: h.s, y: h.density, color: "#9ecae1", bars: true, width: h.width},
      {x: h.s, y: h.mb, color: "#d62728"},
    ]);
    const zero = hist.c.length ? [hist.c[0], hist.c[hist.c.length - 1]] : [0, 1];
    this.a2.draw([{x: zero, y: [0, 0], color: "#bbb", dash: true, guide: true},
                  {x: hist.c, y: hist.a2, color: "#2ca02c"}]);
  }
}

// Count frames drawn over the last second.
export class RateMeter {
  constructor() { this.times = []; }
  tick() {
    const now = performance.now();
    this.times.push(now);
    while (this.times.length && this.times[0] < now - 1000) this.times.shift();
  }
  get fps() { return this.times.length; }
}

// The whole view (particles, plots, controls) inside `root`; `send(message)` delivers a control
// message to the Python side (ViewSession.command). Used as it is by the page and the widget.
export class ViewerUI {
  constructor(root, send) {
    this.send = send;
    this.palettes = null;
    this.status = null;
    this.stats = null;
    this.framesDrawn = 0;
    this.lastFrame = null;
    this.meter = new RateMeter();
    root.classList.add("edmd-view");
    root.innerHTML = `
      <style>
        .edmd-view { font: 13px sans-serif; color: #222; display: flex; flex-wrap: wrap; gap: 12px; }
        .edmd-view .particles { width: min(72vh, 640px); height: min(72vh, 640px); display: block; }
        .edmd-view .side { display: flex; flex-direction: column; gap: 6px; min-width: 320px; }
        .edmd-view .side canvas { width: 360px; height: 150px; display: block; border: 1px solid #ddd; }
        .edmd-view .controls { display: flex; flex-wrap: wrap; gap: 6px; align-items: center; max-width: 640px; }
        .edmd-view .main { max-width: 640px; }
        .edmd-view .readout { font-family: monospace; white-space: pre-wrap; }
        .edmd-view .message { color: #a33; max-width: 640px; }
        .edmd-view input[type=number] { width: 5em; }
      </style>
      <div class="main">
        <div class="controls">
          <button class="pause">pause</button>
          <label>speed <input class="speed" type="range" min="0" max="6" step="0.05" value="2"></label>
          <span class="speed-value"></span>
          <label>ε <input class="eps" type="number" min="0" max="1" step="0.01"></label>
          <button class="apply-eps" title="a new run from the current state">set ε</button>
          <label>colour <select class="color">
            <option value="speed">speed</option><option value="density">local density</option>
            <option value="species">species</option></select></label>
          <button class="snapshot">snapshot PNG</button>
          <button class="stop" title="stop the simulation (and the server)">stop</button>
        </div>
        <canvas class="particles"></canvas>
        <div class="readout"></div>
        <div class="message"></div>
      </div>
      <div class="side">
        <canvas class="plot-temperature"></canvas>
        <canvas class="plot-histogram"></canvas>
        <canvas class="plot-a2"></canvas>
      </div>`;
    const q = (s) => root.querySelector(s);
    this.el = {pause: q(".pause"), speed: q(".speed"), speedValue: q(".speed-value"),
               eps: q(".eps"), applyEps: q(".apply-eps"), color: q(".color"),
               snapshot: q(".snapshot"), stop: q(".stop"), readout: q(".readout"),
               message: q(".message"), canvas: q(".particles")};
    this.particles = new ParticleView(this.el.canvas);
    this.plots = new StatsPlots({temperature: q(".plot-temperature"),
                                 histogram: q(".plot-histogram"), a2: q(".plot-a2")});
    this.el.pause.onclick = () => this.send({type: this.status && this.status.paused ? "resume" : "pause"});
    // the speed slider is logarithmic: 10^value collisions per frame
    this.el.speed.oninput = () => { this.el.speedValue.textContent = this.speedFromSlider() + " coll./frame"; };
    this.el.speed.onchange = () => this.send({type: "speed", collisions_per_frame: this.speedFromSlider()});
    this.el.applyEps.onclick = () => {
      const eps = parseFloat(this.el.eps.value);
      if (eps >= 0 && eps <= 1) this.send({type: "restitution", eps: eps});
    };
    this.el.color.onchange = () => this.send({type: "color", color: this.el.color.value});
    this.el.snapshot.onclick = () => this.snapshot();
    this.el.stop.onclick = () => this.send({type: "stop"});
  }

  speedFromSlider() {
    return Math.max(1, Math.round(Math.pow(10, parseFloat(this.el.speed.value))));
  }

  onHello(hello) {
    this.palettes = hello.palettes;
    this.hello = hello;
    this.onStatus(hello.status);
    if (hello.stats) this.onStats(hello.stats);
  }

  onStatus(status) {
    this.status = status;
    this.el.pause.textContent = status.paused ? "resume" : "pause";
    if (document.activeElement !== this.el.speed) {
      this.el.speed.value = Math.log10(status.collisions_per_frame);
      this.el.speedValue.textContent = status.collisions_per_frame + " coll./frame";
    }
    if (document.activeElement !== this.el.eps && status.eps !== null) this.el.eps.value = status.eps;
    this.el.color.value = status.color;
    this.el.message.textContent = status.stopped ? "stopped" : status.message;
    this.el.pause.disabled = this.el.stop.disabled = status.stopped;
  }

  onStats(stats) {
    this.stats = stats;
    this.plots.draw(stats);
  }

  // Draw a frame (ArrayBuffer or DataView); returns the decoded header.
  onFrame(data) {
    const frame = decodeFrame(data);
    const mode = frame.categorical ? "species" : (this.status ? this.status.color : "speed");
    this.particles.draw(frame, this.palettes[mode]);
    this.framesDrawn++;
    this.meter.tick();
    this.lastFrame = {number: frame.number, n: frame.n, c: frame.c, t: frame.t};
    const T = this.stats ? this.stats.temperature : NaN;
    const a2 = this.stats ? this.stats.a2 : NaN;
    const dim = this.hello ? this.hello.dim : 2;
    this.el.readout.textContent =
      `N = ${this.hello ? this.hello.n : frame.n}${dim === 3 ? " (3D: the slice z = Lz/2)" : ""}` +
      `   c = ${frame.c.toFixed(3)}   t = ${fmt(frame.t)}   T = ${fmt(T)}   a2 = ${fmt(a2)}` +
      `   ${this.meter.fps} frames/s`;
    return this.lastFrame;
  }

  snapshot() {
    const c = this.lastFrame ? this.lastFrame.c.toFixed(2) : "0";
    this.el.canvas.toBlob((blob) => {
      const a = document.createElement("a");
      a.href = URL.createObjectURL(blob);
      a.download = `edmd-view-c${c}.png`;
      document.body.appendChild(a);
      a.click();
      setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
    }, "image/png");
  }
}
