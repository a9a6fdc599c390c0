// Access to the sweep data inlined into sweep.html by src/io/sweep_report.cc (format in
// src/io/sweep_report.h): summary.json verbatim and members.csv column by column, rows
// sorted by member. Every lookup is by column name and tolerates missing columns.
import { inlinedJson } from './dom.js';

export const FAMILIES = ['payload', 'uav', 'separation'];

/// Verdicts in drawing order (the common one first, so that the rare ones are drawn on top),
/// with colour-blind-safe colours (Okabe-Ito) and the words the page uses.
export const VERDICTS = [
  { key: 'held', color: '#009e73', label: 'held' },
  { key: 'crossed', color: '#d55e00', label: 'crossed a constraint' },
  { key: 'failed', color: '#000000', label: 'numerical failure' },
  { key: 'refused', color: '#e69f00', label: 'refused start' },
  { key: 'infeasible', color: '#cc79a7', label: 'infeasible' },
];
export const OTHER_VERDICT = { key: 'other', color: '#999999', label: 'other' };
export function verdictStyle(v) { return VERDICTS.find((x) => x.key === v) || OTHER_VERDICT; }

export function loadSweepData() {
  return new SweepData(inlinedJson('sweep'));
}

export class SweepData {
  constructor(raw) {
    this.raw = raw;
    this.summary = raw.summary || {};
    const m = raw.members || {};
    this.n = m.rows || 0;
    this.columns = m.columns || [];
    this.numeric = m.numeric || {};
    this.text = m.text || {};
    this.partialLastLine = !!m.partial_last_line;
    this.cache = new Map();
    const member = this.num('member') || [];
    this.rowOf = new Map();
    member.forEach((k, r) => this.rowOf.set(k, r));
  }

  has(name) { return name in this.numeric || name in this.text; }
  isNumeric(name) { return name in this.numeric; }
  /// A numeric column (null for empty cells), or null when absent or not numeric.
  num(name) { return this.numeric[name] || null; }
  /// A column as strings ('' for empty cells), numeric ones included.
  str(name) {
    if (this.cache.has(name)) return this.cache.get(name);
    let out = null;
    const t = this.text[name];
    if (t) out = t.codes.map((c) => t.values[c]);
    else if (this.numeric[name]) out = this.numeric[name].map((v) => (v === null ? '' : String(v)));
    this.cache.set(name, out);
    return out;
  }

  verdicts() { return this.str('verdict') || new Array(this.n).fill(''); }

  /// The worst ratio over every family of each member (null where no family has a value).
  worstOverall() {
    if (this.cache.has('#worst')) return this.cache.get('#worst');
    const cols = FAMILIES.map((f) => this.num(`worst_ratio_${f}`)).filter(Boolean);
    const out = new Array(this.n).fill(null);
    for (const c of cols) {
      for (let r = 0; r < this.n; ++r) if (c[r] !== null && (out[r] === null || c[r] > out[r])) out[r] = c[r];
    }
    this.cache.set('#worst', cols.length ? out : null);
    return this.cache.get('#worst');
  }

  /// Columns holding the drawn factors, in the summary's order (those present in the CSV).
  factorColumns() {
    const f = Array.isArray(this.summary.factors) ? this.summary.factors : [];
    const cols = [];
    const add = (c) => { if (typeof c === 'string' && this.has(c) && !cols.includes(c)) cols.push(c); };
    for (const x of f) {
      if (!x) continue;
      // A vector-valued draw has one column per element (columns: [key[0], key[1], ...]).
      if (Array.isArray(x.columns)) x.columns.forEach(add);
      const c = x.column || x.key;
      add(c);
      for (let k = 0; typeof c === 'string' && this.has(`${c}[${k}]`); ++k) add(`${c}[${k}]`);
    }
    return cols;
  }
}

/// Display of a number: 4 significant digits (integers whole), '' for null, ±inf spelled out.
export function fmtNum(v, digits = 4) {
  if (v === null || v === undefined || v === '') return '';
  if (typeof v !== 'number') return String(v);
  if (v === Infinity) return '∞';
  if (v === -Infinity) return '−∞';
  if (Number.isInteger(v) && Math.abs(v) < 1e15) return String(v);
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return v.toExponential(digits - 1).replace('e+', 'e');
  return String(Number(v.toPrecision(digits)));
}

/// A rate in [0, 1] as a percentage with `decimals` digits after the point ("99.5").
export function fmtPct(r, decimals = 1) {
  return typeof r === 'number' && Number.isFinite(r) ? (100 * r).toFixed(decimals) : 'n/a';
}
