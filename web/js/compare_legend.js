// The compare view's legend as a list, readable at 100 runs: one row per run (swatch and
// label), a search box that narrows the list, a click that highlights the run in every plot
// (again to release), a hover that shows the run's name and its parameter and metric values,
// and the "colour by" choice (distinct colours by run, or a parameter or metric on a
// sequential map, read back by its colour bar).

import { element } from './param_form.js';
import { formatNumber } from './format.js';
import { colorBar } from './compare_colors.js';
import { columnValueText } from './compare_model.js';

export const COLOR_BY_RUN = 'run';

export class CompareLegend {
  // box: the legend's container; onHighlight(id | null), onColorBy(key: COLOR_BY_RUN | pointer).
  constructor(box, { onHighlight = () => {}, onColorBy = () => {} } = {}) {
    this.box = box;
    this.onHighlight = onHighlight;
    this.onColorBy = onColorBy;
    this.highlighted = null;
  }

  // model: compare_model.js's; colors: Map id → colour; colorBy: the chosen key; scale: the
  // map's range when colouring by a value (mapColors' answer), else null.
  show(model, colors, colorBy, scale) {
    this.model = model;
    const select = element('select', { id: 'compare-color-by', 'aria-label': 'colour the runs by' });
    select.append(element('option', { value: COLOR_BY_RUN, text: 'run (distinct colours)' }));
    for (const column of model.columns.filter((c) => c.numeric)) {
      const option = element('option', { value: column.pointer, text: `${column.kind === 'metric' ? 'metric' : 'parameter'}: ${column.label}${column.unit ? ` [${column.unit}]` : ''}` });
      option.selected = column.pointer === colorBy;
      select.append(option);
    }
    select.addEventListener('change', () => this.onColorBy(select.value));
    const column = model.columns.find((c) => c.pointer === colorBy);
    const bar = column && scale ? colorBar(column.label, column.unit, scale) : null;

    const search = element('input', { type: 'search', id: 'compare-legend-search', placeholder: 'find a run (id, name, value)', 'aria-label': 'find a run in the legend' });
    this.count = element('span', { class: 'muted small', id: 'compare-legend-count' });
    this.list = element('ul', { class: 'compare-run-list', id: 'compare-run-list' });
    for (const run of model.runs) {
      const title = [run.label, run.detail.name ? `name: ${run.detail.name}` : null, `${run.detail.controller || ''} · ${run.detail.status}`,
        ...model.columns.map((c) => `${c.label}: ${columnValueText(c, run.id, (v) => formatNumber(v, 4))}`)].filter(Boolean).join('\n');
      // Coloured by a value: the value beside the label, so the map reads both ways.
      const item = element('li', { class: 'compare-run', 'data-run': String(run.id), tabindex: '0', title }, [
        element('span', { class: 'swatch', style: `background:${colors.get(run.id)}` }),
        element('span', { class: 'compare-run-label', text: run.label }),
        column ? element('span', { class: 'compare-run-value muted', text: columnValueText(column, run.id, (v) => formatNumber(v, 3)) }) : null,
      ]);
      item.dataset.search = title.toLowerCase();
      const toggle = () => this.onHighlight(this.highlighted === run.id ? null : run.id);
      item.addEventListener('click', toggle);
      item.addEventListener('keydown', (event) => {
        if (event.key === 'Enter' || event.key === ' ') {
          event.preventDefault();
          toggle();
        }
      });
      this.list.append(item);
    }
    search.addEventListener('input', () => this.filter(search.value));
    this.box.replaceChildren(...[
      element('label', { class: 'compare-color-by' }, [document.createTextNode('colour by '), select]),
      bar,
      element('div', { class: 'compare-legend-search' }, [search, this.count]),
      this.list,
    ].filter(Boolean));
    this.box.dataset.colorBy = colorBy;
    this.filter('');
    this.setHighlight(this.highlighted);
  }

  // Keeps the rows whose label, name or values contain every word typed.
  filter(text) {
    const words = text.toLowerCase().split(/\s+/).filter(Boolean);
    let shown = 0;
    for (const item of this.list.children) {
      const match = words.every((w) => item.dataset.search.includes(w));
      item.hidden = !match;
      if (match) shown++;
    }
    const total = this.list.children.length;
    this.count.textContent = shown === total ? `${total} runs` : `${shown} of ${total} runs`;
    this.box.dataset.shown = String(shown);
  }

  setHighlight(id) {
    this.highlighted = id;
    this.box.dataset.highlighted = id === null ? '' : String(id);
    if (!this.list) return;
    for (const item of this.list.children) item.classList.toggle('highlighted', Number(item.dataset.run) === id);
  }
}
