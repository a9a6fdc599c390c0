// Interactive time series (uPlot): the signals of the paper's Figures 6-10, the cable
// tensions, the adaptive estimates and the normalised constraint margins.
//
// Every plot shares the cursor, carries a vertical marker at the replay time, and a click
// moves the replay there.
import uPlot from 'uplot';
import { BOUND_COLOR, PAYLOAD_COLOR, uavColor } from './data.js';

const UAV_DASH = [6, 4];

function line(label, values, stroke, opts = {}) {
  return { label, values, stroke, width: opts.width || 1.5, dash: opts.dash };
}

/// True when every listed column equals the first one (then one bound line stands for all).
function allEqual(data, names) {
  const first = data.col(names[0]);
  for (const n of names.slice(1)) {
    const c = data.col(n);
    if (!c) return false;
    for (let k = 0; k < c.length; k += Math.max(1, c.length >> 5)) if (c[k] !== first[k]) return false;
  }
  return true;
}

function negate(values) { return values.map((v) => (v === null ? null : -v)); }

/// Per-sample maximum of several series (nulls skipped).
function maxOf(arrays, n) {
  const out = new Array(n).fill(null);
  for (const a of arrays) {
    for (let k = 0; k < n; ++k) {
      const v = a[k];
      if (v !== null && v !== undefined && Number.isFinite(v) && (out[k] === null || v > out[k])) out[k] = v;
    }
  }
  return out;
}

function ratio(num, den) {
  return num.map((v, k) => (v === null || den[k] === null || den[k] === 0 ? null : v / den[k]));
}

/// Normalised margins per family, max over members (eqs. (11)-(13) written as d/Ω < 1).
export function normalisedMargins(data) {
  const n = data.n;
  const out = {};
  if (data.has('deL') && data.has('OmegaL')) out.payload = ratio(data.col('deL'), data.col('OmegaL'));
  const uav = [];
  for (let i = 1; i <= data.numUavs; ++i) {
    if (data.has(`de${i}`) && data.has(`Omega${i}`)) uav.push(ratio(data.col(`de${i}`), data.col(`Omega${i}`)));
  }
  if (uav.length) out.uav = maxOf(uav, n);
  const sep = [];
  for (const [i, j] of data.pairs) {
    const d = data.col(`de${i}_${j}`), h = data.col(`OmegaH${i}_${j}`), w = data.col(`OmegaW${i}_${j}`);
    if (!h || !w) continue;
    sep.push(ratio(d, h));               // upper side: d_eij / Omega_Hij
    sep.push(ratio(negate(d), w));       // lower side: -d_eij / Omega_Wij
  }
  if (sep.length) out.separation = maxOf(sep, n);
  return out;
}

/// The list of plots this run can show, built from the columns present.
export function plotSpecs(data) {
  const N = data.numUavs;
  const specs = [];
  const uavs = [...Array(N).keys()].map((k) => k + 1);
  const add = (id, title, ylabel, series) => {
    const s = series.filter((x) => x.values);
    if (s.length) specs.push({ id, title, ylabel, series: s });
  };

  const m = normalisedMargins(data);
  const one = data.t.map(() => 1);
  add('margins', 'Normalised margins, max over members (1 = on the bound)', 'd / Ω [-]', [
    line('payload d_eL/Ω_dHL', m.payload, PAYLOAD_COLOR, { width: 2 }),
    line('UAVs max_i d_ei/Ω_dHi', m.uav, '#1f77b4', { width: 2 }),
    line('pairs max_ij max(d_eij/Ω_Hij, −d_eij/Ω_Wij)', m.separation, '#2ca02c', { width: 2 }),
    line('bound', one, BOUND_COLOR, { dash: [4, 4] }),
  ]);

  add('fig6-payload', 'Fig. 6: payload LOS tracking error d_eL with Ω_dHL', 'distance [m]', [
    line('d_eL', data.col('deL'), PAYLOAD_COLOR, { width: 2 }),
    line('Ω_dHL', data.col('OmegaL'), BOUND_COLOR, { dash: [4, 4] }),
  ]);

  const omegaI = uavs.map((i) => `Omega${i}`).filter((c) => data.has(c));
  const sharedOmega = omegaI.length > 0 && allEqual(data, omegaI);
  add('fig6-uav', 'Fig. 6: UAV LOS tracking errors d_ei with Ω_dHi', 'distance [m]', [
    ...uavs.map((i) => line(`d_e${i}`, data.col(`de${i}`), uavColor(i))),
    ...(sharedOmega ? [line('Ω_dHi', data.col(omegaI[0]), BOUND_COLOR, { dash: [4, 4] })]
      : uavs.map((i) => line(`Ω_dH${i}`, data.col(`Omega${i}`), uavColor(i), { dash: [4, 4] }))),
  ]);

  // Every pair for a small team; for a large one (N(N-1)/2 > 24 pairs) their envelope.
  const pairCols = data.pairs.map(([i, j]) => data.col(`de${i}_${j}`));
  const pairSeries = data.pairs.length <= 24
    ? data.pairs.map(([i, j], k) => line(`d_e${i}${j}`, pairCols[k], uavColor(k + 1)))
    : [line('max_ij d_eij', maxOf(pairCols, data.n), '#1f77b4'),
      line('min_ij d_eij', negate(maxOf(pairCols.map(negate), data.n)), '#ff7f0e')];
  const hNames = data.pairs.map(([i, j]) => `OmegaH${i}_${j}`).filter((c) => data.has(c));
  const wNames = data.pairs.map(([i, j]) => `OmegaW${i}_${j}`).filter((c) => data.has(c));
  const bounds = [];
  if (hNames.length && allEqual(data, hNames) && wNames.length && allEqual(data, wNames)) {
    bounds.push(line('Ω_Hij', data.col(hNames[0]), BOUND_COLOR, { dash: [4, 4] }));
    bounds.push(line('−Ω_Wij', negate(data.col(wNames[0])), '#7030a0', { dash: [4, 4] }));
  } else {
    data.pairs.forEach(([i, j], k) => {
      if (data.has(`OmegaH${i}_${j}`)) bounds.push(line(`Ω_H${i}${j}`, data.col(`OmegaH${i}_${j}`), uavColor(k + 1), { dash: [4, 4] }));
      if (data.has(`OmegaW${i}_${j}`)) bounds.push(line(`−Ω_W${i}${j}`, negate(data.col(`OmegaW${i}_${j}`)), uavColor(k + 1), { dash: [2, 3] }));
    });
  }
  add('fig7', 'Fig. 7: inter-UAV distance errors d_eij between −Ω_Wij and Ω_Hij', 'distance [m]',
    [...pairSeries, ...bounds]);

  add('fig8-payload', 'Fig. 8: payload attitude Θ_L (dashed: Θ_dL)', 'angle [rad]', [
    line('φ_L', data.col('phiL'), '#1f77b4'), line('θ_L', data.col('thetaL'), '#ff7f0e'),
    line('ψ_L', data.col('psiL'), '#2ca02c'),
    line('φ_dL', data.col('phidL'), '#1f77b4', { dash: UAV_DASH }),
    line('θ_dL', data.col('thetadL'), '#ff7f0e', { dash: UAV_DASH }),
    line('ψ_dL', data.col('psidL'), '#2ca02c', { dash: UAV_DASH }),
  ]);
  for (const [ang, sym] of [['phi', 'φ'], ['theta', 'θ'], ['psi', 'ψ']]) {
    add(`fig8-${ang}`, `Fig. 8: UAV attitude ${sym}_i (dashed: ${sym}_di)`, 'angle [rad]', [
      ...uavs.map((i) => line(`${sym}_${i}`, data.col(`${ang}${i}`), uavColor(i))),
      ...uavs.map((i) => line(`${sym}_d${i}`, data.col(`${ang}d${i}`), uavColor(i), { dash: UAV_DASH, width: 1 })),
    ]);
  }

  const quads = data.scenario().quadrotors;
  const fm = Array.isArray(quads) ? quads.map((q) => q && q.max_thrust).filter((v) => typeof v === 'number') : [];
  const fmLines = [...new Set(fm)].map((v) => line(`F_M = ${v} N`, data.t.map(() => v), BOUND_COLOR, { dash: [4, 4] }));
  add('fig9', 'Fig. 9: thrust F_i (applied sat(F_i) solid, commanded F_i dashed)', 'thrust [N]', [
    ...uavs.map((i) => line(`sat(F_${i})`, data.col(`Fsat${i}`), uavColor(i))),
    ...uavs.map((i) => line(`F_${i}`, data.col(`F${i}`), uavColor(i), { dash: UAV_DASH, width: 1 })),
    ...fmLines,
  ]);
  for (const [ax, sym] of [['x', 'φ'], ['y', 'θ'], ['z', 'ψ']]) {
    add(`fig10-${ax}`, `Fig. 10: torque τ_${sym}i`, 'torque [N·m]',
      uavs.map((i) => line(`τ_${sym}${i}`, data.col(`tau${ax}${i}`), uavColor(i))));
  }

  add('tensions', 'Cable tensions T_i (solid) and desired tensions T_di = ‖t_di‖ (dashed)', 'tension [N]', [
    ...uavs.map((i) => line(`T_${i}`, data.col(`T${i}`), uavColor(i))),
    ...uavs.map((i) => line(`T_d${i}`, data.col(`Td${i}`), uavColor(i), { dash: UAV_DASH, width: 1 })),
  ]);

  add('estimates', 'Adaptive estimates', 'estimate [-]',
    data.hatColumns.map((c, k) => line(c, data.col(c), uavColor(k + 1))));

  // Disturbed runs only (the columns exist when the scenario has wind or sensing).
  add('wind', 'Wind at the payload (world frame)', 'wind [m/s]', [
    line('wind_x', data.col('wind_x'), '#1f77b4'), line('wind_y', data.col('wind_y'), '#ff7f0e'),
    line('wind_z', data.col('wind_z'), '#2ca02c'),
  ]);
  if (data.has('xL_meas')) {
    // Norm of measured − true over the named columns (angles wrapped to (−π, π]).
    const wrap = (d) => d - 2 * Math.PI * Math.round(d / (2 * Math.PI));
    const err = (names, angle = false) => {
      const cols = names.map((c) => [data.col(`${c}_meas`), data.col(c)]);
      if (cols.some(([a, b]) => !a || !b)) return null;
      return data.t.map((_, k) => Math.hypot(...cols.map(([a, b]) => (angle ? wrap(a[k] - b[k]) : a[k] - b[k]))));
    };
    const maxOver = (f) => maxOf(uavs.map(f).filter((v) => v), data.n);
    add('sensing-position', 'Sensing: measured − true position (norm; the controller sees the measured)', 'error [m]', [
      line('payload ‖p̃_L − p_L‖', err(['xL', 'yL', 'zL']), PAYLOAD_COLOR, { width: 2 }),
      line('UAVs max_i ‖p̃_i − p_i‖', maxOver((i) => err([`x${i}`, `y${i}`, `z${i}`])), '#1f77b4'),
    ]);
    add('sensing-attitude', 'Sensing: measured − true attitude and velocity (norms)', 'error [rad], [m/s]', [
      line('payload ‖Θ̃_L − Θ_L‖ [rad]', err(['phiL', 'thetaL', 'psiL'], true), PAYLOAD_COLOR, { width: 2 }),
      line('UAVs max_i ‖Θ̃_i − Θ_i‖ [rad]', maxOver((i) => err([`phi${i}`, `theta${i}`, `psi${i}`], true)), '#1f77b4'),
      line('payload ‖ṽ_L − v_L‖ [m/s]', err(['vxL', 'vyL', 'vzL']), '#ff7f0e', { dash: UAV_DASH }),
    ]);
  }

  return specs;
}

/// Schedules `fn` when the page is idle (at the latest after `timeout` ms), so that a plot is
/// drawn between two replay frames rather than inside one.
export const whenIdle = typeof window.requestIdleCallback === 'function'
  ? (fn, timeout) => window.requestIdleCallback(fn, { timeout })
  : (fn) => window.setTimeout(fn, 16);

/// Lays out every plot in `container` as a placeholder of its final size, and draws each one
/// (uPlot) once it comes near the viewport, one plot per idle slot, so that neither opening a
/// long run nor scrolling through the plots holds up the 3-D replay. Returns a controller with
/// setTime(t) (the replay-time marker), `count` and `built`.
export function renderPlots(container, data, onPick) {
  const specs = plotSpecs(data);
  const plots = [];
  const sync = uPlot.sync('cotrans');
  let time = data.n ? data.t[0] : 0;
  container.textContent = '';
  const width = () => Math.max(300, container.clientWidth - 8);

  const build = (spec, box) => {
    const opts = {
      title: spec.title,
      width: width(),
      height: 240,
      cursor: { sync: { key: sync.key }, drag: { x: true, y: false } },
      scales: { x: { time: false } },
      axes: [{ label: 'time t [s]' }, { label: spec.ylabel, size: 60 }],
      series: [{ label: 't [s]' }, ...spec.series.map((s) => ({
        label: s.label, stroke: s.stroke, width: s.width, dash: s.dash, spanGaps: false, points: { show: false },
      }))],
    };
    box.textContent = '';
    const u = new uPlot(opts, [data.t, ...spec.series.map((s) => s.values)], box);
    const marker = document.createElement('div');
    marker.className = 'tmarker';
    u.over.append(marker);
    u.over.addEventListener('click', () => {
      if (u.cursor.left >= 0 && onPick) onPick(u.posToVal(u.cursor.left, 'x'));
    });
    const p = { u, marker };
    plots.push(p);
    marker.style.left = `${u.valToPos(time, 'x')}px`;
    box.classList.remove('pending');
    // The range of the data drawn (finite values of every series), for a reader of the page
    // (and the browser test) to see what the plot holds without reading its canvas.
    let lo = Infinity, hi = -Infinity;
    for (const sr of spec.series) for (const v of sr.values) if (Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    box.dataset.yRange = `${lo},${hi}`;
    box.dataset.built = 'true';
  };

  // Boxes near the viewport wait here, in page order, and are drawn one per idle slot.
  const queue = [];
  let pumping = false;
  const pump = () => {
    const next = queue.shift();
    if (next) build(next.spec, next.box);
    if (queue.length) whenIdle(pump, 200); else pumping = false;
  };
  const pending = new Map();
  const io = new IntersectionObserver((entries) => {
    for (const e of entries) {
      if (!e.isIntersecting || !pending.has(e.target)) continue;
      queue.push({ spec: pending.get(e.target), box: e.target });
      pending.delete(e.target);
      io.unobserve(e.target);
    }
    if (queue.length && !pumping) { pumping = true; whenIdle(pump, 200); }
  }, { rootMargin: '600px 0px' });
  for (const spec of specs) {
    const box = document.createElement('div');
    box.className = 'plot pending';
    box.id = `plot-${spec.id}`;
    box.append(Object.assign(document.createElement('div'), { className: 'plot-title', textContent: spec.title }),
      Object.assign(document.createElement('div'), { className: 'plot-wait', textContent: 'drawn when scrolled into view…' }));
    container.append(box);
    pending.set(box, spec);
    io.observe(box);
  }

  const ro = new ResizeObserver(() => {
    const w = width();
    for (const p of plots) if (Math.abs(p.u.width - w) > 2) p.u.setSize({ width: w, height: 240 });
  });
  ro.observe(container);
  return {
    count: specs.length,
    get built() { return plots.length; },
    setTime(t) {
      time = t;
      for (const p of plots) p.marker.style.left = `${p.u.valToPos(t, 'x')}px`;
    },
  };
}
