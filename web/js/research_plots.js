// SVG plots of the research loop: parallel coordinates, scatter, bars, a line history, a
// Monte Carlo band, and for the Sweeps & tuning tab means with error bars and a contour map.
// Plain SVG built in the page, so "export SVG" is the element itself. The title sits on the
// first line, the y axis title is written vertically beside the axis, so neither overprints
// the other or the tick labels.

const NS = 'http://www.w3.org/2000/svg';

function svgEl(name, attributes = {}, children = []) {
  const node = document.createElementNS(NS, name);
  for (const [key, value] of Object.entries(attributes)) node.setAttribute(key, String(value));
  for (const child of children) node.append(child);
  return node;
}

function text(x, y, content, attributes = {}) {
  const node = svgEl('text', { x, y, 'font-size': 10, 'font-family': 'sans-serif', fill: '#334155', ...attributes });
  node.textContent = content;
  return node;
}

function extent(values) {
  const finite = values.filter((v) => typeof v === 'number' && Number.isFinite(v));
  if (!finite.length) return [0, 1];
  let lo = Math.min(...finite), hi = Math.max(...finite);
  if (lo === hi) {
    lo -= Math.abs(lo) * 0.05 || 0.5;
    hi += Math.abs(hi) * 0.05 || 0.5;
  }
  return [lo, hi];
}

function short(value) {
  if (typeof value !== 'number' || !Number.isFinite(value)) return '—';
  return Math.abs(value) >= 1e4 || (Math.abs(value) < 1e-3 && value !== 0) ? value.toExponential(2) : String(+value.toPrecision(3));
}

// The y axis title, vertical, left of the tick labels; a long one gets a smaller font so that
// it stays within the axis (≈ 0.58 em per character of the sans-serif font).
function yTitle(label, top, bottom) {
  const y = (top + bottom) / 2;
  const size = Math.max(6, Math.min(10, (bottom - top) / (0.58 * Math.max(1, String(label).length))));
  return text(12, y, label, { 'text-anchor': 'middle', transform: `rotate(-90 12 ${y})`, class: 'axis-title y-title', 'font-size': +size.toFixed(1) });
}

function frame(width, height, title) {
  const svg = svgEl('svg', { xmlns: NS, width, height, viewBox: `0 0 ${width} ${height}`, class: 'research-plot' });
  svg.append(svgEl('rect', { x: 0, y: 0, width, height, fill: '#fff' }));
  if (title) svg.append(text(8, 14, title, { 'font-size': 12, 'font-weight': 'bold' }));
  return svg;
}

// axes: [{label, values: [per run]}]; colors: per run.
export function parallelCoordinates(axes, colors, { width = 720, height = 260, title = 'Parallel coordinates' } = {}) {
  const svg = frame(width, height, title);
  const top = 36, bottom = height - 30, left = 40, right = width - 40;
  const step = axes.length > 1 ? (right - left) / (axes.length - 1) : 0;
  const scales = axes.map((axis) => extent(axis.values));
  axes.forEach((axis, i) => {
    const x = left + i * step;
    svg.append(svgEl('line', { x1: x, y1: top, x2: x, y2: bottom, stroke: '#94a3b8' }));
    svg.append(text(x, bottom + 14, axis.label, { 'text-anchor': 'middle' }));
    svg.append(text(x + 3, top - 4, short(scales[i][1])));
    svg.append(text(x + 3, bottom - 2, short(scales[i][0])));
  });
  const runs = axes.length ? axes[0].values.length : 0;
  for (let r = 0; r < runs; r++) {
    const points = [];
    axes.forEach((axis, i) => {
      const v = axis.values[r];
      if (typeof v !== 'number' || !Number.isFinite(v)) return;
      const [lo, hi] = scales[i];
      points.push(`${left + i * step},${bottom - ((v - lo) / (hi - lo)) * (bottom - top)}`);
    });
    if (points.length > 1)
      svg.append(svgEl('polyline', { points: points.join(' '), fill: 'none', stroke: colors[r % colors.length], 'stroke-width': 1.5, opacity: 0.8, 'data-run': r }));
  }
  return svg;
}

// Linear or log position of v in [lo, hi] as a fraction (log needs lo > 0).
function fraction(v, lo, hi, log) {
  if (log) return (Math.log(v) - Math.log(lo)) / (Math.log(hi) - Math.log(lo));
  return (v - lo) / (hi - lo);
}

function axesBox(svg, { left, right, top, bottom, x0, x1, y0, y1, xLabel, yLabel, height }) {
  svg.append(svgEl('line', { x1: left, y1: bottom, x2: right, y2: bottom, stroke: '#94a3b8' }));
  svg.append(svgEl('line', { x1: left, y1: top, x2: left, y2: bottom, stroke: '#94a3b8' }));
  svg.append(text((left + right) / 2, height - 6, xLabel, { 'text-anchor': 'middle', class: 'axis-title x-title' }));
  svg.append(yTitle(yLabel, top, bottom));
  svg.append(text(left, bottom + 12, short(x0), { 'text-anchor': 'middle' }));
  svg.append(text(right, bottom + 12, short(x1), { 'text-anchor': 'end' }));
  svg.append(text(left - 4, bottom, short(y0), { 'text-anchor': 'end' }));
  svg.append(text(left - 4, top + 8, short(y1), { 'text-anchor': 'end' }));
}

export function scatter(xs, ys, colors, labels, { width = 360, height = 260, xLabel = '', yLabel = '', title = 'Scatter' } = {}) {
  const svg = frame(width, height, title);
  const top = 28, bottom = height - 36, left = 64, right = width - 12;
  const [x0, x1] = extent(xs), [y0, y1] = extent(ys);
  axesBox(svg, { left, right, top, bottom, x0, x1, y0, y1, xLabel, yLabel, height });
  xs.forEach((x, i) => {
    const y = ys[i];
    if (typeof x !== 'number' || typeof y !== 'number') return;
    const dot = svgEl('circle', {
      cx: left + ((x - x0) / (x1 - x0)) * (right - left),
      cy: bottom - ((y - y0) / (y1 - y0)) * (bottom - top),
      r: 4, fill: colors[i % colors.length], 'data-run': i,
    });
    dot.append(svgEl('title', {}, [document.createTextNode(`${labels[i]}: ${short(x)}, ${short(y)}`)]));
    svg.append(dot);
  });
  return svg;
}

export function bars(values, colors, labels, { width = 360, height = 260, title = 'Bars', best = null } = {}) {
  const svg = frame(width, height, title);
  const top = 28, bottom = height - 40, left = 56, right = width - 12;
  const finite = values.filter((v) => typeof v === 'number' && Number.isFinite(v));
  const hi = finite.length ? Math.max(0, ...finite) : 1, lo = finite.length ? Math.min(0, ...finite) : 0;
  const span = hi - lo || 1;
  const zero = bottom - ((0 - lo) / span) * (bottom - top);
  const width1 = (right - left) / Math.max(1, values.length);
  svg.append(svgEl('line', { x1: left, y1: zero, x2: right, y2: zero, stroke: '#94a3b8' }));
  svg.append(text(left - 4, top + 8, short(hi), { 'text-anchor': 'end' }));
  values.forEach((v, i) => {
    if (typeof v !== 'number' || !Number.isFinite(v)) return;
    const y = bottom - ((v - lo) / span) * (bottom - top);
    const bar = svgEl('rect', {
      x: left + i * width1 + width1 * 0.1, y: Math.min(y, zero), width: width1 * 0.8, height: Math.abs(zero - y) || 1,
      fill: colors[i % colors.length], stroke: i === best ? '#111827' : 'none', 'stroke-width': 2, 'data-run': i,
    });
    bar.append(svgEl('title', {}, [document.createTextNode(`${labels[i]}: ${short(v)}`)]));
    svg.append(bar);
    if (values.length <= 24) svg.append(text(left + (i + 0.5) * width1, bottom + 12, labels[i], { 'text-anchor': 'middle', 'font-size': 9 }));
  });
  return svg;
}

// series: [{values: [...], color, label}] drawn against their index (a tuning's history).
export function lines(series, { width = 420, height = 200, title = '', xLabel = 'trial', yLabel = '' } = {}) {
  const svg = frame(width, height, title);
  const top = 28, bottom = height - 34, left = 64, right = width - 12;
  const all = series.flatMap((s) => s.values);
  const [y0, y1] = extent(all);
  const n = Math.max(1, ...series.map((s) => s.values.length - 1));
  svg.append(svgEl('line', { x1: left, y1: bottom, x2: right, y2: bottom, stroke: '#94a3b8' }));
  svg.append(svgEl('line', { x1: left, y1: top, x2: left, y2: bottom, stroke: '#94a3b8' }));
  svg.append(text((left + right) / 2, height - 6, xLabel, { 'text-anchor': 'middle', class: 'axis-title x-title' }));
  svg.append(yTitle(yLabel, top, bottom));
  svg.append(text(left - 4, bottom, short(y0), { 'text-anchor': 'end' }));
  svg.append(text(left - 4, top + 8, short(y1), { 'text-anchor': 'end' }));
  svg.append(text(left, bottom + 12, '0', { 'text-anchor': 'middle' }));
  svg.append(text(right, bottom + 12, String(n), { 'text-anchor': 'end' }));
  for (const s of series) {
    const points = s.values
      .map((v, i) => (typeof v === 'number' && Number.isFinite(v) ? `${left + (i / n) * (right - left)},${bottom - ((v - y0) / (y1 - y0)) * (bottom - top)}` : null))
      .filter(Boolean);
    svg.append(svgEl('polyline', { points: points.join(' '), fill: 'none', stroke: s.color, 'stroke-width': 1.8, 'data-series': s.label }));
  }
  series.forEach((s, i) => svg.append(text(right - 120, top + 10 + 12 * i, s.label, { fill: s.color })));
  return svg;
}

// Means with 95 % CI error bars against a swept parameter. series: [{label, color, points:
// [{x, mean, lower, upper, n}], connect}]; a point with one seed (no interval) is drawn without
// a bar; `connect: false` (scattered samples) draws no line through the means.
export function errorBars(series, { width = 560, height = 280, title = '', xLabel = '', yLabel = '', logX = false } = {}) {
  const svg = frame(width, height, title);
  const top = 28, bottom = height - 36, left = 64, right = width - (series.length > 1 ? 150 : 16);
  const points = series.flatMap((s) => s.points);
  const xs = points.map((p) => p.x).filter((x) => typeof x === 'number' && Number.isFinite(x) && (!logX || x > 0));
  const [x0, x1] = extent(xs);
  // 5 % headroom, so that no error bar ends on the frame.
  const [lowY, highY] = extent(points.flatMap((p) => [p.mean, p.lower, p.upper]));
  const y0 = lowY - 0.05 * (highY - lowY), y1 = highY + 0.05 * (highY - lowY);
  const useLog = logX && x0 > 0;
  const X = (v) => left + fraction(v, x0, x1, useLog) * (right - left);
  const Y = (v) => bottom - ((v - y0) / (y1 - y0)) * (bottom - top);
  axesBox(svg, { left, right, top, bottom, x0, x1, y0, y1, xLabel: useLog ? `${xLabel} (log scale)` : xLabel, yLabel, height });
  series.forEach((s, si) => {
    const drawn = s.points.filter((p) => Number.isFinite(p.x) && Number.isFinite(p.mean) && (!useLog || p.x > 0)).sort((a, b) => a.x - b.x);
    if (s.connect !== false) svg.append(svgEl('polyline', { points: drawn.map((p) => `${X(p.x)},${Y(p.mean)}`).join(' '), fill: 'none', stroke: s.color, 'stroke-width': 1.2, opacity: 0.7 }));
    for (const p of drawn) {
      const x = X(p.x);
      if (Number.isFinite(p.lower) && Number.isFinite(p.upper)) {
        svg.append(svgEl('line', { x1: x, y1: Y(p.lower), x2: x, y2: Y(p.upper), stroke: s.color, 'stroke-width': 1.5, class: 'error-bar' }));
        for (const v of [p.lower, p.upper]) svg.append(svgEl('line', { x1: x - 4, y1: Y(v), x2: x + 4, y2: Y(v), stroke: s.color, 'stroke-width': 1.5 }));
      }
      const dot = svgEl('circle', { cx: x, cy: Y(p.mean), r: 3.5, fill: s.color, class: 'mean-point', 'data-series': si });
      dot.append(svgEl('title', {}, [document.createTextNode(`${s.label ? `${s.label}: ` : ''}x = ${short(p.x)}, mean ${short(p.mean)}${Number.isFinite(p.half) ? ` ± ${short(p.half)}` : ''} (n = ${p.n})`)]));
      svg.append(dot);
    }
    if (series.length > 1) svg.append(text(right + 8, top + 10 + 12 * si, s.label, { fill: s.color }));
  });
  return svg;
}

// A colour from low (dark blue) to high (yellow), t in [0, 1].
const STOPS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
export function colorScale(t) {
  const u = Math.min(1, Math.max(0, Number.isFinite(t) ? t : 0)) * (STOPS.length - 1);
  const i = Math.min(STOPS.length - 2, Math.floor(u)), f = u - i;
  const c = STOPS[i].map((a, k) => Math.round(a + (STOPS[i + 1][k] - a) * f));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

// A filled map of z over two parameters from scattered points [{x, y, z}]: each cell of a
// cells x cells grid is the inverse-distance-weighted (power 2) mean of the points, in the
// axes' normalised coordinates; the points themselves are drawn on top. A colour bar says
// what the colours mean.
export function contour(points, { width = 420, height = 320, title = '', xLabel = '', yLabel = '', zLabel = '', cells = 24, xRange = null, yRange = null } = {}) {
  const svg = frame(width, height, title);
  const top = 28, bottom = height - 36, left = 64, right = width - 78;
  const finite = points.filter((p) => [p.x, p.y, p.z].every((v) => typeof v === 'number' && Number.isFinite(v)));
  const [x0, x1] = xRange || extent(finite.map((p) => p.x));
  const [y0, y1] = yRange || extent(finite.map((p) => p.y));
  const [z0, z1] = extent(finite.map((p) => p.z));
  const cw = (right - left) / cells, ch = (bottom - top) / cells;
  if (finite.length) {
    for (let i = 0; i < cells; i++)
      for (let j = 0; j < cells; j++) {
        const u = (i + 0.5) / cells, v = (j + 0.5) / cells;
        let wsum = 0, zsum = 0, exact = null;
        for (const p of finite) {
          const d2 = (fraction(p.x, x0, x1) - u) ** 2 + (fraction(p.y, y0, y1) - v) ** 2;
          if (d2 < 1e-12) exact = p.z;
          const w = 1 / Math.max(d2, 1e-12);
          wsum += w;
          zsum += w * p.z;
        }
        const z = exact ?? zsum / wsum;
        svg.append(svgEl('rect', { x: left + i * cw, y: bottom - (j + 1) * ch, width: cw + 0.5, height: ch + 0.5, fill: colorScale((z - z0) / (z1 - z0)), class: 'contour-cell' }));
      }
  }
  for (const p of finite) {
    const dot = svgEl('circle', { cx: left + fraction(p.x, x0, x1) * (right - left), cy: bottom - fraction(p.y, y0, y1) * (bottom - top), r: 3, fill: '#fff', stroke: '#111827', class: 'contour-point' });
    dot.append(svgEl('title', {}, [document.createTextNode(`${short(p.x)}, ${short(p.y)}: ${short(p.z)}`)]));
    svg.append(dot);
  }
  axesBox(svg, { left, right, top, bottom, x0, x1, y0, y1, xLabel, yLabel, height });
  // The colour bar: z0 at the bottom, z1 at the top.
  const barX = right + 14;
  for (let k = 0; k < 20; k++)
    svg.append(svgEl('rect', { x: barX, y: bottom - ((k + 1) * (bottom - top)) / 20, width: 10, height: (bottom - top) / 20 + 0.5, fill: colorScale((k + 0.5) / 20) }));
  svg.append(text(barX + 12, top + 8, short(z1)));
  svg.append(text(barX + 12, bottom, short(z0)));
  const y = (top + bottom) / 2, x = width - 6;
  svg.append(text(x, y, zLabel, { 'text-anchor': 'middle', transform: `rotate(-90 ${x} ${y})`, class: 'axis-title z-title' }));
  return svg;
}

// Horizontal bars of values in [0, 1] with their labels (a parameter importance).
export function hbars(rows, { width = 420, title = '', xLabel = '' } = {}) {
  const height = 48 + 22 * rows.length;
  const svg = frame(width, height, title);
  const left = 150, right = width - 40, top = 28;
  rows.forEach((row, i) => {
    const y = top + 22 * i;
    const v = Number.isFinite(row.value) ? Math.min(1, Math.max(0, row.value)) : 0;
    svg.append(text(left - 6, y + 12, row.label, { 'text-anchor': 'end' }));
    const bar = svgEl('rect', { x: left, y: y + 2, width: Math.max(1, v * (right - left)), height: 14, fill: '#1d4ed8', class: 'importance-bar', 'data-field': row.pointer || '' });
    bar.append(svgEl('title', {}, [document.createTextNode(`${row.label}: ${Number.isFinite(row.value) ? row.value.toFixed(3) : 'n/a'}`)]));
    svg.append(bar);
    svg.append(text(left + v * (right - left) + 4, y + 12, Number.isFinite(row.value) ? row.value.toFixed(2) : 'n/a'));
  });
  const bottom = top + 22 * rows.length;
  svg.append(svgEl('line', { x1: left, y1: bottom, x2: right, y2: bottom, stroke: '#94a3b8' }));
  svg.append(text(left, bottom + 12, '0', { 'text-anchor': 'middle' }));
  svg.append(text(right, bottom + 12, '1', { 'text-anchor': 'middle' }));
  svg.append(text((left + right) / 2, height - 4, xLabel, { 'text-anchor': 'middle', class: 'axis-title x-title' }));
  return svg;
}

let bandClips = 0; // unique clipPath ids: several band plots may share a page

// bands: the GET /api/compare/bands answer.
export function band(bands, { width = 720, height = 240, title = '', yLabel = '' } = {}) {
  const svg = frame(width, height, title || `${bands.channel}: mean and 95 % band over ${bands.n} runs`);
  const top = 28, bottom = height - 30, left = 64, right = width - 12;
  svg.append(yTitle(yLabel || bands.channel, top, bottom));
  svg.append(text((left + right) / 2, height - 4, 't [s]', { 'text-anchor': 'middle', class: 'axis-title x-title' }));
  const t = bands.t;
  const [y0, y1] = extent([...bands.min, ...bands.max]);
  const [t0, t1] = extent(t);
  const X = (v) => left + ((v - t0) / (t1 - t0)) * (right - left);
  const Y = (v) => bottom - ((v - y0) / (y1 - y0)) * (bottom - top);
  const polygon = (upper, lower) => {
    const up = t.map((v, i) => (upper[i] == null ? null : `${X(v)},${Y(upper[i])}`)).filter(Boolean);
    const down = t.map((v, i) => (lower[i] == null ? null : `${X(v)},${Y(lower[i])}`)).filter(Boolean).reverse();
    return [...up, ...down].join(' ');
  };
  // The 95 % band of the mean is wider than min..max when few runs differ (t(0.975, 1) = 12.7):
  // everything is clipped to the plot's box (the axis scales to min..max).
  const clipId = `band-clip-${(bandClips += 1)}`;
  svg.append(svgEl('clipPath', { id: clipId }, [svgEl('rect', { x: left, y: top, width: right - left, height: bottom - top })]));
  const clip = svgEl('g', { 'clip-path': `url(#${clipId})`, class: 'band-plot-area' });
  clip.append(svgEl('polygon', { points: polygon(bands.max, bands.min), fill: '#cbd5e1', opacity: 0.5, class: 'band-range' }));
  clip.append(svgEl('polygon', { points: polygon(bands.upper, bands.lower), fill: '#60a5fa', opacity: 0.5, class: 'band-ci' }));
  clip.append(svgEl('polyline', { points: t.map((v, i) => (bands.mean[i] == null ? null : `${X(v)},${Y(bands.mean[i])}`)).filter(Boolean).join(' '), fill: 'none', stroke: '#1d4ed8', 'stroke-width': 1.5 }));
  svg.append(clip);
  svg.append(svgEl('line', { x1: left, y1: bottom, x2: right, y2: bottom, stroke: '#94a3b8' }));
  svg.append(text(left - 4, bottom, short(y0), { 'text-anchor': 'end' }));
  svg.append(text(left - 4, top + 8, short(y1), { 'text-anchor': 'end' }));
  svg.append(text(right, bottom + 14, `t = ${short(t1)} s`, { 'text-anchor': 'end' }));
  return svg;
}

export function downloadBlob(content, type, filename) {
  const url = URL.createObjectURL(new Blob([content], { type }));
  const link = document.createElement('a');
  link.href = url;
  link.download = filename;
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

export function downloadSvg(svg, filename) {
  downloadBlob(new XMLSerializer().serializeToString(svg), 'image/svg+xml', filename);
}
