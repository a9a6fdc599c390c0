// Small static SVG charts for the sweep page: axes with round ticks, then bars, whiskers and
// points drawn in data coordinates. SVG rather than canvas because a figure here is a few
// dozen shapes (the scatter's thousands of points are one path per colour), stays sharp at any
// zoom and prints as vectors; each figure can be saved as an .svg file for a paper.

const NS = 'http://www.w3.org/2000/svg';
const FONT = 'system-ui, -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif';

export function svgEl(tag, attrs = {}, text) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== undefined && v !== null) e.setAttribute(k, String(v));
  if (text !== undefined) e.textContent = text;
  return e;
}

/// About `count` round tick values covering [lo, hi] (1, 2, 2.5, 5 x 10^k steps).
export function niceTicks(lo, hi, count = 5) {
  if (!Number.isFinite(lo) || !Number.isFinite(hi)) return [];
  if (hi <= lo) return [lo];
  const raw = (hi - lo) / Math.max(1, count);
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw) || 10 * mag;
  const out = [];
  for (let v = Math.ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) {
    out.push(Math.abs(v) < step * 1e-9 ? 0 : Number(v.toPrecision(12)));
  }
  return out;
}

/// Tick label: up to 4 significant digits, exponent form for very large or small values.
export function tickLabel(v) {
  const a = Math.abs(v);
  if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(1).replace('e+', 'e');
  return String(Number(v.toPrecision(4)));
}

/// One chart: a fixed coordinate box (viewBox width x height) scaled to its container.
export class Chart {
  constructor({ width = 460, height = 300, margin = {}, title = '', xlabel = '', ylabel = '' } = {}) {
    this.w = width;
    this.h = height;
    this.m = { l: 58, r: 14, t: title ? 30 : 12, b: 46, ...margin };
    this.x0 = this.m.l;
    this.x1 = width - this.m.r;
    this.y0 = height - this.m.b;  // bottom
    this.y1 = this.m.t;           // top
    this.svg = svgEl('svg', { xmlns: NS, viewBox: `0 0 ${width} ${height}`, width: '100%', role: 'img',
      'font-family': FONT, 'font-size': 12, fill: '#1d232a' });
    this.svg.append(svgEl('rect', { x: 0, y: 0, width, height, fill: '#ffffff' }));
    if (title) this.svg.append(svgEl('text', { class: 'title', x: width / 2, y: 18, 'text-anchor': 'middle', 'font-size': 14, 'font-weight': 600 }, title));
    this.xlabel = xlabel;
    this.ylabel = ylabel;
    this.band = null;
    this.setX(0, 1);
    this.setY(0, 1);
  }

  setX(lo, hi) { this.xlo = lo; this.xhi = hi > lo ? hi : lo + 1; this.band = null; }
  setY(lo, hi) { this.ylo = lo; this.yhi = hi > lo ? hi : lo + 1; }
  /// A categorical x axis: one band per label.
  setBands(labels) { this.band = labels; this.xlo = -0.5; this.xhi = labels.length - 0.5; }
  bandWidth() { return (this.x1 - this.x0) / Math.max(1, this.band ? this.band.length : 1); }

  sx(v) { return this.x0 + (v - this.xlo) / (this.xhi - this.xlo) * (this.x1 - this.x0); }
  sy(v) { return this.y0 - (v - this.ylo) / (this.yhi - this.ylo) * (this.y0 - this.y1); }

  add(tag, attrs, text) { const e = svgEl(tag, attrs, text); this.svg.append(e); return e; }

  /// Grid, ticks, tick labels and axis titles. yfmt/xfmt format tick values.
  axes({ xticks, yticks, xfmt = tickLabel, yfmt = tickLabel, rotate = false } = {}) {
    const g = svgEl('g', { class: 'axes', 'font-size': 11, fill: '#4a535c' });
    const yt = yticks || niceTicks(this.ylo, this.yhi, 5);
    for (const v of yt) {
      const y = this.sy(v);
      g.append(svgEl('line', { x1: this.x0, x2: this.x1, y1: y, y2: y, stroke: '#e3e7eb', 'stroke-width': 1 }));
      g.append(svgEl('text', { x: this.x0 - 6, y: y + 4, 'text-anchor': 'end' }, yfmt(v)));
    }
    if (this.band) {
      const step = Math.max(1, Math.ceil(this.band.length * 34 / (this.x1 - this.x0) / (rotate ? 0.5 : 1)));
      this.band.forEach((label, k) => {
        if (k % step) return;
        const x = this.sx(k);
        const t = svgEl('text', rotate
          ? { x, y: this.y0 + 12, 'text-anchor': 'end', transform: `rotate(-35 ${x} ${this.y0 + 12})` }
          : { x, y: this.y0 + 15, 'text-anchor': 'middle' }, label);
        g.append(t);
      });
    } else {
      for (const v of xticks || niceTicks(this.xlo, this.xhi, Math.max(3, Math.round((this.x1 - this.x0) / 80)))) {
        const x = this.sx(v);
        g.append(svgEl('line', { x1: x, x2: x, y1: this.y0, y2: this.y0 + 4, stroke: '#4a535c' }));
        g.append(svgEl('text', { x, y: this.y0 + 16, 'text-anchor': 'middle' }, xfmt(v)));
      }
    }
    g.append(svgEl('line', { x1: this.x0, x2: this.x1, y1: this.y0, y2: this.y0, stroke: '#4a535c' }));
    g.append(svgEl('line', { x1: this.x0, x2: this.x0, y1: this.y0, y2: this.y1, stroke: '#4a535c' }));
    if (this.xlabel) {
      g.append(svgEl('text', { x: (this.x0 + this.x1) / 2, y: this.h - 8, 'text-anchor': 'middle', 'font-size': 12, fill: '#1d232a' }, this.xlabel));
    }
    if (this.ylabel) {
      const cy = (this.y0 + this.y1) / 2;
      g.append(svgEl('text', { x: 14, y: cy, 'text-anchor': 'middle', 'font-size': 12, fill: '#1d232a', transform: `rotate(-90 14 ${cy})` }, this.ylabel));
    }
    this.svg.insertBefore(g, this.svg.children[1] || null);
    return g;
  }

  /// A rectangle between data coordinates (xa, ya) and (xb, yb).
  rect(xa, ya, xb, yb, attrs = {}) {
    const x = Math.min(this.sx(xa), this.sx(xb)), y = Math.min(this.sy(ya), this.sy(yb));
    return this.add('rect', { x, y, width: Math.abs(this.sx(xb) - this.sx(xa)), height: Math.abs(this.sy(yb) - this.sy(ya)), ...attrs });
  }

  /// A vertical interval [lo, hi] at x with caps `cap` px wide.
  whisker(x, lo, hi, attrs = {}, cap = 8) {
    const px = this.sx(x), a = this.sy(lo), b = this.sy(hi);
    return this.add('path', { d: `M${px},${a}V${b}M${px - cap / 2},${a}h${cap}M${px - cap / 2},${b}h${cap}`, fill: 'none', ...attrs });
  }

  hline(y, attrs = {}) { return this.add('line', { x1: this.x0, x2: this.x1, y1: this.sy(y), y2: this.sy(y), ...attrs }); }
  vline(x, attrs = {}) { return this.add('line', { x1: this.sx(x), x2: this.sx(x), y1: this.y0, y2: this.y1, ...attrs }); }

  /// Points (xs[k], ys[k]) for the indices `idx`, as one path of round dots (cheap for 10^4).
  dots(xs, ys, idx, color, size = 4.5) {
    const parts = [];
    const ax = (this.x1 - this.x0) / (this.xhi - this.xlo), ay = (this.y0 - this.y1) / (this.yhi - this.ylo);
    for (const k of idx) {
      const x = this.x0 + (xs[k] - this.xlo) * ax, y = this.y0 - (ys[k] - this.ylo) * ay;
      if (Number.isFinite(x) && Number.isFinite(y)) parts.push(`M${Math.round(x * 10) / 10},${Math.round(y * 10) / 10}h0`);
    }
    return this.add('path', { d: parts.join(''), stroke: color, 'stroke-width': size, 'stroke-linecap': 'round', fill: 'none', 'stroke-opacity': 0.75 });
  }

  /// A legend box at the top right: entries [{color, label, kind: 'box'|'dot'|'line'|'dash'}].
  legend(entries, { x = this.x1 - 8, y = this.y1 + 6 } = {}) {
    const g = svgEl('g', { 'font-size': 11 });
    const width = Math.max(...entries.map((e) => e.label.length)) * 6.2 + 30;
    g.append(svgEl('rect', { x: x - width, y, width, height: entries.length * 16 + 6, fill: '#ffffff', 'fill-opacity': 0.85, stroke: '#d5dbe1', rx: 3 }));
    entries.forEach((e, k) => {
      const cy = y + 12 + 16 * k, lx = x - width + 8;
      if (e.kind === 'dot') g.append(svgEl('circle', { cx: lx + 6, cy, r: 3.5, fill: e.color }));
      else if (e.kind === 'line' || e.kind === 'dash') g.append(svgEl('line', { x1: lx, x2: lx + 12, y1: cy, y2: cy, stroke: e.color, 'stroke-width': 2, 'stroke-dasharray': e.kind === 'dash' ? '4 3' : null }));
      else g.append(svgEl('rect', { x: lx, y: cy - 5, width: 12, height: 10, fill: e.color, 'fill-opacity': e.opacity ?? 1 }));
      g.append(svgEl('text', { x: lx + 18, y: cy + 4 }, e.label));
    });
    this.svg.append(g);
    return g;
  }
}

/// A one-line legend centred at height y (above the plot area): entries as for legend().
export function legendRow(chart, entries, y) {
  const g = svgEl('g', { 'font-size': 11, fill: '#4a535c' });
  const widths = entries.map((e) => e.label.length * 5.9 + 34);
  let x = (chart.w - widths.reduce((a, b) => a + b, 0)) / 2;
  entries.forEach((e, k) => {
    if (e.kind === 'dash') g.append(svgEl('line', { x1: x, x2: x + 14, y1: y, y2: y, stroke: e.color, 'stroke-width': 1.6, 'stroke-dasharray': '4 3' }));
    else g.append(svgEl('rect', { x, y: y - 5, width: 14, height: 10, fill: e.color, 'fill-opacity': e.opacity ?? 1 }));
    g.append(svgEl('text', { x: x + 19, y: y + 4 }, e.label));
    x += widths[k];
  });
  chart.svg.append(g);
  return g;
}

/// The SVG text of a chart, standalone (for a download).
export function svgText(svg) {
  return `<?xml version="1.0" encoding="UTF-8"?>\n${new XMLSerializer().serializeToString(svg)}\n`;
}
