// DOM helpers shared by the run report and the sweep page.

/// el('td', {class: 'num', 'data-key': 'a.b'}, 'text', childNode, ...): an element with
/// attributes and children (strings become text nodes).
export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v; else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}

/// The JSON object that the C++ writer inlined into <script id="cotrans-data">; `what` names
/// the data in errors ("report", "sweep").
export function inlinedJson(what) {
  const e = document.getElementById('cotrans-data');
  if (!e) throw new Error(`${what} data block #cotrans-data is missing`);
  const text = e.textContent.trim();
  if (!text || text.startsWith('__COTRANS')) {
    throw new Error(`${what} data was not inlined (template opened directly?)`);
  }
  return JSON.parse(text);
}
