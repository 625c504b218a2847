// Paper 003's wheeled mobile manipulator (plant wmm, sim/wmm_plant.h): on the top view the
// end effector's trail against the helix and the wall; a side view (x–z, looking along +y)
// with the arm at the current time and paper 003's statistics table (eqs. 21-22) next to the
// paper's Table II; charts of the per-direction end-effector errors, the four
// torques and the contact force.
import { registerScene, recordsAll } from '../scene_hooks.js';

const EE = ['ee_x', 'ee_y', 'ee_z', 'ee_x_ref', 'ee_y_ref', 'ee_z_ref'];
const WALL_COLOR = '#8c564b';
const EE_COLOR = '#d62728';
const REF_COLOR = '#9aa3af';

function plantParams(scenario) {
  const p = (scenario && scenario.plant && scenario.plant.params) || {};
  const num = (v, d) => (Number.isFinite(v) ? v : d);
  return {
    wall: num(p.wall_x, 2),
    offset: num(p.arm_offset, 0.145),
    baseHeight: num(p.base_height, 0.2),
    link1: num(p.link1_length, 0.11),
  };
}

function finiteRange(arrays, count) {
  let lo = Infinity;
  let hi = -Infinity;
  for (const values of arrays) {
    if (!values) continue;
    const n = count === undefined ? values.length : Math.min(count, values.length);
    for (let i = 0; i < n; i++) {
      const v = values[i];
      if (Number.isFinite(v)) {
        if (v < lo) lo = v;
        if (v > hi) hi = v;
      }
    }
  }
  return Number.isFinite(lo) ? [lo, hi] : null;
}

// The side view: x across, z up, each axis scaled to fit (z is exaggerated: the arm's height
// range is centimetres against metres of travel), with tick labels so the scales can be read.
class SideView {
  constructor(container, scenario) {
    this.params = plantParams(scenario);
    this.title = document.createElement('div');
    this.title.className = 'muted small';
    this.title.textContent = 'Side view (x–z, looking along +y; z exaggerated): end effector, helix, wall and arm';
    this.canvas = document.createElement('canvas');
    this.canvas.id = 'wmm-side-view';
    this.canvas.style.width = '100%';
    this.canvas.style.height = '200px';
    container.append(this.title, this.canvas);
    this.data = null;
    this.n = 0;
    this.resize = () => this.draw();
    window.addEventListener('resize', this.resize);
  }

  update(data, n) {
    this.data = data;
    this.n = n;
    this.draw();
  }

  destroy() {
    window.removeEventListener('resize', this.resize);
    this.canvas.remove();
    this.title.remove();
  }

  draw() {
    const canvas = this.canvas;
    const ratio = window.devicePixelRatio || 1;
    const width = Math.max(200, canvas.clientWidth || 600);
    const height = Math.max(120, canvas.clientHeight || 200);
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
    const ctx = canvas.getContext('2d');
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.fillStyle = '#ffffff';
    ctx.fillRect(0, 0, width, height);
    const d = this.data;
    if (!d || !d.ee_x) return;
    const { wall, offset, baseHeight, link1 } = this.params;
    const xr = finiteRange([d.ee_x_ref, d.ee_x, d.x], undefined) || [0, 1];
    xr[0] = Math.min(xr[0], wall - 0.2);
    xr[1] = Math.max(xr[1], wall + 0.2);
    const zr = [0, Math.max(baseHeight + link1 + 0.15, (finiteRange([d.ee_z_ref, d.ee_z]) || [0, 0.5])[1] + 0.05)];
    const margin = { left: 44, right: 10, top: 8, bottom: 22 };
    const sx = (width - margin.left - margin.right) / (xr[1] - xr[0]);
    const sz = (height - margin.top - margin.bottom) / (zr[1] - zr[0]);
    const px = (x) => margin.left + (x - xr[0]) * sx;
    const pz = (z) => height - margin.bottom - (z - zr[0]) * sz;

    // Axes with ticks.
    ctx.strokeStyle = '#d0d5dd';
    ctx.fillStyle = '#667085';
    ctx.font = '10px sans-serif';
    ctx.lineWidth = 1;
    const xStep = niceStep((xr[1] - xr[0]) / 6);
    for (let x = Math.ceil(xr[0] / xStep) * xStep; x <= xr[1]; x += xStep) {
      ctx.beginPath();
      ctx.moveTo(px(x), pz(zr[0]));
      ctx.lineTo(px(x), pz(zr[1]));
      ctx.stroke();
      ctx.fillText(`${x.toFixed(1)}`, px(x) - 8, height - 6);
    }
    const zStep = niceStep((zr[1] - zr[0]) / 4);
    for (let z = 0; z <= zr[1]; z += zStep) {
      ctx.beginPath();
      ctx.moveTo(px(xr[0]), pz(z));
      ctx.lineTo(px(xr[1]), pz(z));
      ctx.stroke();
      ctx.fillText(`${z.toFixed(2)}`, 4, pz(z) + 3);
    }
    ctx.fillText('x [m]', width - 34, height - 6);
    ctx.fillText('z [m]', 4, margin.top + 8);

    // Ground and wall.
    ctx.strokeStyle = '#344054';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(px(xr[0]), pz(0));
    ctx.lineTo(px(xr[1]), pz(0));
    ctx.stroke();
    ctx.fillStyle = 'rgba(140, 86, 75, 0.18)';
    ctx.fillRect(px(wall), pz(zr[1]), px(xr[1]) - px(wall), pz(0) - pz(zr[1]));
    ctx.strokeStyle = WALL_COLOR;
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(px(wall), pz(0));
    ctx.lineTo(px(wall), pz(zr[1]));
    ctx.stroke();

    const line = (xs, zs, count, color, widthPx, dash) => {
      ctx.strokeStyle = color;
      ctx.lineWidth = widthPx;
      ctx.setLineDash(dash || []);
      ctx.beginPath();
      let started = false;
      const m = Math.min(count, xs.length, zs.length);
      for (let i = 0; i < m; i++) {
        if (!Number.isFinite(xs[i]) || !Number.isFinite(zs[i])) continue;
        if (started) ctx.lineTo(px(xs[i]), pz(zs[i]));
        else ctx.moveTo(px(xs[i]), pz(zs[i]));
        started = true;
      }
      ctx.stroke();
      ctx.setLineDash([]);
    };
    line(d.ee_x_ref, d.ee_z_ref, d.ee_x_ref.length, REF_COLOR, 1.5, [6, 4]);
    line(d.ee_x, d.ee_z, this.n, EE_COLOR, 2);

    // The robot now: platform body, link 1 up to joint 2, link 2 to the end effector.
    const i = this.n - 1;
    if (i >= 0 && d.x && Number.isFinite(d.x[i]) && Number.isFinite(d.ee_x[i])) {
      const heading = d.theta ? d.theta[i] : 0;
      const base = d.x[i] + offset * Math.cos(heading);
      ctx.fillStyle = '#1f77b4';
      ctx.fillRect(px(d.x[i]) - 10, pz(baseHeight), 20, pz(0) - pz(baseHeight));
      ctx.strokeStyle = '#0b2942';
      ctx.lineWidth = 3;
      ctx.beginPath();
      ctx.moveTo(px(base), pz(baseHeight));
      ctx.lineTo(px(base), pz(baseHeight + link1));
      ctx.lineTo(px(d.ee_x[i]), pz(d.ee_z[i]));
      ctx.stroke();
      ctx.fillStyle = EE_COLOR;
      ctx.beginPath();
      ctx.arc(px(d.ee_x[i]), pz(d.ee_z[i]), 4, 0, 2 * Math.PI);
      ctx.fill();
    }
    canvas.dataset.drawn = String(this.n);
  }
}

// Paper 003's Table II (units not stated in the paper), by controller type.
const PAPER_TABLE = {
  pid: { e_max: [0.6118, 7.9654, 2.3811], mean: [-0.0902, 0.9431, 1.1056], s2: [14.4627, 0.1212, 1.992], l2: [6.9568, 1.5738, 1.5738] },
  smc: { e_max: [0.0817, 0.039, 0.0023], mean: [-0.0114, 0.089, -0.0293], s2: [0.0024, 0.0018, 0.003], l2: [185.09, 171.45, 320.87] },
  dcic: { e_max: [0.0025, 0.002, 0.0054], mean: [0.002, -0.0011, -0.0019], s2: [0.0014, 0.0005, 0.0021], l2: [0.0395, 0.0051, 0.0045] },
};

function format(v) {
  if (!Number.isFinite(v)) return '—';
  const a = Math.abs(v);
  return a !== 0 && (a < 1e-3 || a >= 1e4) ? v.toExponential(2) : v.toPrecision(3);
}

// Paper 003's eqs. 21-22 over the samples shown: per direction e_max, ē = Σe/N, s² = Σe²/N, and
// L²(τ) = Σ(τ − τ̄)²/N per torque. (The stored run metrics integrate the same at every step.)
function statistics(d, n) {
  const out = { e_max: [], mean: [], s2: [], l2: [] };
  for (const name of ['ee_x_e', 'ee_y_e', 'ee_z_e']) {
    const v = d[name] || [];
    let max = 0, sum = 0, sq = 0, count = 0;
    for (let i = 0; i < Math.min(n, v.length); i++) {
      if (!Number.isFinite(v[i])) continue;
      max = Math.max(max, Math.abs(v[i]));
      sum += v[i];
      sq += v[i] * v[i];
      count++;
    }
    out.e_max.push(count ? max : NaN);
    out.mean.push(count ? sum / count : NaN);
    out.s2.push(count ? sq / count : NaN);
  }
  for (const name of ['u0', 'u1', 'u2', 'u3']) {
    const v = d[name] || [];
    let sum = 0, sq = 0, count = 0;
    for (let i = 0; i < Math.min(n, v.length); i++) {
      if (!Number.isFinite(v[i])) continue;
      sum += v[i];
      sq += v[i] * v[i];
      count++;
    }
    out.l2.push(count ? Math.max(0, sq / count - (sum / count) ** 2) : NaN);
  }
  return out;
}

class StatisticsTable {
  constructor(container, scenario) {
    this.controller = scenario && scenario.controller && scenario.controller.type;
    this.node = document.createElement('div');
    this.node.id = 'wmm-statistics';
    container.append(this.node);
    this.shown = -1;
  }

  update(d, n) {
    if (n === this.shown || !d.ee_x_e) return;
    this.shown = n;
    const ours = statistics(d, n);
    const paper = PAPER_TABLE[this.controller];
    const rows = [
      ['e_max [m]', ours.e_max, paper && paper.e_max],
      ['ē [m]', ours.mean, paper && paper.mean],
      ['s_e² [m²]', ours.s2, paper && paper.s2],
    ];
    const cell = (tag, text, cls) => {
      const c = document.createElement(tag);
      c.textContent = text;
      if (cls) c.className = cls;
      return c;
    };
    const table = document.createElement('table');
    table.className = 'metrics';
    const head = document.createElement('tr');
    for (const h of ['paper 003 eq. 21-22', 'x', 'y', 'z', paper ? `paper (${this.controller}) x / y / z` : '']) head.append(cell('th', h, 'num'));
    table.append(head);
    for (const [label, values, reference] of rows) {
      const tr = document.createElement('tr');
      tr.append(cell('td', label));
      for (const v of values) tr.append(cell('td', format(v), 'num'));
      tr.append(cell('td', reference ? reference.map(format).join(' / ') : '', 'num muted'));
      table.append(tr);
    }
    const torque = cell('p', `L²(τ) [N²m²]: τ_R ${format(ours.l2[0])}, τ_L ${format(ours.l2[1])}, τ_1 ${format(ours.l2[2])}, τ_2 ${format(ours.l2[3])}` +
      (paper ? ` · paper (${this.controller}, per direction x / y / z): ${paper.l2.map(format).join(' / ')}` : ''), 'small');
    torque.id = 'wmm-l2';
    const note = cell('p', `Over the ${n} samples shown; the stored metrics (run JSON: errors.ee_x_e …, inputs.u0 …) integrate every step. The paper gives no units and an L² per direction, ours is per torque.`, 'muted small');
    this.node.replaceChildren(table, torque, note);
  }

  destroy() {
    this.node.remove();
  }
}

function niceStep(raw) {
  const power = 10 ** Math.floor(Math.log10(raw || 1));
  for (const m of [1, 2, 5, 10]) if (m * power >= raw) return m * power;
  return 10 * power;
}

const panel = {
  view: null,
  table: null,
  create(container, scenario) {
    this.view = new SideView(container, scenario);
    this.table = new StatisticsTable(container, scenario);
  },
  update(data, n) {
    if (this.view) this.view.update(data, n);
    if (this.table) this.table.update(data, n);
  },
  destroy() {
    if (this.view) this.view.destroy();
    if (this.table) this.table.destroy();
    this.view = null;
    this.table = null;
  },
};

registerScene({
  name: 'wmm',
  applies: (scenario, channels) => recordsAll(channels, EE),
  // The names of the plant's inputs u0..u3 (its channel table gives their unit, N·m), for the
  // run view's "Control inputs" chart.
  inputLabels: () => ['τ_R', 'τ_L', 'τ_1', 'τ_2'],
  charts(channels) {
    const declared = [
      {
        key: 'wmm-ee-error',
        title: 'End-effector error per direction (reference − actual)',
        series: [
          { channel: 'ee_x_e', label: 'e_x [m]', color: '#1f77b4' },
          { channel: 'ee_y_e', label: 'e_y [m]', color: '#ff7f0e' },
          { channel: 'ee_z_e', label: 'e_z [m]', color: '#2ca02c' },
        ],
        left: { label: 'error [m]' },
      },
      {
        key: 'wmm-torques',
        title: 'Torques',
        series: [
          { channel: 'u0', label: 'τ_R [N·m]', color: '#9467bd' },
          { channel: 'u1', label: 'τ_L [N·m]', color: '#8c564b' },
          { channel: 'u2', label: 'τ_1 [N·m]', color: '#e377c2' },
          { channel: 'u3', label: 'τ_2 [N·m]', color: '#17becf' },
        ],
        left: { label: 'torque [N·m]' },
      },
      {
        key: 'wmm-force',
        title: 'Contact and end-effector force',
        series: [
          { channel: 'wall_force', label: 'wall F_x [N]', color: WALL_COLOR },
          { channel: 'force_x', label: 'sensor F_x [N]', color: '#1f77b4', dash: [4, 3] },
          { channel: 'force_y', label: 'sensor F_y [N]', color: '#ff7f0e', dash: [4, 3] },
          { channel: 'force_z', label: 'sensor F_z [N]', color: '#2ca02c', dash: [4, 3] },
        ],
        left: { label: 'force [N]' },
      },
    ];
    return declared
      .map((chart) => ({ ...chart, series: chart.series.map((s) => ({ scale: 'left', ...s })).filter((s) => channels.includes(s.channel)) }))
      .filter((chart) => chart.series.length);
  },
  scene(data, n, scenario) {
    const { wall } = plantParams(scenario);
    const paths = [
      { label: 'end-effector reference (helix)', color: REF_COLOR, width: 1.5, dash: [2, 2], x: data.ee_x_ref, y: data.ee_y_ref },
      { label: 'end effector', color: EE_COLOR, width: 1.5, x: data.ee_x, y: data.ee_y, count: n },
    ];
    const yr = finiteRange([data.ee_y_ref, data.y]);
    if (yr) paths.push({ label: `wall x = ${wall} m`, color: WALL_COLOR, width: 3, x: [wall, wall], y: [yr[0] - 0.3, yr[1] + 0.3] });
    const robots = [];
    const i = n - 1;
    if (i >= 0 && Number.isFinite(data.ee_x[i]) && Number.isFinite(data.ee_y[i]))
      robots.push({ x: data.ee_x[i], y: data.ee_y[i], point: true, color: EE_COLOR, label: 'end effector' });
    return { paths, robots };
  },
  panel,
});
