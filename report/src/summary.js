// The summary section: verdict, per-family constraint table, errors, actuation, provenance.
//
// summary.json is read defensively: a missing key shows "n/a", unknown keys are still shown
// (section "Other"). Every cell that shows a value from summary.json carries
// data-key="<dotted path>" so that the browser test can compare it with the file.
import { formatValue, getPath } from './data.js';
import { el } from './dom.js';

const FAMILIES = [
  ['payload', 'Payload tracking', 'd_eL < Ω_dHL (11)'],
  ['uav', 'UAV tracking', 'd_ei < Ω_dHi (12)'],
  ['separation', 'Inter-UAV separation', '−Ω_Wij < d_eij < Ω_Hij (13)'],
];
// Top-level keys shown in a dedicated section (the rest goes to "Other").
const KNOWN = new Set(['schema_version', 'scenario_name', 'constraints_held', 'completed',
  'first_violation', 'families', 'errors', 'final', 'last_10s', 'thrust', 'cables', 'min_tension',
  'slack_events', 'deadlock_events', 'rotor_clamped', 'numerical_failure', 'simulated_time',
  'wall_time', 'real_time_factor', 'steps', 'provenance']);

/// The first of several candidate paths present in the summary (schema variants), else the first.
function pick(summary, ...paths) {
  return paths.find((p) => getPath(summary, p) !== undefined) || paths[0];
}

/// A table cell showing summary value `path`.
function valueCell(summary, path, unit = '') {
  const v = getPath(summary, path);
  const td = el('td', { 'data-key': path, class: 'num' }, formatValue(v));
  if (unit && v !== null && v !== undefined) td.append(el('span', { class: 'unit' }, ` ${unit}`));
  return td;
}

function heldCell(summary, path) {
  const v = getPath(summary, path);
  const cls = v === true ? 'pass' : v === false ? 'fail' : 'na';
  const text = v === true ? 'held' : v === false ? 'violated' : 'n/a';
  return el('td', { 'data-key': path, 'data-bool': String(v), class: cls }, text);
}

function section(title, ...content) {
  return el('section', { class: 'summary-block' }, el('h3', {}, title), ...content);
}

function table(headers, rows) {
  const t = el('table', { class: 'summary-table' });
  if (headers) t.append(el('thead', {}, el('tr', {}, ...headers.map((h) => el('th', {}, h)))));
  const tb = el('tbody');
  for (const r of rows) tb.append(r);
  t.append(tb);
  return t;
}

/// Flattens an object into [path, value] leaves (arrays of scalars are leaves).
function leaves(obj, prefix) {
  const out = [];
  if (obj === null || typeof obj !== 'object' ||
      (Array.isArray(obj) && obj.every((x) => x === null || typeof x !== 'object'))) {
    out.push([prefix, obj]);
    return out;
  }
  for (const [k, v] of Object.entries(obj)) out.push(...leaves(v, prefix ? `${prefix}.${k}` : k));
  return out;
}

const VARIANTS = {
  corrected: 'the corrected design (docs/paper-notes.md)',
  printed: 'Section IV exactly as printed in the paper',
};

/// The corrections C1-C9 switched off (use_Ck = 0) in a corrected run, e.g. ['C3', 'C7'].
function correctionsOff(controller) {
  if (!controller || typeof controller !== 'object') return [];
  return Object.keys(controller).filter((k) => /^use_C\d+$/.test(k) && Number(controller[k]) === 0)
    .map((k) => k.slice(4)).sort((a, b) => Number(a.slice(1)) - Number(b.slice(1)));
}

/// "Controller: corrected (the corrected design (docs/paper-notes.md))", with the switched-off
/// corrections.
function controllerLine(s) {
  const path = 'provenance.scenario.controller.variant';
  const variant = getPath(s, path);
  const line = el('div', { class: 'controller' }, 'Controller: ');
  if (variant === undefined || variant === null) {
    line.append('n/a (the summary does not hold the resolved scenario)');
    return line;
  }
  line.append(el('span', { 'data-key': path, class: 'variant' }, formatValue(variant)));
  if (VARIANTS[variant]) line.append(` — ${VARIANTS[variant]}`);
  const off = variant === 'corrected' ? correctionsOff(getPath(s, 'provenance.scenario.controller')) : [];
  if (off.length) line.append(`, with ${off.join(', ')} switched off (the printed equation instead)`);
  return line;
}

/// One line for the page header: the verdict, the first violation and the controller variant.
export function verdictLine(s) {
  if (!s) return { text: 'summary.json was not found: no verdict', cls: 'na' };
  const held = s.constraints_held;
  const parts = [held === true ? 'All constraints held' : held === false ? 'A constraint was violated' : 'Verdict n/a'];
  const fv = s.first_violation;
  if (fv && typeof fv === 'object') {
    parts[0] += ` (first: ${formatValue(fv.family)} ${formatValue(fv.indices)} at t = ${formatValue(fv.time)} s)`;
  }
  if (s.numerical_failure && typeof s.numerical_failure === 'object') {
    parts.push(`numerical failure at t = ${formatValue(s.numerical_failure.time)} s`);
  }
  const variant = getPath(s, 'provenance.scenario.controller.variant');
  if (typeof variant === 'string') {
    const off = variant === 'corrected' ? correctionsOff(getPath(s, 'provenance.scenario.controller')) : [];
    parts.push(`${variant} controller${off.length ? ` (${off.join(', ')} off)` : ''}`);
  }
  if (typeof s.simulated_time === 'number') parts.push(`${formatValue(s.simulated_time)} s simulated`);
  return { text: parts.join(' · '), cls: held === true ? 'pass' : held === false ? 'fail' : 'na' };
}

export function renderSummary(container, data) {
  const s = data.summary;
  container.textContent = '';
  if (!s) {
    container.append(el('p', { class: 'fail' }, 'summary.json was not found or could not be read.'));
    return;
  }

  // Verdict.
  const held = s.constraints_held;
  const banner = el('div', { class: `verdict ${held === true ? 'pass' : held === false ? 'fail' : 'na'}` });
  banner.append(el('span', { 'data-key': 'constraints_held', 'data-bool': String(held) },
    held === true ? 'All constraints held' : held === false ? 'A constraint was violated' : 'Verdict n/a'));
  const fv = s.first_violation;
  if (fv && typeof fv === 'object') {
    banner.append(' — first violation: ', el('span', { 'data-key': 'first_violation.family' }, formatValue(fv.family)),
      ' ', el('span', { 'data-key': 'first_violation.indices' }, formatValue(fv.indices)),
      ' at t = ', el('span', { 'data-key': 'first_violation.time' }, formatValue(fv.time)), ' s');
    if (fv.ratio !== undefined) banner.append(' (d/Ω = ', el('span', { 'data-key': 'first_violation.ratio' }, formatValue(fv.ratio)), ')');
  }
  const nf = s.numerical_failure;
  if (nf && typeof nf === 'object') {
    banner.append(el('div', { class: 'fail' }, 'Numerical failure at t = ',
      el('span', { 'data-key': 'numerical_failure.time' }, formatValue(nf.time)), ' s: ',
      el('span', { 'data-key': 'numerical_failure.message' }, formatValue(nf.message))));
  }
  if (s.completed === false && !(fv && typeof fv === 'object') && !(nf && typeof nf === 'object')) {
    banner.append(el('div', {}, 'The run stopped before its end time.'));
  }
  banner.append(controllerLine(s));
  container.append(banner);

  // Constraint families.
  const famRows = FAMILIES.map(([key, name, law]) => el('tr', {},
    el('td', {}, name), el('td', { class: 'law' }, law),
    heldCell(s, `families.${key}.held`),
    valueCell(s, `families.${key}.worst_ratio`),
    valueCell(s, `families.${key}.worst_time`, 's'),
    valueCell(s, `families.${key}.worst_indices`)));
  container.append(section('Constraints (worst ratio d/Ω over every integration step; < 1 means held)',
    table(['family', 'constraint', 'result', 'worst d/Ω', 'at t', 'which'], famRows)));

  // Errors: per signal its final value, maximum and maximum over the last 10 s.
  if (s.errors && typeof s.errors === 'object') {
    const rows = Object.keys(s.errors).map((k) => el('tr', {}, el('td', {}, k),
      valueCell(s, `errors.${k}.final`), valueCell(s, `errors.${k}.max`), valueCell(s, `errors.${k}.last_10s_max`)));
    container.append(section('Tracking and attitude errors [m, rad]',
      table(['signal', 'final', 'max', 'max over last 10 s'], rows)));
  } else {
    const fin = (s.final && typeof s.final === 'object') ? s.final : {};
    const last = (s.last_10s && typeof s.last_10s === 'object') ? s.last_10s : {};
    const keys = [...new Set([...Object.keys(fin), ...Object.keys(last)])];
    if (keys.length) {
      const rows = keys.map((k) => el('tr', {}, el('td', {}, k),
        valueCell(s, `final.${k}`), valueCell(s, `last_10s.${k}`)));
      container.append(section('Tracking and attitude errors [m, rad]',
        table(['signal', 'final', 'max over last 10 s'], rows)));
    }
  }

  // Actuation and cables.
  const act = [
    ['max commanded thrust F_i', 'thrust.max_commanded', 'N'],
    ['min commanded thrust F_i', 'thrust.min_commanded', 'N'],
    ['max applied thrust sat(F_i)', 'thrust.max_applied', 'N'],
    ['time saturated', 'thrust.time_saturated', 's'],
    ['min tension T_i', pick(s, 'cables.min_tension', 'min_tension'), 'N'],
    ['slack events', pick(s, 'cables.slack_events', 'slack_events'), ''],
    ['taut events', 'cables.taut_events', ''],
    ['deadlock events (Remark 4)', 'deadlock_events', ''],
    ['rotor speed clamped', 'rotor_clamped', ''],
  ].filter(([, path], k) => k < 6 || k === 7 || getPath(s, path) !== undefined);
  container.append(section('Actuation and cables',
    table(null, act.map(([name, path, unit]) => el('tr', {}, el('td', {}, name), valueCell(s, path, unit))))));

  // Run.
  const rtfCell = typeof s.real_time_factor === 'number' ? valueCell(s, 'real_time_factor', '×')
    : el('td', { class: 'num' }, (typeof s.simulated_time === 'number' && typeof s.wall_time === 'number' && s.wall_time > 0)
      ? `${formatValue(s.simulated_time / s.wall_time)} ×` : 'n/a');
  const runRows = [
    el('tr', {}, el('td', {}, 'scenario'), valueCell(s, pick(s, 'scenario_name', 'provenance.name'))),
    el('tr', {}, el('td', {}, 'scenario file'), valueCell(s, 'provenance.source')),
    el('tr', {}, el('td', {}, 'controller variant'), valueCell(s, 'provenance.scenario.controller.variant')),
    el('tr', {}, el('td', {}, 'simulation mode'), valueCell(s, 'provenance.scenario.simulation.mode')),
    el('tr', {}, el('td', {}, 'completed'), valueCell(s, 'completed')),
    el('tr', {}, el('td', {}, 'simulated time'), valueCell(s, 'simulated_time', 's')),
    el('tr', {}, el('td', {}, 'wall time'), valueCell(s, 'wall_time', 's')),
    el('tr', {}, el('td', {}, 'real-time factor'), rtfCell),
    el('tr', {}, el('td', {}, 'control steps'), valueCell(s, 'steps.control')),
    el('tr', {}, el('td', {}, 'integration steps'), valueCell(s, 'steps.integration')),
    el('tr', {}, el('td', {}, 'cotrans version'), valueCell(s, 'provenance.version')),
    el('tr', {}, el('td', {}, 'commit'), valueCell(s, 'provenance.commit')),
    el('tr', {}, el('td', {}, 'summary schema'), valueCell(s, 'schema_version')),
    el('tr', {}, el('td', {}, 'samples shown / in the log'),
      el('td', { class: 'num' }, `${data.n} / ${getPath(data.raw, 'decimation.source_rows') ?? 'n/a'}`)),
  ];
  container.append(section('Run', table(null, runRows)));
  const warnings = getPath(s, 'provenance.warnings');
  if (Array.isArray(warnings) && warnings.length) {
    container.append(section('Scenario warnings', el('ul', {}, ...warnings.map((w) => el('li', {}, String(w))))));
  }

  // Anything else the summary holds.
  const other = [];
  for (const [k, v] of Object.entries(s)) {
    if (KNOWN.has(k)) continue;
    for (const [path] of leaves(v, k)) other.push(el('tr', {}, el('td', {}, path), valueCell(s, path)));
  }
  if (other.length) container.append(section('Other', table(null, other)));

  // The scenario itself.
  const scen = getPath(s, 'provenance.scenario');
  const det = el('details', { class: 'scenario' }, el('summary', {}, 'Scenario (resolved, as run)'),
    el('pre', {}, scen === undefined ? 'n/a' : JSON.stringify(scen, null, 2)));
  container.append(det);
}
