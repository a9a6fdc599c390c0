// The sweep page's text parts: the headline (success rate with its 95 % Wilson interval), the
// counts, the run, the factors, the quantiles of the worst ratios and the worst members with
// the command that replays each one. Every value taken from summary.json carries
// data-key="<dotted path>" so that the browser test can compare it with the file.
import { getPath } from './data.js';
import { el } from './dom.js';
import { FAMILIES, fmtNum, fmtPct, verdictStyle } from './sweep_data.js';

export const FAMILY_NAMES = {
  payload: 'payload tracking d_eL/Ω_dHL (11)',
  uav: 'UAV tracking max_i d_ei/Ω_dHi (12)',
  separation: 'inter-UAV separation (13)',
};

function table(cls, headers, rows) {
  const t = el('table', { class: `data ${cls}` });
  if (headers) t.append(el('thead', {}, el('tr', {}, ...headers.map((h) => el('th', {}, h)))));
  t.append(el('tbody', {}, ...rows));
  return t;
}

function cell(s, path, fmt = fmtNum, attrs = {}) {
  const v = getPath(s, path);
  return el('td', { 'data-key': path, class: 'num', ...attrs }, v === undefined || v === null ? 'n/a' : fmt(v));
}

/// "Success rate 99.5 % (95 % CI 98.8–99.8 %, Wilson) · 990 of 995 held · 5 infeasible excluded".
export function headline(s) {
  const ok = s.success && typeof s.success.rate === 'number';
  const box = el('p', { id: 'headline', class: 'headline' });
  if (!ok) {
    box.append('No success rate: no member has a verdict yet.');
    return box;
  }
  const ci = Array.isArray(s.success.ci95) ? s.success.ci95 : null;
  box.append('Success rate ', el('span', { id: 'success-rate', 'data-key': 'success.rate', 'data-pct': 'true' }, `${fmtPct(s.success.rate)} %`));
  if (ci) {
    box.append(' (95 % ', s.success.method === 'wilson' || !s.success.method ? 'Wilson' : String(s.success.method), ' interval ',
      el('span', { id: 'success-lo', 'data-key': 'success.ci95.0', 'data-pct': 'true' }, fmtPct(ci[0])), '–',
      el('span', { id: 'success-hi', 'data-key': 'success.ci95.1', 'data-pct': 'true' }, fmtPct(ci[1])), ' %)');
  }
  const sub = el('span', { class: 'sub' }, ': ', el('span', { 'data-key': 'success.held' }, fmtNum(s.success.held)), ' of ',
    el('span', { 'data-key': 'success.n' }, fmtNum(s.success.n)), ' members kept every constraint');
  const ex = Array.isArray(s.success.excludes) ? s.success.excludes : [];
  const excluded = ex.map((k) => [k, getPath(s, `counts.${k}`)]).filter(([, n]) => typeof n === 'number' && n > 0);
  if (excluded.length) sub.append(` (${excluded.map(([k, n]) => `${n} ${k}`).join(', ')} not counted)`);
  box.append(sub);
  return box;
}

/// Warnings about what the page shows: an interrupted sweep, a cut last line.
export function warnings(s, data) {
  const out = [];
  const done = getPath(s, 'counts.done'), members = getPath(s, 'counts.members');
  if (s.complete === false) {
    out.push(`This sweep is not complete: ${done ?? data.n} of ${members ?? '?'} members were run (interrupted, or still running when this page was written). Rerun the command with --resume to finish it.`);
  }
  if (data.partialLastLine) out.push('The last line of members.csv was cut (the sweep was killed while writing it); that member is not shown and --resume reruns it.');
  if (typeof done === 'number' && done !== data.n) out.push(`summary.json counts ${done} members done; members.csv holds ${data.n} rows.`);
  return out;
}

/// Counts per verdict, and the run (seed, base, jobs, time, version).
export function countsAndRun(s) {
  const verdicts = ['held', 'crossed', 'failed', 'refused', 'infeasible'];
  const counts = table('counts', ['members', 'done', ...verdicts], [el('tr', {},
    cell(s, 'counts.members'), cell(s, 'counts.done'),
    ...verdicts.map((v) => cell(s, `counts.${v}`, fmtNum, { style: `border-top: 3px solid ${verdictStyle(v).color}` })))]);
  const row = (name, path, fmt = fmtNum, unit = '') => {
    const td = cell(s, path, fmt);
    if (unit && getPath(s, path) !== undefined) td.append(el('span', { class: 'unit' }, ` ${unit}`));
    return el('tr', {}, el('th', {}, name), td);
  };
  const str = (v) => String(v);
  const run = table('run', null, [
    row('sweep file', 'sweep.file', str), row('base scenario', 'sweep.base', str), row('mode', 'sweep.mode', str),
    row('master seed', 'sweep.seed'), row('members asked', 'sweep.count'),
    row('wall time', 'wall_time', fmtNum, 's'), row('members per second', 'members_per_second'), row('threads', 'jobs'),
    row('cotrans', 'tool.version', str), row('commit', 'tool.git_commit', str)]);
  return { counts, run };
}

/// The factors: key, distribution, parameters, and their influence score (rank).
export function factorTable(s) {
  const f = Array.isArray(s.factors) ? s.factors : [];
  const infl = Array.isArray(s.influence) ? s.influence : [];
  const rows = f.map((x, k) => {
    const r = infl.findIndex((i) => i && (i.column === x.column || i.key === x.key));
    return el('tr', {}, el('td', { class: 'mono' }, String(x.key ?? '')), el('td', {}, `${x.distribution ?? ''}${x.of ? ` (${x.of})` : ''}`),
      el('td', { class: 'mono', 'data-key': `factors.${k}.params` }, x.params === undefined ? '' : JSON.stringify(x.params)),
      el('td', { class: 'num' }, r >= 0 ? `${fmtNum(infl[r].score, 3)} (#${r + 1})` : ''));
  });
  return table('factors', ['factor (scenario key)', 'distribution', 'parameters', 'influence (rank)'], rows);
}

/// Quantiles of the worst ratio per family.
export function quantileTable(s) {
  const q = s.worst_ratio_quantiles || {};
  const keys = ['p05', 'p25', 'p50', 'p75', 'p95', 'max'];
  const rows = FAMILIES.filter((f) => q[f]).map((f) => el('tr', {}, el('td', {}, FAMILY_NAMES[f]),
    ...keys.map((k) => cell(s, `worst_ratio_quantiles.${f}.${k}`, (v) => fmtNum(v, 4), { class: `num${q[f][k] >= 1 ? ' over' : ''}` }))));
  return table('quantiles', ['worst d/Ω of', '5 %', '25 %', 'median', '75 %', '95 %', 'max'], rows);
}

function copyButton(text) {
  const b = el('button', { type: 'button', class: 'copy', title: 'copy the command' }, 'copy');
  b.addEventListener('click', async () => {
    let ok = false;
    try { await navigator.clipboard.writeText(text); ok = true; } catch (e) { ok = false; }
    if (!ok) {  // file:// pages may have no clipboard API: select the text instead
      const code = b.parentElement && b.parentElement.querySelector('code');
      if (code) { const r = document.createRange(); r.selectNodeContents(code); const sel = getSelection(); sel.removeAllRanges(); sel.addRange(r); ok = document.execCommand('copy'); }
    }
    b.textContent = ok ? 'copied' : 'select + Ctrl-C';
    setTimeout(() => { b.textContent = 'copy'; }, 1500);
  });
  return b;
}

/// A command in monospace with a copy button.
export function commandBlock(text, attrs = {}) {
  return el('div', { class: 'cmd' }, el('code', attrs, text), copyButton(text));
}

/// The worst ratio of a worst member: summary.json's, else (none there: e.g. an infinite
/// ratio, which JSON cannot hold) members.csv's.
function worstCell(m, k, fromCsv) {
  if (typeof m.worst_ratio === 'number') {
    return el('td', { class: 'num', 'data-key': `worst_members.${k}.worst_ratio` }, fmtNum(m.worst_ratio));
  }
  return el('td', { class: 'num' }, fromCsv === null || fromCsv === undefined ? 'n/a' : fmtNum(fromCsv));
}

/// The worst members (summary.json worst_members), each with its drawn values from
/// members.csv and the command that reruns it with the full trajectory and 3-D replay.
export function worstTable(s, data) {
  const w = Array.isArray(s.worst_members) ? s.worst_members : [];
  const factorCols = data.factorColumns();
  const strs = new Map(factorCols.filter((c) => !data.isNumeric(c)).map((c) => [c, data.str(c)]));
  const tViol = data.num('first_violation_time');
  const worst = data.worstOverall();
  const rows = w.map((m, k) => {
    const r = data.rowOf.get(m.member);
    const drawn = r === undefined ? ['not in members.csv'] : factorCols.map((c) => {
      const v = data.isNumeric(c) ? fmtNum(data.num(c)[r]) : strs.get(c)[r];
      return el('div', {}, `${c} = ${v}`);
    });
    const style = verdictStyle(m.verdict);
    const tv = r !== undefined && tViol && tViol[r] !== null ? `${fmtNum(tViol[r])} s` : '';
    return el('tr', { 'data-member': String(m.member) },
      el('td', { class: 'num' }, String(k + 1)),
      el('td', { class: 'num', 'data-key': `worst_members.${k}.member` }, String(m.member)),
      el('td', { class: 'verdict', 'data-key': `worst_members.${k}.verdict` }, el('span', { class: 'dot', style: `background:${style.color}` }), String(m.verdict ?? '')),
      worstCell(m, k, r === undefined ? null : worst && worst[r]),
      el('td', {}, String(m.family ?? '')),
      el('td', { class: 'num' }, tv),
      el('td', { class: 'drawn' }, ...drawn, m.reason ? el('div', { class: 'reason' }, String(m.reason)) : ''),
      el('td', {}, commandBlock(String(m.command ?? ''), { 'data-key': `worst_members.${k}.command` })));
  });
  return table('worst', ['#', 'member', 'verdict', 'worst d/Ω', 'family', 'first crossing', 'drawn values (reason)', 'rerun it (trajectory, report, 3-D replay)'], rows);
}
