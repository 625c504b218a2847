// Over 500 lines: one canvas, its view transform and every layer drawn on it; the scenes add their own layers.
// Top view of the plane on a <canvas>: grid with coordinates and a scale bar, paths (reference,
// robot trail, other runs), robots (body and heading), the MPC's predicted horizon and a legend.
// Equal scale on both axes, y up. Wheel zooms about the cursor, drag pans, double-click fits;
// "follow" keeps the (first non-ghost) robot centred. Drawing is batched to one frame per animation frame,
// so the live stream can call requestDraw() on every sample.

const NICE_STEPS = [1, 2, 5];

// The smallest 1-2-5 × 10^k not below `value`.
export function niceStep(value) {
  if (!(value > 0) || !Number.isFinite(value)) return 1;
  const exponent = Math.floor(Math.log10(value));
  const base = 10 ** exponent;
  for (const step of NICE_STEPS) if (step * base >= value * (1 - 1e-9)) return step * base;
  return 10 * base;
}

export function formatLength(meters) {
  const abs = Math.abs(meters);
  if (abs === 0) return '0 m';
  if (abs < 1e-3) return `${+(meters * 1e6).toPrecision(3)} µm`;
  if (abs < 1) return `${+(meters * 1e3).toPrecision(3)} mm`;
  if (abs >= 1000) return `${+(meters / 1e3).toPrecision(3)} km`;
  return `${+meters.toPrecision(3)} m`;
}

function formatTick(value, step) {
  const decimals = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
  return value.toFixed(Math.min(decimals, 6));
}

export class TopView {
  // options: {background, legend: true}
  constructor(canvas, options = {}) {
    this.canvas = canvas;
    this.context = canvas.getContext('2d');
    this.options = { legend: true, ...options };
    this.paths = []; // {label, color, width, dash, x: number[], y: number[], count?}
    this.robots = []; // {x, y, theta, color, label, ghost, point (a dot, no heading)}
    this.horizon = null; // [[x, y, theta], ...]
    this.center = { x: 0, y: 0 };
    this.scale = 200; // pixels per metre
    this.follow = false;
    this.autoFit = true; // until the user zooms or pans
    this.pointer = null; // world coordinates under the cursor
    this.drawCount = 0;
    this.pending = false;
    this.cssWidth = 300;
    this.cssHeight = 200;
    this.attachInput();
    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(canvas);
    this.resize();
  }

  setPaths(paths) {
    this.paths = paths;
    this.requestDraw();
  }

  setRobots(robots) {
    this.robots = robots;
    this.requestDraw();
  }

  setHorizon(horizon) {
    this.horizon = Array.isArray(horizon) && horizon.length ? horizon : null;
    this.requestDraw();
  }

  setFollow(follow) {
    this.follow = follow;
    if (follow) this.autoFit = false;
    this.requestDraw();
  }

  clear() {
    this.paths = [];
    this.robots = [];
    this.horizon = null;
    this.autoFit = true;
    this.requestDraw();
  }

  resize() {
    const rect = this.canvas.getBoundingClientRect();
    const ratio = window.devicePixelRatio || 1;
    this.cssWidth = Math.max(50, rect.width);
    this.cssHeight = Math.max(50, rect.height);
    this.canvas.width = Math.round(this.cssWidth * ratio);
    this.canvas.height = Math.round(this.cssHeight * ratio);
    this.ratio = ratio;
    this.requestDraw();
  }

  requestDraw() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.draw();
    });
  }

  toScreen(x, y) {
    return [this.cssWidth / 2 + (x - this.center.x) * this.scale, this.cssHeight / 2 - (y - this.center.y) * this.scale];
  }

  toWorld(px, py) {
    return { x: this.center.x + (px - this.cssWidth / 2) / this.scale, y: this.center.y - (py - this.cssHeight / 2) / this.scale };
  }

  bounds() {
    let minX = Infinity, minY = Infinity, maxX = -Infinity, maxY = -Infinity;
    const take = (x, y) => {
      if (!Number.isFinite(x) || !Number.isFinite(y)) return;
      if (x < minX) minX = x;
      if (x > maxX) maxX = x;
      if (y < minY) minY = y;
      if (y > maxY) maxY = y;
    };
    for (const path of this.paths) {
      const n = path.count ?? Math.min(path.x.length, path.y.length);
      for (let i = 0; i < n; i++) take(path.x[i], path.y[i]);
    }
    for (const robot of this.robots) take(robot.x, robot.y);
    if (this.horizon) for (const p of this.horizon) take(p[0], p[1]);
    return minX <= maxX ? { minX, minY, maxX, maxY } : null;
  }

  fit() {
    const b = this.bounds();
    if (!b) return;
    const width = Math.max(b.maxX - b.minX, 1e-3);
    const height = Math.max(b.maxY - b.minY, 1e-3);
    const margin = 0.12;
    this.center = { x: (b.minX + b.maxX) / 2, y: (b.minY + b.maxY) / 2 };
    this.scale = Math.min((this.cssWidth * (1 - 2 * margin)) / width, (this.cssHeight * (1 - 2 * margin)) / height);
    this.scale = Math.min(Math.max(this.scale, 1e-2), 1e7);
  }

  resetView() {
    this.autoFit = true;
    this.follow = false;
    this.requestDraw();
  }

  attachInput() {
    const canvas = this.canvas;
    canvas.addEventListener(
      'wheel',
      (event) => {
        event.preventDefault();
        const rect = canvas.getBoundingClientRect();
        const px = event.clientX - rect.left, py = event.clientY - rect.top;
        const before = this.toWorld(px, py);
        const factor = Math.exp(-event.deltaY * 0.0015);
        this.scale = Math.min(Math.max(this.scale * factor, 1e-2), 1e7);
        this.autoFit = false;
        if (!this.follow) {
          // Keep the point under the cursor where it is.
          const after = this.toWorld(px, py);
          this.center.x += before.x - after.x;
          this.center.y += before.y - after.y;
        }
        this.requestDraw();
      },
      { passive: false },
    );
    let drag = null;
    canvas.addEventListener('pointerdown', (event) => {
      drag = { x: event.clientX, y: event.clientY, center: { ...this.center } };
      canvas.setPointerCapture(event.pointerId);
      canvas.classList.add('dragging');
    });
    canvas.addEventListener('pointermove', (event) => {
      const rect = canvas.getBoundingClientRect();
      this.pointer = this.toWorld(event.clientX - rect.left, event.clientY - rect.top);
      if (drag) {
        const dx = event.clientX - drag.x, dy = event.clientY - drag.y;
        if (Math.abs(dx) + Math.abs(dy) > 2) {
          this.autoFit = false;
          if (this.follow) {
            this.follow = false;
            canvas.dispatchEvent(new CustomEvent('followchange', { detail: false }));
          }
        }
        this.center = { x: drag.center.x - dx / this.scale, y: drag.center.y + dy / this.scale };
      }
      this.requestDraw();
    });
    const end = (event) => {
      drag = null;
      canvas.classList.remove('dragging');
      if (canvas.hasPointerCapture(event.pointerId)) canvas.releasePointerCapture(event.pointerId);
    };
    canvas.addEventListener('pointerup', end);
    canvas.addEventListener('pointercancel', end);
    canvas.addEventListener('pointerleave', () => {
      this.pointer = null;
      this.requestDraw();
    });
    canvas.addEventListener('dblclick', () => this.resetView());
  }

  draw() {
    const ctx = this.context;
    ctx.setTransform(this.ratio, 0, 0, this.ratio, 0, 0);
    const w = this.cssWidth, h = this.cssHeight;
    if (this.autoFit) this.fit();
    const followed = this.follow && this.robots.find((r) => !r.ghost && !r.point);
    if (followed && Number.isFinite(followed.x) && Number.isFinite(followed.y)) this.center = { x: followed.x, y: followed.y };
    ctx.fillStyle = '#ffffff';
    ctx.fillRect(0, 0, w, h);
    this.drawGrid(ctx, w, h);
    for (const path of this.paths) this.drawPath(ctx, path);
    for (const robot of this.robots) this.drawRobot(ctx, robot);
    // Over the robot: at a slow reference the whole horizon lies within the robot's disc.
    if (this.horizon) this.drawHorizon(ctx, this.horizon);
    if (!this.paths.length && !this.robots.length && this.options.emptyText) {
      ctx.fillStyle = '#8a93a1';
      ctx.font = '13px system-ui, sans-serif';
      ctx.textAlign = 'center';
      ctx.textBaseline = 'middle';
      ctx.fillText(this.options.emptyText, w / 2, h / 2 - 20);
    }
    this.drawScaleBar(ctx, w, h);
    // A legend outside the canvas (legendElement) never hides the data; else it is drawn on it.
    if (this.options.legendElement) this.updateHtmlLegend();
    else if (this.options.legend) this.drawLegend(ctx);
    this.drawPointer(ctx, h);
    this.drawCount += 1;
    this.canvas.dataset.draws = String(this.drawCount);
  }

  drawGrid(ctx, w, h) {
    const step = niceStep(70 / this.scale);
    const major = step * (niceStep(step * 5) / step >= 5 ? 5 : 2);
    const topLeft = this.toWorld(0, 0), bottomRight = this.toWorld(w, h);
    ctx.lineWidth = 1;
    const lines = (from, to, spacing, vertical, color) => {
      ctx.strokeStyle = color;
      ctx.beginPath();
      for (let v = Math.ceil(from / spacing) * spacing; v <= to; v += spacing) {
        if (vertical) {
          const [px] = this.toScreen(v, 0);
          ctx.moveTo(Math.round(px) + 0.5, 0);
          ctx.lineTo(Math.round(px) + 0.5, h);
        } else {
          const [, py] = this.toScreen(0, v);
          ctx.moveTo(0, Math.round(py) + 0.5);
          ctx.lineTo(w, Math.round(py) + 0.5);
        }
      }
      ctx.stroke();
    };
    lines(topLeft.x, bottomRight.x, step, true, '#eef1f5');
    lines(bottomRight.y, topLeft.y, step, false, '#eef1f5');
    lines(topLeft.x, bottomRight.x, major, true, '#dde2ea');
    lines(bottomRight.y, topLeft.y, major, false, '#dde2ea');
    // Axes through the origin.
    ctx.strokeStyle = '#b8c0cc';
    ctx.beginPath();
    const [ox, oy] = this.toScreen(0, 0);
    if (ox >= 0 && ox <= w) {
      ctx.moveTo(Math.round(ox) + 0.5, 0);
      ctx.lineTo(Math.round(ox) + 0.5, h);
    }
    if (oy >= 0 && oy <= h) {
      ctx.moveTo(0, Math.round(oy) + 0.5);
      ctx.lineTo(w, Math.round(oy) + 0.5);
    }
    ctx.stroke();
    // Coordinates along the bottom and left edges, on every line (they are >= 70 px apart).
    ctx.fillStyle = '#7a8494';
    ctx.font = '10px system-ui, sans-serif';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'bottom';
    for (let v = Math.ceil(topLeft.x / step) * step; v <= bottomRight.x; v += step) {
      const [px] = this.toScreen(v, 0);
      if (px > 30 && px < w - 60) ctx.fillText(formatTick(Math.abs(v) < step / 2 ? 0 : v, step), px, h - 3);
    }
    ctx.textAlign = 'left';
    ctx.textBaseline = 'middle';
    for (let v = Math.ceil(bottomRight.y / step) * step; v <= topLeft.y; v += step) {
      const [, py] = this.toScreen(0, v);
      if (py > 12 && py < h - 88) ctx.fillText(formatTick(Math.abs(v) < step / 2 ? 0 : v, step), 3, py);
    }
    ctx.textAlign = 'right';
    ctx.textBaseline = 'bottom';
    ctx.fillText('x [m] →', w - 6, h - 14);
    ctx.save();
    ctx.translate(14, h - 40);
    ctx.rotate(-Math.PI / 2);
    ctx.textAlign = 'left';
    ctx.fillText('y [m] →', 0, 0);
    ctx.restore();
  }

  drawPath(ctx, path) {
    const n = path.count ?? Math.min(path.x.length, path.y.length);
    if (n < 1) return;
    ctx.save();
    ctx.strokeStyle = path.color || '#1f77b4';
    ctx.lineWidth = path.width || 2;
    ctx.lineJoin = 'round';
    ctx.lineCap = 'round';
    ctx.setLineDash(path.dash || []);
    ctx.beginPath();
    let started = false;
    let lastX = NaN, lastY = NaN;
    for (let i = 0; i < n; i++) {
      const x = path.x[i], y = path.y[i];
      if (!Number.isFinite(x) || !Number.isFinite(y)) {
        started = false;
        continue;
      }
      const [px, py] = this.toScreen(x, y);
      // Skip sub-pixel steps: long slow runs have thousands of nearly coincident points.
      if (started && Math.abs(px - lastX) < 0.5 && Math.abs(py - lastY) < 0.5 && i < n - 1) continue;
      if (started) ctx.lineTo(px, py);
      else ctx.moveTo(px, py);
      started = true;
      lastX = px;
      lastY = py;
    }
    ctx.stroke();
    if (path.startMarker) {
      const [sx, sy] = this.toScreen(path.x[0], path.y[0]);
      ctx.setLineDash([]);
      ctx.fillStyle = '#ffffff';
      ctx.beginPath();
      ctx.arc(sx, sy, 3.5, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    }
    ctx.restore();
  }

  drawHorizon(ctx, horizon) {
    ctx.save();
    ctx.strokeStyle = '#e8710a';
    ctx.fillStyle = '#e8710a';
    ctx.lineWidth = 1.5;
    ctx.setLineDash([4, 3]);
    ctx.beginPath();
    horizon.forEach((p, i) => {
      const [px, py] = this.toScreen(p[0], p[1]);
      if (i) ctx.lineTo(px, py);
      else ctx.moveTo(px, py);
    });
    ctx.stroke();
    ctx.setLineDash([]);
    for (const p of horizon) {
      const [px, py] = this.toScreen(p[0], p[1]);
      ctx.beginPath();
      ctx.arc(px, py, 2.2, 0, 2 * Math.PI);
      ctx.fill();
    }
    ctx.restore();
  }

  // A fixed on-screen size keeps the pose readable at any zoom: a disc with a heading wedge.
  drawRobot(ctx, robot) {
    if (!Number.isFinite(robot.x) || !Number.isFinite(robot.y)) return;
    const [px, py] = this.toScreen(robot.x, robot.y);
    if (robot.point) {
      // A point of interest without a heading (a look-ahead point, an end effector...).
      ctx.save();
      ctx.fillStyle = robot.color || '#555';
      ctx.strokeStyle = '#ffffff';
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      ctx.arc(px, py, 4.5, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
      ctx.restore();
      return;
    }
    const theta = Number.isFinite(robot.theta) ? robot.theta : 0;
    const radius = robot.ghost ? 6 : 9;
    ctx.save();
    ctx.translate(px, py);
    ctx.rotate(-theta);
    ctx.globalAlpha = robot.ghost ? 0.7 : 1;
    ctx.fillStyle = robot.ghost ? '#ffffff' : robot.color || '#1f77b4';
    ctx.strokeStyle = robot.ghost ? robot.color || '#555' : '#0b2942';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.arc(0, 0, radius, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
    // Wheels on the axle (perpendicular to the heading).
    if (!robot.ghost) {
      ctx.fillStyle = '#0b2942';
      ctx.fillRect(-4, -radius - 2.5, 8, 3);
      ctx.fillRect(-4, radius - 0.5, 8, 3);
    }
    // Heading.
    ctx.strokeStyle = robot.ghost ? robot.color || '#555' : '#ffffff';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(0, 0);
    ctx.lineTo(radius * 0.95, 0);
    ctx.stroke();
    ctx.fillStyle = robot.ghost ? robot.color || '#555' : '#0b2942';
    ctx.beginPath();
    ctx.moveTo(radius + 7, 0);
    ctx.lineTo(radius + 1, -4);
    ctx.lineTo(radius + 1, 4);
    ctx.closePath();
    ctx.fill();
    ctx.restore();
  }

  drawScaleBar(ctx, w, h) {
    const length = niceStep(100 / this.scale);
    const pixels = length * this.scale;
    const x1 = w - 16, x0 = x1 - pixels, y = h - 30;
    ctx.save();
    ctx.fillStyle = 'rgba(255,255,255,0.85)';
    ctx.fillRect(x0 - 8, y - 18, pixels + 16, 26);
    ctx.strokeStyle = '#222';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x0, y - 5);
    ctx.lineTo(x0, y);
    ctx.lineTo(x1, y);
    ctx.lineTo(x1, y - 5);
    ctx.stroke();
    ctx.fillStyle = '#222';
    ctx.font = '11px system-ui, sans-serif';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'bottom';
    ctx.fillText(formatLength(length), (x0 + x1) / 2, y - 4);
    ctx.restore();
  }

  legendEntries() {
    const entries = [];
    for (const path of this.paths) if (path.label) entries.push({ label: path.label, color: path.color, dash: path.dash, kind: 'line' });
    if (this.horizon) entries.push({ label: 'MPC predicted horizon', color: '#e8710a', dash: [4, 3], kind: 'dots' });
    for (const robot of this.robots) if (robot.label) entries.push({ label: robot.label, color: robot.ghost ? '#ffffff' : robot.color, stroke: robot.ghost ? robot.color : robot.point ? robot.color : '#0b2942', kind: 'robot' });
    return entries;
  }

  updateHtmlLegend() {
    const entries = this.legendEntries();
    const key = JSON.stringify(entries);
    if (key === this.legendKey) return;
    this.legendKey = key;
    const items = entries.map((entry) => {
      const item = document.createElement('span');
      item.className = 'legend-item';
      const swatch = document.createElement('span');
      swatch.className = `legend-swatch legend-${entry.kind}`;
      if (entry.kind === 'robot') {
        swatch.style.background = entry.color;
        swatch.style.borderColor = entry.stroke;
      } else {
        swatch.style.borderTopColor = entry.color;
        swatch.style.borderTopStyle = entry.dash && entry.dash.length ? 'dashed' : 'solid';
      }
      item.append(swatch, document.createTextNode(entry.label));
      return item;
    });
    this.options.legendElement.replaceChildren(...items);
  }

  drawLegend(ctx) {
    const entries = this.legendEntries();
    if (!entries.length) return;
    ctx.save();
    ctx.font = '11px system-ui, sans-serif';
    ctx.textAlign = 'left';
    const width = Math.max(...entries.map((e) => ctx.measureText(e.label).width)) + 44;
    const height = entries.length * 16 + 8;
    ctx.fillStyle = 'rgba(255,255,255,0.9)';
    ctx.strokeStyle = '#d0d6df';
    ctx.lineWidth = 1;
    ctx.fillRect(28.5, 8.5, width, height);
    ctx.strokeRect(28.5, 8.5, width, height);
    entries.forEach((entry, i) => {
      const y = 20 + i * 16;
      ctx.strokeStyle = entry.kind === 'robot' ? entry.stroke : entry.color;
      ctx.fillStyle = entry.color;
      ctx.lineWidth = 2;
      ctx.setLineDash(entry.dash || []);
      if (entry.kind === 'robot') {
        ctx.setLineDash([]);
        ctx.lineWidth = 1.5;
        ctx.beginPath();
        ctx.arc(46, y, 5, 0, 2 * Math.PI);
        ctx.fill();
        ctx.stroke();
      } else {
        ctx.beginPath();
        ctx.moveTo(36, y);
        ctx.lineTo(56, y);
        ctx.stroke();
      }
      ctx.setLineDash([]);
      ctx.fillStyle = '#333';
      ctx.textBaseline = 'middle';
      ctx.fillText(entry.label, 64, y);
    });
    ctx.restore();
  }

  drawPointer(ctx, h) {
    if (!this.pointer) return;
    const text = `x = ${this.pointer.x.toFixed(3)} m, y = ${this.pointer.y.toFixed(3)} m`;
    ctx.save();
    ctx.font = '11px ui-monospace, monospace';
    ctx.textAlign = 'left';
    const width = ctx.measureText(text).width + 10;
    ctx.fillStyle = 'rgba(255,255,255,0.9)';
    ctx.fillRect(26, h - 34, width, 16);
    ctx.fillStyle = '#333';
    ctx.textBaseline = 'middle';
    ctx.fillText(text, 31, h - 26);
    ctx.restore();
  }
}
