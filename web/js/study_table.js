// A sortable, paged table for the Sweeps & tuning tab (batch members, seed groups, tuning
// trials): a click on a column header sorts by it (again: the other way); non-numbers sort
// last whichever the direction, so NaN and absent metrics never hide the best rows.

import { element } from './param_form.js';

// columns: [{key, label, title?, value(row) -> sortable, format?(row) -> text|Node}].
export function sortableTable(columns, rows, { id, pageSize = 100, sortKey = null, descending = false, rowAttributes = () => ({}) } = {}) {
  const wrap = element('div', { class: 'study-table-wrap', id });
  const state = { key: sortKey, descending, page: 0 };
  const table = element('table', { class: 'study-table mono small' });
  const pager = element('div', { class: 'study-pager small muted' });
  wrap.append(table, pager);

  const valueOf = (column, row) => (column.value ? column.value(row) : row[column.key]);
  const sorted = () => {
    if (!state.key) return rows;
    const column = columns.find((c) => c.key === state.key);
    if (!column) return rows;
    const sign = state.descending ? -1 : 1;
    return [...rows].sort((a, b) => {
      const x = valueOf(column, a), y = valueOf(column, b);
      const xn = typeof x === 'number' && Number.isFinite(x), yn = typeof y === 'number' && Number.isFinite(y);
      if (xn && yn) return sign * (x - y);
      if (xn !== yn) return xn ? -1 : 1;
      return sign * String(x ?? '').localeCompare(String(y ?? ''));
    });
  };

  const draw = () => {
    const all = sorted();
    const pages = Math.max(1, Math.ceil(all.length / pageSize));
    state.page = Math.min(state.page, pages - 1);
    const head = element('tr', {}, columns.map((column) => {
      const mark = state.key === column.key ? (state.descending ? ' ▼' : ' ▲') : '';
      const th = element('th', { 'data-key': column.key, title: column.title || 'click to sort', class: 'sortable', 'aria-sort': state.key === column.key ? (state.descending ? 'descending' : 'ascending') : 'none' }, [document.createTextNode(column.label + mark)]);
      th.addEventListener('click', () => {
        state.descending = state.key === column.key ? !state.descending : false;
        state.key = column.key;
        draw();
      });
      return th;
    }));
    const body = element('tbody');
    for (const row of all.slice(state.page * pageSize, (state.page + 1) * pageSize)) {
      body.append(element('tr', rowAttributes(row), columns.map((column) => {
        const shown = column.format ? column.format(row) : valueOf(column, row);
        return element('td', {}, [shown instanceof Node ? shown : document.createTextNode(shown === undefined || shown === null ? '—' : String(shown))]);
      })));
    }
    table.replaceChildren(element('thead', {}, [head]), body);
    pager.replaceChildren();
    if (pages > 1) {
      const back = element('button', { type: 'button', class: 'small-button', text: '‹ previous' });
      const next = element('button', { type: 'button', class: 'small-button', text: 'next ›' });
      back.disabled = state.page === 0;
      next.disabled = state.page >= pages - 1;
      back.addEventListener('click', () => { state.page -= 1; draw(); });
      next.addEventListener('click', () => { state.page += 1; draw(); });
      pager.append(back, document.createTextNode(` rows ${state.page * pageSize + 1}–${Math.min(all.length, (state.page + 1) * pageSize)} of ${all.length} `), next);
    }
    wrap.dataset.sortKey = state.key || '';
    wrap.dataset.rows = String(all.length);
  };
  draw();
  return wrap;
}
