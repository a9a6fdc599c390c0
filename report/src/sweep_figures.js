// The sweep page's figures: success rate against a factor (per-bin bars with 95 % Wilson
// whiskers, from summary.json by_factor), histograms of the worst constraint ratio (from
// members.csv), and a scatter of two columns coloured by verdict.
import { Chart, legendRow, niceTicks, tickLabel } from './svgplot.js';
import { VERDICTS, OTHER_VERDICT, fmtNum, fmtPct, verdictStyle } from './sweep_data.js';

const BAR = '#56b4e9';
const BELOW = '#009e73';
const ABOVE = '#d55e00';
const INK = '#1d232a';
const LOG_DISTRIBUTIONS = new Set(['loguniform', 'lognormal', 'scale']);

/// How values are placed on an axis: linear, or log10 for positive values of a log-spread
/// factor spanning more than a factor of 20. Returns {f (value -> coordinate), ticks, fmt, log}.
export function axisFor(values, { distribution, of } = {}) {
  const [lo, hi] = extent(values) || [0, 1];
  const log = lo > 0 && hi / lo > 20 && (LOG_DISTRIBUTIONS.has(distribution) || LOG_DISTRIBUTIONS.has(of) || hi / lo > 1e3);
  if (!log) return { log, f: (v) => v, lo, hi, ticks: null, fmt: tickLabel };
  const a = Math.log10(lo), b = Math.log10(hi);
  const ticks = [];
  const mult = b - a < 2.5 ? [1, 2, 5] : [1];
  for (let e = Math.floor(a); e <= Math.ceil(b); ++e) {
    for (const m of mult) { const t = Math.log10(m) + e; if (t >= a - 1e-9 && t <= b + 1e-9) ticks.push(t); }
  }
  return { log, f: (v) => (v > 0 ? Math.log10(v) : NaN), lo: a, hi: b, ticks, fmt: (t) => tickLabel(10 ** t) };
}

/// [min, max] of the finite numbers of an array (a loop: spreading 10^5 values as arguments
/// would overflow the call stack), or null when there is none.
export function extent(values) {
  let lo = Infinity, hi = -Infinity;
  for (const v of values) if (typeof v === 'number' && Number.isFinite(v)) { if (v < lo) lo = v; if (v > hi) hi = v; }
  return lo <= hi ? [lo, hi] : null;
}

function pad(lo, hi, frac = 0.04) {
  const d = (hi - lo) || Math.abs(hi) || 1;
  return [lo - frac * d, hi + frac * d];
}

/// Success rate per bin of one factor. `entry`: a by_factor item; `overall`: summary.success;
/// `factor`: its summary.factors item (distribution, for the axis); zoom: fit y to the whiskers.
export function successFigure(entry, overall, factor, { zoom = false } = {}) {
  const bins = Array.isArray(entry.bins) ? entry.bins : [];
  const key = entry.column || entry.key || '?';
  const dist = factor ? ` (${factor.distribution}${factor.of ? ` ${factor.of}` : ''}` +
    `${Array.isArray(factor.params) ? ` ${JSON.stringify(factor.params)}` : ''})` : '';
  const numericBins = bins.length > 0 && bins.every((b) => typeof b.lo === 'number' && typeof b.hi === 'number' && b.hi > b.lo);
  // Category labels that do not fit their band are written at a slant, below a deeper margin.
  const bandsLong = !numericBins && bins.some((b) => String(b.label ?? '').length * 6.5 > 388 / bins.length);
  const c = new Chart({ width: 460, height: bandsLong ? 320 : 290, title: String(entry.key || key), xlabel: `${key}${dist}`,
    ylabel: 'success rate [%]', margin: { t: 46, b: bandsLong ? 76 : 46 } });
  const ax = numericBins ? axisFor(bins.flatMap((b) => [b.lo, b.hi]), factor || {}) : null;
  if (numericBins) c.setX(ax.f(bins[0].lo), ax.f(bins[bins.length - 1].hi));
  else c.setBands(bins.map((b, k) => (b.label !== undefined ? String(b.label) : String(k))));

  let ylo = 0;
  if (zoom) {
    const lows = bins.filter((b) => b.n > 0 && Array.isArray(b.ci95)).map((b) => b.ci95[0]);
    if (overall && Array.isArray(overall.ci95)) lows.push(overall.ci95[0]);
    if (lows.length) ylo = Math.max(0, Math.floor(Math.min(...lows) * 20 - 0.5) / 20);
  }
  c.setY(ylo, 1);
  const yticks = niceTicks(ylo, 1, 5);
  c.axes({ yticks, yfmt: (v) => String(Number((100 * v).toPrecision(4))), xticks: ax && ax.ticks, xfmt: ax ? ax.fmt : undefined, rotate: bandsLong });

  if (overall && typeof overall.rate === 'number') {
    if (Array.isArray(overall.ci95)) {
      c.rect(c.xlo, Math.max(ylo, overall.ci95[0]), c.xhi, overall.ci95[1], { fill: '#8c96a0', 'fill-opacity': 0.18 });
    }
    c.hline(Math.max(ylo, overall.rate), { stroke: '#5c6670', 'stroke-dasharray': '5 4', 'stroke-width': 1.2 });
  }
  const bw = numericBins ? null : c.bandWidth();
  bins.forEach((b, k) => {
    const [xa, xb] = numericBins ? [ax.f(b.lo), ax.f(b.hi)] : [k - 0.5, k + 0.5];
    const gap = (xb - xa) * 0.12;
    const mid = (xa + xb) / 2;
    const tip = `${key} ${b.label ?? ''}: ${b.held ?? '?'} of ${b.n ?? '?'} held` +
      (typeof b.rate === 'number' ? ` = ${fmtPct(b.rate)} %` : '') +
      (Array.isArray(b.ci95) ? ` (95 % CI ${fmtPct(b.ci95[0])}–${fmtPct(b.ci95[1])} %)` : '');
    if (!(b.n > 0) || typeof b.rate !== 'number') {
      c.add('text', { x: c.sx(mid), y: c.y0 - 6, 'text-anchor': 'middle', 'font-size': 9, fill: '#8c96a0' }, 'n=0');
      return;
    }
    const bar = c.rect(xa + gap, ylo, xb - gap, Math.max(ylo, b.rate), { fill: BAR, 'fill-opacity': 0.85, class: 'bin' });
    bar.append(Object.assign(document.createElementNS('http://www.w3.org/2000/svg', 'title'), { textContent: tip }));
    if (Array.isArray(b.ci95)) c.whisker(mid, Math.max(ylo, b.ci95[0]), Math.max(ylo, b.ci95[1]), { stroke: INK, 'stroke-width': 1.3 }, Math.min(8, Math.abs(c.sx(xb) - c.sx(xa)) * 0.5));
    if ((bw === null ? Math.abs(c.sx(xb) - c.sx(xa)) : bw) >= 26) {
      c.add('text', { x: c.sx(mid), y: c.y0 - 4, 'text-anchor': 'middle', 'font-size': 9, fill: '#2b4a60' }, `n=${b.n}`);
    }
  });
  legendRow(c, [{ color: BAR, label: 'per bin, 95 % Wilson CI', opacity: 0.85 },
    { color: '#5c6670', label: 'overall (band: 95 % CI)', kind: 'dash' }], 34);
  return c.svg;
}

/// Bin edges for a ratio histogram: about 40 bins over [0, hi] with 1 (the bound) an edge;
/// hi covers the 99th percentile; values above go to an overflow bar.
function ratioBins(values) {
  const sorted = Float64Array.from(values.filter(Number.isFinite)).sort();
  const q99 = sorted[Math.min(sorted.length - 1, Math.floor(0.99 * sorted.length))];
  const max = sorted[sorted.length - 1];
  let hi = Math.max(1.25, Math.min(max, q99 * 1.1));
  const perUnit = hi <= 40 ? Math.max(1, Math.round(40 / hi)) : 0;
  const w = perUnit ? 1 / perUnit : Math.ceil(hi / 40);
  hi = Math.ceil(hi / w - 1e-9) * w;
  if (max <= hi) hi = Math.max(w, Math.ceil(max / w - 1e-9) * w, 1.25);
  const nb = Math.max(1, Math.round(hi / w));
  return { w, hi: nb * w, nb };
}

/// Histogram of one worst-ratio column (nulls skipped: members without a value).
export function histogramFigure(values, title) {
  const c = new Chart({ width: 460, height: 290, title, xlabel: 'worst d/Ω over the flight (1 = on the bound)', ylabel: 'members', margin: { t: 46 } });
  const vals = values.filter((v) => v !== null && v !== undefined && !Number.isNaN(v));
  if (!vals.length) {
    c.axes();
    c.add('text', { x: (c.x0 + c.x1) / 2, y: (c.y0 + c.y1) / 2, 'text-anchor': 'middle', fill: '#8c96a0' }, 'no member has a value');
    return { svg: c.svg, shown: 0 };
  }
  const { w, hi, nb } = ratioBins(vals);
  const counts = new Array(nb).fill(0);
  let over = 0, below = 0, infinite = 0;
  for (const v of vals) {
    if (v < 1) ++below;
    if (v === Infinity) ++infinite;
    if (!(v <= hi)) { ++over; continue; }
    counts[Math.min(nb - 1, Math.max(0, Math.floor(v / w)))] += 1;
  }
  const xr = over ? hi + 3 * w : hi;
  c.setX(0, xr);
  const top = Math.max(over, ...counts);
  c.setY(0, top * 1.12 || 1);
  const yt = niceTicks(0, top * 1.12 || 1, 5).filter((t) => Number.isInteger(t));
  c.axes({ yticks: yt, xticks: niceTicks(0, hi, 6).filter((t) => t <= hi) });
  counts.forEach((n, k) => {
    if (!n) return;
    const lo = k * w;
    c.rect(lo, 0, lo + w, n, { fill: lo + w / 2 < 1 ? BELOW : ABOVE, 'fill-opacity': 0.85, stroke: '#ffffff', 'stroke-width': 0.5 });
  });
  if (over) {
    c.rect(hi + w, 0, hi + 3 * w, over, { fill: ABOVE, 'fill-opacity': 0.45, stroke: ABOVE });
    c.add('text', { x: c.sx(hi + 2 * w), y: c.sy(over) - 4, 'text-anchor': 'middle', 'font-size': 10 }, infinite === over ? '∞' : `> ${fmtNum(hi, 3)}`);
  }
  c.vline(1, { stroke: '#c00000', 'stroke-dasharray': '5 4', 'stroke-width': 1.3 });
  const entries = [{ color: BELOW, label: `d/Ω < 1: ${below}`, opacity: 0.85 },
    { color: ABOVE, label: `≥ 1: ${vals.length - below - over}`, opacity: 0.85 }];
  if (over) {
    entries.push({ color: ABOVE, opacity: 0.45, label: infinite === over ? `∞ (numerical failure): ${over}`
      : `> ${fmtNum(hi, 3)}: ${over}${infinite ? ` (${infinite} ∞)` : ''}` });
  }
  legendRow(c, entries, 34);
  return { svg: c.svg, shown: vals.length };
}

/// Placement of one scatter axis: numbers (log10 for a log-spread factor), or categories;
/// repeated values (a grid or a choice) get a small deterministic jitter so that stacked
/// points stay countable.
function scatterAxis(data, col, factor) {
  const isNum = data.isNumeric(col) || col === '#worst';
  const raw = col === '#worst' ? data.worstOverall() : isNum ? data.num(col) : data.str(col);
  if (!isNum) {
    const cats = [...new Set(raw)].sort();
    const idx = new Map(cats.map((c, k) => [c, k]));
    return { v: raw.map((s) => idx.get(s)), bands: cats, jitter: 0.3, ax: null };
  }
  const ax = axisFor(raw, factor || {});
  const v = raw.map((x) => (x === null || x === undefined ? NaN : ax.f(x)));
  const seen = new Set();
  for (const x of v) if (Number.isFinite(x) && seen.add(x).size > 12) break;
  const distinct = [...seen].sort((a, b) => a - b);
  let jitter = 0;
  if (distinct.length > 1 && distinct.length <= 12) {
    let gap = Infinity;
    for (let k = 1; k < distinct.length; ++k) gap = Math.min(gap, distinct[k] - distinct[k - 1]);
    jitter = 0.25 * gap;
  }
  return { v, bands: null, jitter, ax };
}

function hashUnit(k, salt) {
  let h = (k * 2654435761 + salt * 40503) >>> 0;
  h ^= h >>> 15; h = Math.imul(h, 2246822519) >>> 0; h ^= h >>> 13;
  return (h >>> 0) / 4294967296 - 0.5;
}

/// Scatter of two columns, one colour per verdict (rare verdicts drawn last, on top).
export function scatterFigure(data, xcol, ycol, labels, factors) {
  const X = scatterAxis(data, xcol, factors[xcol]);
  const Y = scatterAxis(data, ycol, factors[ycol]);
  const c = new Chart({ width: 940, height: 500, title: `${labels[ycol]} against ${labels[xcol]}`,
    xlabel: labels[xcol] + (X.ax && X.ax.log ? ' (log scale)' : ''), ylabel: labels[ycol] + (Y.ax && Y.ax.log ? ' (log scale)' : ''),
    margin: { l: 70, r: 200 } });
  const members = data.num('member') || [];
  const jittered = (A, salt) => (A.jitter ? A.v.map((v, k) => v + A.jitter * 2 * hashUnit(members[k] ?? k, salt)) : A.v);
  const xs = jittered(X, 1), ys = jittered(Y, 2);
  const range = (A, vals) => {
    if (A.bands) return [-0.5, A.bands.length - 0.5];
    const e = extent(vals);
    return e ? pad(e[0], e[1]) : [0, 1];
  };
  const [xlo, xhi] = range(X, xs);
  const [ylo, yhi] = range(Y, ys);
  if (X.bands) c.setBands(X.bands); else c.setX(xlo, xhi);
  c.setY(ylo, yhi);
  const yticks = Y.bands ? Y.bands.map((_, k) => k) : (Y.ax && Y.ax.ticks) || niceTicks(ylo, yhi, 6);
  c.axes({ xticks: X.ax && X.ax.ticks, xfmt: X.ax ? X.ax.fmt : undefined, yticks,
    yfmt: Y.bands ? (k) => Y.bands[k] : Y.ax ? Y.ax.fmt : tickLabel });
  if (ycol === '#worst' || /^worst_ratio_/.test(ycol)) {
    const one = Y.ax ? Y.ax.f(1) : 1;
    if (one >= ylo && one <= yhi) c.hline(one, { stroke: '#c00000', 'stroke-dasharray': '5 4', 'stroke-width': 1.2 });
  }
  const verdicts = data.verdicts();
  const groups = new Map();
  verdicts.forEach((v, k) => {
    const key = verdictStyle(v) === OTHER_VERDICT ? 'other' : v;
    if (!groups.has(key)) groups.set(key, []);
    groups.get(key).push(k);
  });
  const entries = [];
  let drawn = 0;
  for (const style of [...VERDICTS, OTHER_VERDICT]) {
    const idx = groups.get(style.key);
    if (!idx) continue;
    const shown = idx.filter((k) => Number.isFinite(xs[k]) && Number.isFinite(ys[k])).length;
    c.dots(xs, ys, idx, style.color, style.key === 'held' ? 4 : 5.5).setAttribute('class', `dots verdict-${style.key}`);
    drawn += shown;
    entries.push({ color: style.color, kind: 'dot', label: `${style.label}: ${idx.length}${shown < idx.length ? ` (${shown} with values)` : ''}` });
  }
  c.legend(entries, { x: c.w - 8, y: c.y1 });
  if (X.jitter || Y.jitter) {
    c.add('text', { x: c.w - 8, y: c.y1 + entries.length * 16 + 26, 'text-anchor': 'end', 'font-size': 10, fill: '#5c6670' },
      'repeated values jittered for visibility');
  }
  return { svg: c.svg, drawn };
}
