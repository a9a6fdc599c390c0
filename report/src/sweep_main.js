// Entry point of the sweep page (bundled by build.mjs into sweep-template.html). Reads the
// inlined summary.json and members.csv and renders, top to bottom: the headline (success rate
// with its 95 % Wilson interval) and command, the counts, success against each factor (most
// influential first), histograms of the worst ratio with its quantiles, the scatter of the two
// most influential factors coloured by verdict, the worst members with their rerun commands,
// and the factors. window.cotransSweep exposes the state for the browser test (report/test/).
import { loadSweepData, FAMILIES } from './sweep_data.js';
import { histogramFigure, scatterFigure, successFigure } from './sweep_figures.js';
import { svgText } from './svgplot.js';
import { el } from './dom.js';
import {
  FAMILY_NAMES, commandBlock, countsAndRun, factorTable, headline, quantileTable, warnings, worstTable,
} from './sweep_tables.js';

function $(id) { return document.getElementById(id); }

/// A figure box with its SVG and a button that saves it as an .svg file.
function figure(id, svg, caption = '') {
  const save = el('button', { type: 'button', class: 'save', title: 'save this figure as SVG' }, 'SVG');
  save.addEventListener('click', () => {
    const url = URL.createObjectURL(new Blob([svgText(svg)], { type: 'image/svg+xml' }));
    const a = el('a', { href: url, download: `${id}.svg` });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  });
  const box = el('figure', { class: 'fig', id: `fig-${id}`, 'data-figure': id }, save);
  box.append(svg);
  if (caption) box.append(el('figcaption', {}, caption));
  return box;
}

/// by_factor entries in influence order (most influential first), then the rest.
function byInfluence(s) {
  const bf = Array.isArray(s.by_factor) ? s.by_factor.slice() : [];
  const infl = Array.isArray(s.influence) ? s.influence : [];
  const rank = (e) => {
    const r = infl.findIndex((i) => i && ((i.column && i.column === e.column) || (i.key && i.key === e.key)));
    return r < 0 ? infl.length : r;
  };
  return bf.map((e, k) => [e, rank(e), k]).sort((a, b) => a[1] - b[1] || a[2] - b[2]).map((x) => x[0]);
}

function renderSuccess(s, factorOf, zoom) {
  const box = $('success-figs');
  box.textContent = '';
  const entries = byInfluence(s);
  if (!entries.length) box.append(el('p', { class: 'note' }, 'summary.json has no per-factor success rates (by_factor).'));
  for (const e of entries) {
    const col = e.column || e.key;
    box.append(figure(`success-${col}`.replace(/[^A-Za-z0-9_.-]+/g, '_'), successFigure(e, s.success, factorOf[col], { zoom })));
  }
  return entries.length;
}

function renderHistograms(data) {
  const box = $('ratio-figs');
  box.textContent = '';
  let n = 0;
  const overall = data.worstOverall();
  if (overall) {
    box.append(figure('worst-ratio-overall', histogramFigure(overall, 'Worst d/Ω over every constraint').svg));
    ++n;
  }
  for (const f of FAMILIES) {
    const col = data.num(`worst_ratio_${f}`);
    if (!col) continue;
    box.append(figure(`worst-ratio-${f}`, histogramFigure(col, `Worst d/Ω: ${FAMILY_NAMES[f]}`).svg));
    ++n;
  }
  if (!n) box.append(el('p', { class: 'note' }, 'members.csv has no worst-ratio columns.'));
  return n;
}

/// The scatter and its axis pickers; defaults: the two most influential factors.
function setupScatter(data, s, factorOf) {
  const factorCols = data.factorColumns();
  const labels = { '#worst': 'worst d/Ω (all constraints)' };
  const options = [...factorCols, '#worst'];
  for (const f of FAMILIES) if (data.isNumeric(`worst_ratio_${f}`)) options.push(`worst_ratio_${f}`);
  const skip = new Set(['member', ...options]);
  for (const c of data.columns) if (data.isNumeric(c) && !skip.has(c)) options.push(c);
  if (data.isNumeric('member')) { options.push('member'); labels.member = 'member index'; }
  for (const o of options) if (!labels[o]) labels[o] = o;
  const infl = (Array.isArray(s.influence) ? s.influence : []).map((i) => i && (i.column || i.key)).filter((c) => options.includes(c));
  const x0 = infl[0] || factorCols[0] || (options.includes('member') ? 'member' : options[0]);
  const y0 = infl[1] || (x0 !== '#worst' ? '#worst' : options[1]);
  const xs = $('scatter-x'), ys = $('scatter-y');
  for (const sel of [xs, ys]) {
    sel.textContent = '';
    for (const o of options) sel.append(el('option', { value: o }, labels[o]));
  }
  xs.value = x0;
  ys.value = y0;
  const state = { drawn: 0 };
  const draw = () => {
    const box = $('scatter-fig');
    box.textContent = '';
    if (!data.n || !xs.value || !ys.value) { box.append(el('p', { class: 'note' }, 'No members to show.')); return; }
    const { svg, drawn } = scatterFigure(data, xs.value, ys.value, labels, factorOf);
    state.drawn = drawn;
    box.append(figure('scatter', svg));
  };
  xs.addEventListener('change', draw);
  ys.addEventListener('change', draw);
  draw();
  $('scatter-note').textContent = infl.length >= 2
    ? `Defaults: the two most influential factors by summary.json's influence score (${infl[0]}, ${infl[1]}); pick other columns above.`
    : 'Fewer than two factors have an influence score: the second axis defaults to the worst ratio.';
  return state;
}

function start() {
  const t0 = performance.now();
  performance.mark('cotrans:start');
  const data = loadSweepData();
  performance.mark('cotrans:data');
  const s = data.summary;
  const name = (s.sweep && s.sweep.name) || 'sweep';
  $('sweep-title').textContent = `cotrans sweep report — ${name}`;
  document.title = `cotrans sweep: ${name}`;
  const sw = s.sweep || {};
  $('sweep-sub').textContent = `${sw.mode === 'grid' ? 'Grid' : 'Monte-Carlo'} sweep of ${sw.count ?? '?'} members` +
    `${sw.seed !== undefined ? `, master seed ${sw.seed}` : ''}${sw.base ? `, base scenario ${sw.base}` : ''}` +
    `${sw.file ? ` (${sw.file})` : ''}. Everything below is read from this folder's summary.json and members.csv.`;
  $('headline').replaceWith(headline(s));
  $('command').replaceWith(commandBlock(String(s.command ?? ''), { 'data-key': 'command', id: 'command' }));
  for (const w of warnings(s, data)) $('warnings').append(el('div', { class: 'warning' }, w));
  const { counts, run } = countsAndRun(s);
  $('counts').append(counts);
  $('run').append(el('details', {}, el('summary', {}, 'Run details'), run));

  const factorOf = {};
  for (const f of Array.isArray(s.factors) ? s.factors : []) {
    if (!f) continue;
    factorOf[f.column || f.key] = f;
    if (Array.isArray(f.columns)) for (const c of f.columns) factorOf[c] = f;
  }
  const zoom = $('success-zoom');
  const successCount = renderSuccess(s, factorOf, zoom.checked);
  performance.mark('cotrans:success');
  zoom.addEventListener('change', () => renderSuccess(s, factorOf, zoom.checked));
  // The rest after the first frame (header, counts and success figures on screen): a large
  // sweep's histograms and scatter then never hold up the first view.
  let firstFrameAt = null;
  requestAnimationFrame(() => {
    firstFrameAt = performance.now();
    setTimeout(() => guarded(() => rest(data, s, factorOf, t0, successCount, () => firstFrameAt)), 0);
  });
}

function rest(data, s, factorOf, t0, successCount, firstFrameAt) {
  const histCount = renderHistograms(data);
  performance.mark('cotrans:histograms');
  $('quantiles').append(quantileTable(s));
  const scatter = setupScatter(data, s, factorOf);
  performance.mark('cotrans:scatter');
  $('worst').append(worstTable(s, data));
  $('factors').append(factorTable(s));
  performance.mark('cotrans:tables');

  window.cotransSweep = {
    ready: true,
    readyMs: performance.now() - t0,  // from the script's start to every part drawn
    readyAt: performance.now(),       // since navigation start
    firstFrameAt: firstFrameAt(),     // header, counts and success figures on screen
    members: data.n,
    successFigures: successCount,
    histograms: histCount,
    get scatterDrawn() { return scatter.drawn; },
  };
}

function guarded(fn) {
  try {
    fn();
  } catch (err) {
    const box = document.getElementById('fatal');
    if (box) { box.hidden = false; box.textContent = `The sweep page could not be shown: ${err.message}`; }
    throw err;
  }
}

guarded(start);
