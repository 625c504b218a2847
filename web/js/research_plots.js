// SVG plots of the research loop: parallel coordinates, scatter, bars, a line history and a
// Monte Carlo band. Plain SVG built in the page, so "export SVG" is the element itself.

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

export function scatter(xs, ys, colors, labels, { width = 360, height = 260, xLabel = '', yLabel = '', title = 'Scatter' } = {}) {
  const svg = frame(width, height, title);
  const top = 28, bottom = height - 36, left = 56, right = width - 12;
  const [x0, x1] = extent(xs), [y0, y1] = extent(ys);
  svg.append(svgEl('line', { x1: left, y1: bottom, x2: right, y2: bottom, stroke: '#94a3b8' }));
  svg.append(svgEl('line', { x1: left, y1: top, x2: left, y2: bottom, stroke: '#94a3b8' }));
  svg.append(text((left + right) / 2, height - 8, xLabel, { 'text-anchor': 'middle' }));
  svg.append(text(4, top - 6, yLabel));
  svg.append(text(left, bottom + 12, short(x0), { 'text-anchor': 'middle' }));
  svg.append(text(right, bottom + 12, short(x1), { 'text-anchor': 'end' }));
  svg.append(text(left - 4, bottom, short(y0), { 'text-anchor': 'end' }));
  svg.append(text(left - 4, top + 8, short(y1), { 'text-anchor': 'end' }));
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
  const top = 28, bottom = height - 30, left = 56, right = width - 12;
  const all = series.flatMap((s) => s.values);
  const [y0, y1] = extent(all);
  const n = Math.max(1, ...series.map((s) => s.values.length - 1));
  svg.append(svgEl('line', { x1: left, y1: bottom, x2: right, y2: bottom, stroke: '#94a3b8' }));
  svg.append(svgEl('line', { x1: left, y1: top, x2: left, y2: bottom, stroke: '#94a3b8' }));
  svg.append(text((left + right) / 2, height - 8, xLabel, { 'text-anchor': 'middle' }));
  svg.append(text(4, top - 8, yLabel));
  svg.append(text(left - 4, bottom, short(y0), { 'text-anchor': 'end' }));
  svg.append(text(left - 4, top + 8, short(y1), { 'text-anchor': 'end' }));
  for (const s of series) {
    const points = s.values
      .map((v, i) => (typeof v === 'number' && Number.isFinite(v) ? `${left + (i / n) * (right - left)},${bottom - ((v - y0) / (y1 - y0)) * (bottom - top)}` : null))
      .filter(Boolean);
    svg.append(svgEl('polyline', { points: points.join(' '), fill: 'none', stroke: s.color, 'stroke-width': 1.8 }));
  }
  series.forEach((s, i) => svg.append(text(right - 120, top + 12 * i, s.label, { fill: s.color })));
  return svg;
}

let bandClips = 0; // unique clipPath ids: several band plots may share a page

// bands: the GET /api/compare/bands answer.
export function band(bands, { width = 720, height = 240, title = '' } = {}) {
  const svg = frame(width, height, title || `${bands.channel}: mean and 95 % band over ${bands.n} runs`);
  const top = 28, bottom = height - 30, left = 56, right = width - 12;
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
