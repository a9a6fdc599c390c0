// Browser test of DIR/sweep.html in headless Chromium (Debian's /usr/bin/chromium, driven by
// playwright-core). Run by ctest (report/CMakeLists.txt) on a synthetic sweep folder written
// by sweep_fixture; by hand on any sweep's --out folder:
//   node sweep_browser_test.mjs --modules BUILD/report/npm/node_modules --dir DIR
//        [--max-open-ms 1500] [--screenshot FILE.png] [--chromium /usr/bin/chromium]
// Each check reads GIVEN / WHEN / THEN; the last line is "N passed, M failed".
import { readFileSync, existsSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
import { check, finish, getPath, launchChromium, opt, req, watch } from './browser_common.mjs';

const dir = resolve(opt('--dir', '.'));
const maxOpenMs = Number(opt('--max-open-ms', '1500'));
const shotFile = opt('--screenshot', '');
const { PNG } = req('pngjs');

const pagePath = join(dir, 'sweep.html');
const summaryPath = join(dir, 'summary.json');
const membersPath = join(dir, 'members.csv');
if (![pagePath, summaryPath, membersPath].every(existsSync)) {
  check('folder holds sweep.html, summary.json and members.csv', false, dir);
  finish();
}
const summary = JSON.parse(readFileSync(summaryPath, 'utf8'));
const csvRows = readFileSync(membersPath, 'utf8').split('\n').filter((l) => /^\d+,/.test(l)).length;

// GIVEN the written page WHEN its bytes are scanned THEN none is above 127 (fast decoding path).
{
  const bytes = readFileSync(pagePath);
  const at = bytes.findIndex((b) => b > 127);
  check('sweep.html is pure ASCII', at < 0, `${(bytes.length / 1e6).toFixed(2)} MB, ${csvRows} members`);
}
const url = pathToFileURL(pagePath).href;

/// The shown text equals the file's value: percentages to the 0.1 shown, numbers to the 4
/// significant digits shown, text exactly.
function sameValue(text, v, pct) {
  if (v === null || v === undefined) return text === 'n/a' || text === '';
  if (typeof v === 'number') {
    const x = Number(text.replace(/\s*%$/, '').replace('\u2212', '-'));
    if (pct) return Math.abs(x - 100 * v) <= 0.05 + 1e-9;
    return Number.isFinite(x) && Math.abs(x - v) <= 5e-4 * Math.abs(v) + 1e-12;
  }
  if (typeof v === 'object') return text === JSON.stringify(v);
  return text === String(v);
}

/// Pixels of a PNG that differ from white, and distinct colours.
function inked(png) {
  const a = PNG.sync.read(png);
  let n = 0;
  const colours = new Set();
  for (let p = 0; p < a.data.length; p += 4) {
    const r = a.data[p], g = a.data[p + 1], b = a.data[p + 2];
    if (765 - r - g - b > 30) ++n;
    if (colours.size < 2000) colours.add((r >> 4) << 8 | (g >> 4) << 4 | (b >> 4));
  }
  return { share: n / (a.data.length / 4), colours: colours.size };
}

const browser = await launchChromium();
try {
  const context = await browser.newContext({ viewport: { width: 1400, height: 1000 }, acceptDownloads: true });
  const page = await context.newPage();
  const { consoleErrors, requests } = watch(context, page, url);
  await page.goto('about:blank');
  await page.waitForTimeout(1000);

  // GIVEN a sweep folder WHEN sweep.html is opened from disk THEN every figure and table is
  // there within the time budget, on the page's clock from navigation start.
  await page.goto(url, { waitUntil: 'load', timeout: 60000 });
  await page.waitForFunction(() => window.cotransSweep && window.cotransSweep.ready, null, { timeout: 60000 });
  const paintedAt = await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => r(performance.now())))));
  const info = await page.evaluate(() => ({ ...window.cotransSweep, scatterDrawn: window.cotransSweep.scatterDrawn,
    marks: performance.getEntriesByType('mark').filter((m) => m.name.startsWith('cotrans:'))
      .map((m) => `${m.name.slice(8)} ${m.startTime.toFixed(0)}`).join(', ') }));
  check('opens in time', paintedAt <= maxOpenMs,
    `first view ${info.firstFrameAt.toFixed(0)} ms, everything drawn ${info.readyAt.toFixed(0)} ms (script ${info.readyMs.toFixed(0)} ms), painted ${paintedAt.toFixed(0)} ms after navigation start (limit ${maxOpenMs}), ${info.members} members; marks [ms]: ${info.marks}`);
  check('every member of members.csv is in the page', info.members === csvRows, `${info.members} vs ${csvRows} rows`);

  // GIVEN summary.json WHEN the headline is read THEN the success rate and its interval are the file's.
  const head = await page.$eval('#headline', (e) => e.textContent);
  const rateText = await page.$eval('#success-rate', (e) => e.textContent);
  const loText = await page.$eval('#success-lo', (e) => e.textContent);
  const hiText = await page.$eval('#success-hi', (e) => e.textContent);
  check('success rate equals summary.json', sameValue(rateText, summary.success.rate, true) &&
    sameValue(loText, summary.success.ci95[0], true) && sameValue(hiText, summary.success.ci95[1], true) && /Wilson/.test(head),
    `"${head}" vs rate ${summary.success.rate} [${summary.success.ci95.join(', ')}]`);

  // GIVEN summary.json WHEN every value the page shows from it is read THEN each equals the file's.
  const shown = await page.$$eval('[data-key]', (els) => els.map((e) => {
    const c = e.cloneNode(true);
    c.querySelectorAll('.unit, button').forEach((u) => u.remove());
    return { key: e.getAttribute('data-key'), text: c.textContent.trim(), pct: e.getAttribute('data-pct') === 'true' };
  }));
  const wrong = shown.filter((s) => !sameValue(s.text, getPath(summary, s.key), s.pct))
    .map((s) => `${s.key}: shown "${s.text}", file ${JSON.stringify(getPath(summary, s.key))}`);
  const needed = ['command', 'counts.members', 'counts.held', 'counts.crossed', 'counts.failed', 'counts.refused',
    'counts.infeasible', 'success.n', 'worst_ratio_quantiles.uav.p50', 'worst_ratio_quantiles.payload.max'];
  const keys = new Set(shown.map((s) => s.key));
  const missing = needed.filter((k) => getPath(summary, k) !== undefined && !keys.has(k));
  check('values shown equal summary.json', !wrong.length && !missing.length,
    `${shown.length} compared${wrong.length ? `; wrong: ${wrong.slice(0, 4).join('; ')}` : ''}${missing.length ? `; missing: ${missing.join(', ')}` : ''}`);

  // GIVEN the figures WHEN each is inspected THEN there is one success figure per factor, four
  // histograms and a scatter, each SVG has drawn marks, and its picture is not blank.
  const figs = await page.$$eval('figure.fig', (els) => els.map((e) => {
    const svg = e.querySelector('svg');
    const r = svg ? svg.getBoundingClientRect() : { width: 0, height: 0 };
    return { id: e.id, w: r.width, h: r.height, marks: svg ? svg.querySelectorAll('rect, path, circle, line').length : 0 };
  }));
  const nSuccess = figs.filter((f) => f.id.startsWith('fig-success-')).length;
  const nHist = figs.filter((f) => f.id.startsWith('fig-worst-ratio-')).length;
  const blank = [];
  for (const f of figs) {
    const shot = await page.locator(`[id="${f.id}"]`).screenshot();
    const ink = inked(shot);
    if (!(f.w > 200 && f.h > 150 && f.marks > 10 && ink.share > 0.03 && ink.colours > 6)) {
      blank.push(`${f.id} (${f.w.toFixed(0)}x${f.h.toFixed(0)}, ${f.marks} marks, ${(100 * ink.share).toFixed(1)} % ink)`);
    }
  }
  const wantSuccess = Array.isArray(summary.by_factor) ? summary.by_factor.length : 0;
  check('every figure rendered', nSuccess === wantSuccess && nHist === 4 && figs.some((f) => f.id === 'fig-scatter') && !blank.length,
    `${figs.length} figures: ${nSuccess}/${wantSuccess} success, ${nHist}/4 histograms, scatter ${figs.some((f) => f.id === 'fig-scatter')}${blank.length ? `; blank: ${blank.join(', ')}` : ''}`);

  // GIVEN by_factor WHEN the success figures' bars are counted THEN there is one per bin with members.
  const bars = await page.$$eval('figure.fig[id^="fig-success-"]', (els) => els.map((e) => e.querySelectorAll('rect.bin').length));
  const wantBars = (summary.by_factor || []).map((f) => f.bins.filter((b) => b.n > 0).length);
  // (The figures are in influence order, by_factor in the file's: compare as sets of counts.)
  const sorted = (a) => JSON.stringify(a.slice().sort((x, y) => x - y));
  check('one bar per non-empty bin', bars.length === wantBars.length && sorted(bars) === sorted(wantBars),
    `bars ${JSON.stringify(bars)}, bins with members ${JSON.stringify(wantBars)}`);

  // GIVEN the scatter WHEN its axes are read THEN they default to the two most influential
  // factors and every member with values on both is drawn.
  const axes = await page.evaluate(() => [document.getElementById('scatter-x').value, document.getElementById('scatter-y').value]);
  const infl = (summary.influence || []).map((i) => i.column || i.key);
  check('scatter shows the two most influential factors', infl.length < 2 || (axes[0] === infl[0] && axes[1] === infl[1]),
    `x ${axes[0]}, y ${axes[1]}; influence ${infl.slice(0, 2).join(', ')}; ${info.scatterDrawn} points drawn`);
  // WHEN another y column is picked THEN the scatter is redrawn with it.
  await page.selectOption('#scatter-y', '#worst');
  const redrawn = await page.$eval('#fig-scatter svg text.title', (e) => e.textContent);
  check('scatter axis picker redraws', /worst/.test(redrawn), `title "${redrawn}"`);

  // GIVEN worst_members WHEN the table is read THEN it has one row per entry, in order, each
  // with its member and its --member command.
  const rows = await page.$$eval('table.worst tbody tr', (els) => els.map((r) => ({
    member: r.getAttribute('data-member'), cmd: (r.querySelector('code') || {}).textContent,
  })));
  const wm = summary.worst_members || [];
  const badRows = wm.filter((m, k) => !rows[k] || rows[k].member !== String(m.member) || rows[k].cmd !== m.command || !/--member/.test(rows[k].cmd));
  check('worst-members table has the right rows', rows.length === wm.length && !badRows.length,
    `${rows.length} rows for ${wm.length} worst members${badRows.length ? `; wrong: ${badRows.map((m) => m.member).join(', ')}` : ''}`);

  // GIVEN a figure WHEN its SVG button is pressed THEN a standalone .svg file is saved.
  const [dl] = await Promise.all([page.waitForEvent('download', { timeout: 10000 }), page.click('#fig-scatter button.save')]);
  const svgFile = await dl.path();
  const svg = svgFile ? readFileSync(svgFile, 'utf8') : '';
  check('figure saves as SVG', dl.suggestedFilename() === 'scatter.svg' && svg.startsWith('<?xml') && svg.includes('<svg') && svg.includes('</svg>'),
    `${dl.suggestedFilename()}, ${svg.length} bytes`);

  // GIVEN the success figures WHEN the rate axis is fitted THEN they are redrawn, still one per factor.
  await page.check('#success-zoom');
  const afterZoom = await page.$$eval('figure.fig[id^="fig-success-"]', (els) => els.length);
  check('rate-axis zoom redraws', afterZoom === wantSuccess, `${afterZoom} figures`);
  await page.uncheck('#success-zoom');
  await page.selectOption('#scatter-y', axes[1]);

  if (shotFile) {
    await page.evaluate(() => window.scrollTo(0, 0));
    await page.screenshot({ path: shotFile, fullPage: true });
  }
  check('no console errors', consoleErrors.length === 0, consoleErrors.slice(0, 5).join(' | '));
  check('no network requests', requests.length === 0, requests.slice(0, 5).join(' | '));
} catch (err) {
  check('browser session', false, String(err && err.stack || err));
} finally {
  await browser.close();
}
finish();
