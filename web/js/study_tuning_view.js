// A tuning's results in the Sweeps & tuning tab, from GET /api/tunings/{id} alone: the trials
// table (gains, objective, best so far, status; sortable), the objective and best-so-far history,
// one slice plot per gain (objective against that gain over all trials), a contour map of the
// objective over two gains the user picks, and the importance of each gain as
// |Spearman rank correlation| between the gain and the objective (study_stats.js). Trials that
// did not finish score the tuning's penalty (1e9 by default): they stay in the table but are
// left out of the plots and the importance, which they would flatten.

import { element } from './param_form.js';
import { formatNumber } from './format.js';
import { lines, scatter, contour, hbars, downloadSvg } from './research_plots.js';
import { sortableTable } from './study_table.js';
import { importance, metricUnit, axisTitle, isNumber } from './study_stats.js';
import { shortPointer } from './study_results.js';

// The objective's unit: a single term's metric unit times its weight's (a bare 1 or −1 keeps it).
// Several terms: "objective rms + 0.001·effort [m + input²·s]" (each term in its own unit);
// short: "objective [m + input²·s]" for an axis, where the whole formula would not fit.
export function objectiveLabel(spec, short = false) {
  const terms = (spec && spec.objective && spec.objective.terms) || [];
  if (!terms.length) return axisTitle('objective', '');
  const name = terms.map((t) => `${(t.weight ?? 1) === 1 ? '' : `${formatNumber(t.weight)}·`}${shortPointer(t.metric)}`).join(' + ');
  const units = terms.map((t) => metricUnit(t.metric) || '1');
  const unit = units.every((u) => u === units[0]) ? units[0] : units.join(' + ');
  return axisTitle(short && terms.length > 1 ? 'objective' : `objective ${name}`, unit);
}

// The running minimum of the finished trials' objectives (null before the first).
function bestSoFar(trials) {
  let best = null;
  return trials.map((t) => {
    if (t.status === 'finished' && isNumber(t.objective) && (best === null || t.objective < best)) best = t.objective;
    return best;
  });
}

export class TuningView {
  constructor(root, { units = () => ({}) } = {}) {
    this.root = root;
    this.unitsOf = units;
    this.pair = null;
  }

  clear() {
    this.root.replaceChildren();
    delete this.root.dataset.state;
  }

  show(tuning) {
    this.tuning = tuning;
    const pointers = ((tuning.spec && tuning.spec.gains) || []).map((g) => g.pointer);
    const trials = tuning.trials || [];
    const label = (p) => {
      const u = this.unitsOf(p) || '';
      return `${shortPointer(p)}${u ? ` [${u}]` : ''}`;
    };
    const bestIndex = tuning.best ? tuning.best.index : null;
    const columns = [
      { key: 'index', label: 'trial', value: (t) => t.index },
      ...pointers.map((p) => ({ key: `g:${p}`, label: label(p), title: p, value: (t) => Number(t.gains[p]), format: (t) => formatNumber(Number(t.gains[p])) })),
      { key: 'objective', label: 'objective', title: objectiveLabel(tuning.spec), value: (t) => t.objective, format: (t) => formatNumber(t.objective) },
      { key: 'best', label: 'best so far', value: (t) => t.best_so_far, format: (t) => formatNumber(t.best_so_far) },
      { key: 'status', label: 'status', value: (t) => t.status, format: (t) => element('span', { class: `badge status-${t.status}`, text: t.status }) },
      { key: 'runs', label: 'runs', value: (t) => (t.run_ids || []).length, format: (t) => element('span', {}, (t.run_ids || []).slice(0, 4).map((id) => element('a', { href: `#run=${id}`, text: `#${id} ` }))) },
    ];
    const table = sortableTable(columns, trials, { id: 'tuning-trials-table', pageSize: 100, rowAttributes: (t) => ({ 'data-trial': t.index, class: t.index === bestIndex ? 'best-row' : '' }) });

    const scored = trials.filter((t) => t.status === 'finished' && isNumber(t.objective));
    const yLabel = objectiveLabel(tuning.spec, true);
    const history = lines(
      [
        { values: trials.map((t) => (t.status === 'finished' && isNumber(t.objective) ? t.objective : null)), color: '#94a3b8', label: 'objective' },
        // Over finished trials only: a penalised first trial (1e9) would flatten the whole line.
        { values: bestSoFar(trials), color: '#1d4ed8', label: 'best so far' },
      ],
      { title: `tuning #${tuning.id}: objective per trial`, xLabel: 'trial [index]', yLabel, width: 520, height: 240 },
    );
    history.id = 'tuning-history-plot';

    const slices = element('div', { class: 'study-plots', id: 'tuning-slices' });
    for (const p of pointers) {
      const xs = scored.map((t) => Number(t.gains[p]));
      const colors = scored.map((t) => (t.index === bestIndex ? '#dc2626' : '#1d4ed8'));
      const svg = scatter(xs, scored.map((t) => t.objective), colors, scored.map((t) => `trial ${t.index}`), { title: `slice: objective vs ${shortPointer(p)} (best in red)`, xLabel: axisTitle(shortPointer(p), this.unitsOf(p)), yLabel, width: 340, height: 240 });
      svg.dataset.pointer = p;
      slices.append(svg);
    }

    const contourBox = element('div', { class: 'study-plot', id: 'tuning-contour' });
    if (pointers.length >= 2) {
      if (!this.pair || !this.pair.every((p) => pointers.includes(p)) || this.pair[0] === this.pair[1]) this.pair = [pointers[0], pointers[1]];
      const pick = (i) => {
        const s = element('select', { id: `tuning-contour-${i ? 'y' : 'x'}`, 'aria-label': i ? 'contour y' : 'contour x' }, pointers.map((p) => element('option', { value: p, text: p })));
        s.value = this.pair[i];
        s.addEventListener('change', () => {
          this.pair[i] = s.value;
          this.show(this.tuning);
        });
        return s;
      };
      const [px, py] = this.pair;
      const bounds = (p) => {
        const g = tuning.spec.gains.find((x) => x.pointer === p);
        return g && isNumber(g.min) && isNumber(g.max) && g.max > g.min ? [g.min, g.max] : null;
      };
      const svg = contour(scored.map((t) => ({ x: Number(t.gains[px]), y: Number(t.gains[py]), z: t.objective })), {
        title: `objective over ${shortPointer(px)} × ${shortPointer(py)} (inverse-distance interpolation)`,
        xLabel: axisTitle(shortPointer(px), this.unitsOf(px)),
        yLabel: axisTitle(shortPointer(py), this.unitsOf(py)),
        zLabel: yLabel,
        xRange: bounds(px),
        yRange: bounds(py),
        width: 480,
        height: 340,
      });
      contourBox.append(element('div', { class: 'study-form-row' }, [element('span', { class: 'muted small', text: 'contour of' }), pick(0), element('span', { class: 'muted small', text: '×' }), pick(1)]), svg);
    } else {
      contourBox.append(element('p', { class: 'muted small', text: 'A contour needs two gains; this tuning has one.' }));
    }

    const ranked = importance(trials, pointers);
    const importancePlot = hbars(ranked.map((r) => ({ label: shortPointer(r.pointer), pointer: r.pointer, value: r.importance })), {
      title: `gain importance: |Spearman ρ(gain, objective)| over ${scored.length} finished trials`,
      xLabel: '|ρ| [1] (0: no monotone effect, 1: fully monotone)',
      width: 520,
    });
    importancePlot.id = 'tuning-importance-plot';

    const left = trials.length - scored.length;
    const save = element('button', { type: 'button', class: 'small-button', text: 'SVG of the history' });
    save.addEventListener('click', () => downloadSvg(history, `wmrlab-tuning-${tuning.id}-history.svg`));
    this.root.replaceChildren(
      element('h4', { text: `Trials of tuning #${tuning.id} (${trials.length})` }),
      table,
      element('p', { class: 'muted small', id: 'tuning-objective-note', text: `${objectiveLabel(tuning.spec)}, minimised. Plots over the ${scored.length} finished trials${left ? ` (${left} not finished, scored with the penalty, left out)` : ''}.` }),
      element('div', { class: 'study-plots' }, [history, importancePlot]),
      element('div', { class: 'study-form-row' }, [save]),
      element('h4', { text: 'Slices: the objective against each gain' }),
      slices,
      contourBox,
    );
    this.root.dataset.state = 'ready';
    this.root.dataset.tuning = String(tuning.id);
    this.root.dataset.trials = String(trials.length);
    this.root.dataset.importance = JSON.stringify(Object.fromEntries(ranked.map((r) => [r.pointer, Number.isFinite(r.importance) ? +r.importance.toFixed(4) : null])));
  }
}
