// Colours of the compared runs: distinct colours by run (the ten of charts.js's PALETTE, then
// golden-angle hues, so 100 runs never share one), or a sequential colour map (viridis) over a
// chosen parameter or metric, with the colour bar that reads it back (range and unit).

import { PALETTE } from './charts.js';
import { element } from './param_form.js';
import { formatNumber } from './format.js';

// Viridis at 9 stops (matplotlib's, perceptually uniform and readable in grey).
const VIRIDIS = ['#440154', '#472d7b', '#3b528b', '#2c728e', '#21918c', '#28ae80', '#5ec962', '#addc30', '#fde725'];
const MISSING_COLOR = '#9aa3af'; // a run without the value (absent or NaN): grey, said in the legend

function hexToRgb(hex) {
  const n = parseInt(hex.slice(1), 16);
  return [(n >> 16) & 255, (n >> 8) & 255, n & 255];
}

function rgbToHex([r, g, b]) {
  return `#${[r, g, b].map((v) => Math.round(v).toString(16).padStart(2, '0')).join('')}`;
}

function hslToHex(h, s, l) {
  const a = s * Math.min(l, 1 - l);
  const f = (n) => {
    const k = (n + h / 30) % 12;
    return 255 * (l - a * Math.max(-1, Math.min(k - 3, 9 - k, 1)));
  };
  return rgbToHex([f(0), f(8), f(4)]);
}

// n colours, no two equal: the palette up to 10, else hues stepped by the golden angle
// (consecutive runs land far apart on the wheel, and no hue recurs) at three lightnesses (hex,
// so callers may append an alpha).
const GOLDEN_ANGLE = 137.50776405003785;
const LIGHTNESS = [0.42, 0.3, 0.56];
export function distinctColors(n) {
  if (n <= PALETTE.length) return PALETTE.slice(0, n);
  const seen = new Set();
  const out = [];
  for (let i = 0; i < n; i++) {
    // Rounding to 8 bits could in principle merge two colours of a very large n: nudge a repeat.
    let color = hslToHex((i * GOLDEN_ANGLE) % 360, 0.72, LIGHTNESS[i % 3]);
    for (let k = 1; seen.has(color); k++) color = hslToHex((i * GOLDEN_ANGLE + k * 0.37) % 360, 0.72, LIGHTNESS[i % 3]);
    seen.add(color);
    out.push(color);
  }
  return out;
}

// Viridis at u in [0, 1].
export function sequentialColor(u) {
  const x = Math.min(1, Math.max(0, u)) * (VIRIDIS.length - 1);
  const i = Math.min(VIRIDIS.length - 2, Math.floor(x));
  const a = hexToRgb(VIRIDIS[i]), b = hexToRgb(VIRIDIS[i + 1]);
  const f = x - i;
  return rgbToHex(a.map((v, k) => v + (b[k] - v) * f));
}

// Colours for `values` (one number or null per run) on the map over their finite range; a log
// scale when asked and every value is positive. Returns {colors, min, max, log, missing}.
export function mapColors(values, { log = false } = {}) {
  const finite = values.filter((v) => Number.isFinite(v));
  const useLog = log && finite.length > 0 && finite.every((v) => v > 0);
  const f = (v) => (useLog ? Math.log10(v) : v);
  let min = Infinity, max = -Infinity;
  for (const v of finite) {
    min = Math.min(min, v);
    max = Math.max(max, v);
  }
  const span = finite.length ? f(max) - f(min) : 0;
  const colors = values.map((v) => (Number.isFinite(v) ? sequentialColor(span > 0 ? (f(v) - f(min)) / span : 0.5) : MISSING_COLOR));
  return { colors, min, max, log: useLog, missing: values.length - finite.length };
}

// The colour bar of a map: the gradient, its ends and middle with the unit, and how many runs
// have no value. `scale` is what mapColors returned.
export function colorBar(label, unit, scale) {
  const gradient = `linear-gradient(to right, ${VIRIDIS.join(', ')})`;
  const withUnit = (v) => `${formatNumber(v, 4)}${unit ? ` ${unit}` : ''}`;
  const middle = scale.log ? Math.sqrt(scale.min * scale.max) : (scale.min + scale.max) / 2;
  const ends = Number.isFinite(scale.min)
    ? [withUnit(scale.min), withUnit(middle), withUnit(scale.max)]
    : ['no value', '', ''];
  return element('div', { class: 'compare-colorbar', id: 'compare-colorbar', 'data-min': String(scale.min), 'data-max': String(scale.max), 'data-unit': unit || '' }, [
    element('div', { class: 'compare-colorbar-title', text: `${label}${unit ? ` [${unit}]` : ''}${scale.log ? ' (log scale)' : ''}` }),
    element('div', { class: 'compare-colorbar-ramp', style: `background:${gradient}` }),
    element('div', { class: 'compare-colorbar-ticks' }, ends.map((text) => element('span', { text }))),
    scale.missing ? element('div', { class: 'muted small', text: `${scale.missing} run${scale.missing === 1 ? '' : 's'} without a value: grey` }) : null,
  ]);
}

// A colour made faint (for the runs behind a highlighted one): the hex with an alpha byte.
export function faint(color, alpha = 0.16) {
  return /^#[0-9a-f]{6}$/i.test(color) ? `${color}${Math.round(alpha * 255).toString(16).padStart(2, '0')}` : color;
}
