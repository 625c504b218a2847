// The controls of one chart box (web/js/run_view.js makes the boxes): log y toggle, reset of
// the zoom, PNG export; the cursor readout (A, B, Δt and Δy of each series); and PNG export of
// any canvas (the top view) through a download.

import { chartColors } from './chart_theme.js';
import { formatNumberShort } from './chart_marks.js';

function button(text, title, onClick, attrs = {}) {
  const node = document.createElement('button');
  node.type = 'button';
  node.className = 'chart-tool';
  node.textContent = text;
  node.title = title;
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  node.addEventListener('click', onClick);
  return node;
}

// A file name from a title: "MPC solve time" -> "mpc-solve-time".
export function fileName(title) {
  return (title || 'chart').toLowerCase().replace(/[^a-z0-9]+/g, '-').replace(/^-|-$/g, '') || 'chart';
}

// Downloads `canvas` as name.png (the browser's download, no server involved).
export function downloadCanvas(canvas, name) {
  canvas.toBlob((blob) => {
    if (!blob) return;
    const url = URL.createObjectURL(blob);
    const link = document.createElement('a');
    link.href = url;
    link.download = `${name}.png`;
    document.body.append(link);
    link.click();
    link.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  }, 'image/png');
}

// The chart as a picture: its title, the series names with their colours, then the plot (the
// axes and their titles are on uPlot's canvas already), on the theme's background.
export function chartImage(chart, title) {
  const plotCanvas = chart.plot.ctx.canvas;
  const dpr = window.devicePixelRatio || 1;
  const head = Math.round(36 * dpr);
  const out = document.createElement('canvas');
  out.width = plotCanvas.width;
  out.height = plotCanvas.height + head;
  const ctx = out.getContext('2d');
  const colors = chartColors();
  ctx.fillStyle = colors.background;
  ctx.fillRect(0, 0, out.width, out.height);
  ctx.fillStyle = colors.text;
  ctx.font = `600 ${12 * dpr}px sans-serif`;
  ctx.fillText(title, 6 * dpr, 14 * dpr);
  ctx.font = `${11 * dpr}px sans-serif`;
  let x = 6 * dpr;
  chart.plot.series.slice(1).forEach((s) => {
    const label = String(s.label);
    ctx.fillStyle = typeof s._stroke === 'string' ? s._stroke : typeof s.stroke === 'function' ? s.stroke(chart.plot, 1) : colors.text;
    ctx.fillRect(x, 24 * dpr, 12 * dpr, 3 * dpr);
    ctx.fillStyle = colors.text;
    ctx.fillText(label, x + 16 * dpr, 30 * dpr);
    x += ctx.measureText(label).width + 30 * dpr;
  });
  ctx.drawImage(plotCanvas, 0, head);
  return out;
}

// The buttons of a chart box: log (a toggle, aria-pressed), reset zoom, PNG.
export function chartToolbar(chart, title) {
  const bar = document.createElement('span');
  bar.className = 'chart-tools';
  const log = button('log', 'logarithmic y scale (values ≤ 0 are not drawn)', () => {
    chart.setLog(!chart.log);
    log.setAttribute('aria-pressed', String(chart.log));
  }, { 'data-tool': 'log', 'aria-pressed': String(chart.log) });
  bar.append(
    log,
    button('reset', 'reset the zoom of t and y (or double-click the plot)', () => chart.resetZoom(), { 'data-tool': 'reset' }),
    button('PNG', 'save this chart as a PNG image', () => downloadCanvas(chartImage(chart, title), fileName(title)), { 'data-tool': 'png' }),
  );
  return bar;
}

// "A 1.20 s · B 3.40 s · Δt 2.20 s · Δx_e [m] −0.012 ..." for cursors a, b (either may be null).
export function cursorReadout(chart, a, b) {
  if (!Number.isFinite(a) && !Number.isFinite(b)) return '';
  const parts = [];
  if (Number.isFinite(a)) parts.push(`A ${a.toFixed(3)} s`);
  if (Number.isFinite(b)) parts.push(`B ${b.toFixed(3)} s`);
  if (!Number.isFinite(a) || !Number.isFinite(b)) return parts.join(' · ');
  parts.push(`Δt ${(b - a).toFixed(3)} s`);
  const va = chart.valuesAt(a), vb = chart.valuesAt(b);
  chart.spec.series.forEach((s, k) => {
    const d = vb[k] !== null && va[k] !== null ? vb[k] - va[k] : null;
    parts.push(`Δ${s.label} ${formatNumberShort(d)}`);
  });
  return parts.join(' · ');
}
