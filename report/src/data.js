// Access to the run data inlined into report.html by src/io/report.cc.
//
// The page carries one JSON object in <script id="cotrans-data" type="application/json">:
//   { format: "cotrans-report-data", version, summary (summary.json verbatim, or null),
//     columns: [CSV header names, in order], series: { name: [values...] } (decimated for
//     display; null where the CSV had a non-finite value), decimation: {stride, source_rows,
//     shown_rows}, run_dir }.
// The CSV header is the source of truth: every lookup here is by name and tolerates missing
// and extra columns.
import { inlinedJson } from './dom.js';

export function loadRunData() {
  return new RunData(inlinedJson('report'));
}

export class RunData {
  constructor(raw) {
    this.raw = raw;
    this.summary = raw.summary || null;
    this.columns = raw.columns || Object.keys(raw.series || {});
    this.series = raw.series || {};
    this.t = this.col('t') || [];
    this.n = this.t.length;
    this.numUavs = countIndexed(this.series, (i) => `x${i}`);
    this.pairs = [];
    for (let i = 1; i <= this.numUavs; ++i) {
      for (let j = i + 1; j <= this.numUavs; ++j) {
        if (this.has(`de${i}_${j}`)) this.pairs.push([i, j]);
      }
    }
    // Adaptive estimates: every column after the pair block whose name contains "hat".
    this.hatColumns = this.columns.filter((c) => c.includes('hat'));
  }

  has(name) { return Object.prototype.hasOwnProperty.call(this.series, name); }
  col(name) { return this.has(name) ? this.series[name] : null; }

  /// The resolved scenario from summary.json provenance, or {}.
  scenario() {
    return (this.summary && this.summary.provenance && this.summary.provenance.scenario) || {};
  }

  /// Sample index at or before time t (binary search; t is increasing).
  indexAt(time) {
    const t = this.t;
    if (!t.length) return 0;
    let lo = 0, hi = t.length - 1;
    if (time <= t[0]) return 0;
    if (time >= t[hi]) return hi;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (t[mid] <= time) lo = mid; else hi = mid;
    }
    return lo;
  }
}

function countIndexed(series, nameOf) {
  let n = 0;
  while (Object.prototype.hasOwnProperty.call(series, nameOf(n + 1))) ++n;
  return n;
}

/// Reads a dotted path ("families.payload.worst_ratio", "final.d_ei.0") from an object.
export function getPath(obj, path) {
  let v = obj;
  for (const key of path.split('.')) {
    if (v === null || v === undefined || typeof v !== 'object') return undefined;
    v = v[key];
  }
  return v;
}

/// Display format of a summary value: numbers to 6 significant digits, "n/a" when missing.
export function formatValue(v) {
  if (v === null || v === undefined) return 'n/a';
  if (typeof v === 'boolean') return v ? 'yes' : 'no';
  if (typeof v === 'number') {
    if (!Number.isFinite(v)) return String(v);
    if (Number.isInteger(v) && Math.abs(v) < 1e15) return String(v);
    return String(Number(v.toPrecision(6)));
  }
  if (Array.isArray(v)) return v.length ? v.map(formatValue).join(', ') : 'none';
  if (typeof v === 'object') return JSON.stringify(v);
  return String(v);
}

/// One colour per UAV (1-based), and fixed colours for the payload and bounds.
const PALETTE = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2',
  '#7f7f7f', '#bcbd22', '#17becf'];
export function uavColor(i) { return PALETTE[(i - 1) % PALETTE.length]; }
export const PAYLOAD_COLOR = '#222222';
export const BOUND_COLOR = '#c00000';
