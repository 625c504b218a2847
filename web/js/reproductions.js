// The Reproductions tab (docs/studies.md): every study file of the server, grouped by paper; per
// claim the paper's words and where, the paper's values beside ours, the verdict (reproduced /
// not reproduced / unverifiable, with the reason), the last run's date and code version,
// buttons that run the study reduced or in full, and links to its runs (/#batch=ID) and to the
// compare view (/#compare=1,2,3). Reads GET /api/studies; a run is POST /api/studies, then
// GET /api/studies/{id} polled until it ends (reproductions_api.js).

import { element } from './param_form.js';
import { studiesApi, studyFileUrl, studyFigure } from './reproductions_api.js';

const POLL_MS = 500;
const MAX_COMPARE_IDS = 50;  // a compare link beyond this names the batch instead

const VERDICT_WORDS = { reproduced: 'reproduced', not_reproduced: 'not reproduced', unverifiable: 'unverifiable' };

function verdictBadge(verdict, suffix = '') {
  const word = VERDICT_WORDS[verdict] || 'not run yet';
  return element('span', { class: `badge verdict verdict-${verdict || 'none'}`, text: word + suffix });
}

function number(value) {
  if (typeof value !== 'number') return value === null || value === undefined ? '–' : String(value);
  if (value === 0) return '0';
  const magnitude = Math.abs(value);
  return magnitude >= 1e4 || magnitude < 1e-3 ? value.toExponential(3) : String(Number(value.toPrecision(4)));
}

function dateText(last) {
  if (!last) return '';
  if (last.date) return last.date.replace('T', ' ').replace('Z', ' UTC');
  return last.ended_at_ms ? new Date(last.ended_at_ms).toISOString() : '';
}

function describe(error) {
  if (!error) return '';
  const issues = Array.isArray(error.issues) && error.issues.length ? ` — ${error.issues.slice(0, 4).map((i) => i.message).join('; ')}` : '';
  return (error.describe ? error.describe() : String(error)) + issues;
}

export class ReproductionsPage {
  constructor(root) {
    this.root = root;
    this.loaded = false;
    this.watching = new Map();  // study name -> {id, timer}
    this.summary = element('div', { class: 'repro-summary', id: 'repro-summary' });
    this.error = element('p', { class: 'error-text', id: 'repro-error' });
    this.list = element('div', { class: 'repro-papers', id: 'repro-papers' });
    const refresh = element('button', { type: 'button', class: 'secondary', id: 'repro-refresh', text: 'Refresh' });
    refresh.addEventListener('click', () => this.load());
    root.replaceChildren(
      element('div', { class: 'run-bar' }, [
        element('div', { class: 'run-title', text: 'Reproductions' }),
        element('div', { class: 'run-meta muted', text: "each paper's claims as studies: the paper's values beside ours, with a verdict" }),
        refresh,
      ]),
      this.summary,
      this.error,
      this.list,
    );
  }

  // Called when the tab opens: the first time, and again when asked.
  show() {
    if (!this.loaded) this.load();
  }

  async load() {
    this.loaded = true;
    this.error.textContent = '';
    try {
      const catalog = await studiesApi.list();
      this.render(catalog.studies || []);
    } catch (error) {
      this.error.textContent = `The studies could not be loaded: ${describe(error)}`;
    }
    this.root.dataset.loaded = 'true';
  }

  render(studies) {
    const papers = new Map();
    const counts = { reproduced: 0, not_reproduced: 0, unverifiable: 0, none: 0 };
    for (const study of studies) {
      const paper = study.paper || '?';
      if (!papers.has(paper)) papers.set(paper, []);
      papers.get(paper).push(study);
      const last = study.last || study.last_reduced;
      counts[last && VERDICT_WORDS[last.verdict] ? last.verdict : 'none'] += 1;
    }
    this.summary.replaceChildren(
      element('span', { class: 'muted', text: `${studies.length} studies: ` }),
      verdictBadge('reproduced', ` ${counts.reproduced}`), ' ',
      verdictBadge('not_reproduced', ` ${counts.not_reproduced}`), ' ',
      verdictBadge('unverifiable', ` ${counts.unverifiable}`), ' ',
      verdictBadge('', ` ${counts.none}`),
    );
    const sections = [...papers.keys()].sort().map((paper) =>
      element('section', { class: 'repro-paper', 'data-paper': paper }, [
        element('h3', { text: `Paper ${paper}` }),
        ...papers.get(paper).map((study) => this.card(study)),
      ]),
    );
    if (!sections.length) sections.push(element('p', { class: 'muted', text: 'The server has no study files (studies/*.json).' }));
    this.list.replaceChildren(...sections);
  }

  card(study) {
    const card = element('article', { class: 'repro-claim', id: `study-${study.name}`, 'data-study': study.name });
    if (study.error) {
      card.append(element('h4', { text: study.name }), element('p', { class: 'error-text', text: `the file does not load: ${study.error}` }));
      return card;
    }
    const last = study.last || study.last_reduced;
    const reducedOnly = !study.last && study.last_reduced;
    const verdict = last ? last.verdict : '';
    card.append(
      element('div', { class: 'repro-head' }, [
        element('h4', { text: study.title }),
        verdictBadge(verdict, reducedOnly ? ' (reduced run)' : ''),
      ]),
      element('blockquote', { class: 'repro-quote', text: `“${study.claim}”` }),
      element('div', { class: 'muted small', text: `${study.where}${study.preset_claim ? ` · preset ${study.preset_claim}` : ''} · study ${study.name}` }),
    );
    card.append(this.reasons(study, last));
    card.append(this.valuesTable(study, last));
    card.append(this.meta(study, last));
    card.append(this.actions(study, last));
    if (last && last.id) card.append(this.figures(last));
    if (study.assumptions && study.assumptions.length)
      card.append(element('details', { class: 'small' }, [
        element('summary', { text: `assumptions (${study.assumptions.length})` }),
        element('ul', {}, study.assumptions.map((a) => element('li', { text: a }))),
      ]));
    return card;
  }

  reasons(study, last) {
    const list = element('ul', { class: 'repro-verdicts small' });
    const judged = last && Array.isArray(last.verdicts) ? last.verdicts : [];
    if (!judged.length) {
      for (const verdict of study.verdicts || [])
        list.append(element('li', { text: `${verdict.name}: ${verdict.rule} rule, expected ${VERDICT_WORDS[verdict.expected] || verdict.expected}` }));
      return list;
    }
    for (const verdict of judged) {
      const differs = verdict.verdict !== verdict.expected;
      list.append(element('li', { class: differs ? 'repro-differs' : '' }, [
        judged.length > 1 ? element('strong', { text: `${verdict.name}: ` }) : null,
        verdictBadge(verdict.verdict), ' ',
        element('span', { class: 'repro-reason', text: verdict.reason || '' }),
        differs ? element('span', { class: 'error-text', text: ` (expected ${VERDICT_WORDS[verdict.expected] || verdict.expected})` }) : null,
      ]));
    }
    return list;
  }

  valuesTable(study, last) {
    const values = (last && Array.isArray(last.paper_values) ? last.paper_values : study.paper_values) || [];
    if (!values.length) return element('p', { class: 'muted small', text: 'The paper gives no value for this claim.' });
    const rows = values.map((value) =>
      element('tr', {}, [
        element('td', { text: value.label }),
        element('td', { class: 'num', text: number(value.value) }),
        element('td', { class: 'num', text: 'ours_value' in value ? number(value.ours_value) : '–', title: value.ours_text || '' }),
        element('td', { text: value.unit || '–' }),
      ]),
    );
    return element('table', { class: 'repro-values small' }, [
      element('thead', {}, [element('tr', {}, ['quantity', 'paper', 'ours', 'unit'].map((h) => element('th', { text: h })))]),
      element('tbody', {}, rows),
    ]);
  }

  meta(study, last) {
    if (!last) return element('div', { class: 'muted small repro-meta', text: `never run on this server (${study.runs} runs in full)` });
    const wall = typeof last.wall_seconds === 'number' ? ` · wall time ${last.wall_seconds.toFixed(1)} s` : '';
    const parts = [
      element('span', { text: `last run ${dateText(last)} · code ${last.code_version || '?'}${wall}${study.last ? '' : ' · reduced'}` }),
    ];
    if (study.last && study.last_reduced)
      parts.push(element('span', { text: ` · reduced: ${VERDICT_WORDS[study.last_reduced.verdict] || '?'} (${dateText(study.last_reduced)})` }));
    return element('div', { class: 'muted small repro-meta' }, parts);
  }

  actions(study, last) {
    const status = element('span', { class: 'mono small repro-status' });
    const reduced = element('button', { type: 'button', class: 'secondary repro-run-reduced', text: '▶ Run reduced', disabled: !study.has_reduced || undefined,
      title: study.has_reduced ? 'the CI version: fewer seeds, a coarser grid' : 'this study has no reduced version' });
    const full = element('button', { type: 'button', class: 'primary repro-run-full', text: `▶ Run full (${study.runs} run${study.runs === 1 ? "" : "s"})` });
    reduced.addEventListener('click', () => this.start(study, true, status, [reduced, full]));
    full.addEventListener('click', () => this.start(study, false, status, [reduced, full]));
    const links = element('span', { class: 'repro-links small' });
    if (last) {
      for (const [index, batch] of (last.batch_ids || []).entries())
        links.append(element('a', { href: `/#batch=${batch}`, class: 'repro-batch-link', text: `runs of group ${index + 1} (batch #${batch})` }), ' ');
      const ids = last.run_ids || [];
      if (ids.length >= 2) {
        const href = ids.length <= MAX_COMPARE_IDS ? `/#compare=${ids.join(',')}` : `/#batch=${last.batch_ids[0]}`;
        links.append(element('a', { href, class: 'repro-compare-link', text: `compare ${Math.min(ids.length, MAX_COMPARE_IDS)} runs` }), ' ');
      }
      links.append(element('a', { href: studyFileUrl(last.id, 'report.md'), target: '_blank', rel: 'noopener', class: 'repro-report-link', text: 'report.md' }), ' ');
      links.append(element('a', { href: studyFileUrl(last.id, 'report.tex'), target: '_blank', rel: 'noopener', text: 'report.tex' }));
    }
    if (study.running_id) this.watch(study, study.running_id, status, [reduced, full]);
    return element('div', { class: 'run-controls repro-actions' }, [reduced, full, status, links]);
  }

  figures(last) {
    const box = element('details', { class: 'repro-figures small' }, [element('summary', { text: 'our figures' })]);
    box.addEventListener('toggle', async () => {
      if (!box.open || box.dataset.filled) return;
      box.dataset.filled = 'true';
      try {
        const study = await studiesApi.get(last.id);
        for (const file of (study.files || []).filter((f) => f.endsWith('.svg'))) box.append(await studyFigure(last.id, file));
      } catch (error) {
        box.append(element('p', { class: 'error-text', text: describe(error) }));
      }
    });
    return box;
  }

  async start(study, reduced, status, buttons) {
    for (const button of buttons) button.disabled = true;
    status.textContent = 'starting…';
    try {
      const started = await studiesApi.start(study.name, reduced);
      this.watch(study, started.id, status, buttons);
    } catch (error) {
      status.textContent = describe(error);
      status.classList.add('error-text');
      for (const button of buttons) button.disabled = false;
    }
  }

  watch(study, id, status, buttons) {
    for (const button of buttons) button.disabled = true;
    const previous = this.watching.get(study.name);
    if (previous) clearTimeout(previous.timer);
    const entry = { id, timer: null };
    this.watching.set(study.name, entry);
    const poll = async () => {
      if (this.watching.get(study.name) !== entry) return;
      try {
        const current = await studiesApi.get(id);
        const p = current.progress || {};
        status.textContent = `study #${id} ${current.status}: ${(p.done || 0) + (p.failed || 0)}/${p.total || 0} runs`;
        if (current.status === 'running') {
          entry.timer = setTimeout(poll, POLL_MS);
          return;
        }
        this.watching.delete(study.name);
        await this.load();
      } catch (error) {
        status.textContent = describe(error);
        entry.timer = setTimeout(poll, POLL_MS * 4);
      }
    };
    poll();
  }
}
