// Browser test of DIR/report.html in headless Chromium (Debian's /usr/bin/chromium, driven
// by playwright-core). Run by ctest (report/CMakeLists.txt) on the folder of a real
// `cotrans run`; by hand:
//   node report_browser_test.mjs --modules BUILD/report/npm/node_modules --run-dir DIR
//        [--max-open-ms 3000] [--screenshot FILE.png] [--chromium /usr/bin/chromium]
//        [--expect disturbed]
// With --expect disturbed the run must be one with wind and sensing (its trajectory has the
// wind_x and _meas columns), and the wind and measured-vs-true plots must be drawn.
// Each check reads GIVEN / WHEN / THEN; the last line is "N passed, M failed".
import { readFileSync, existsSync, writeFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
import { check, finish, getPath, launchChromium, opt, req, watch } from './browser_common.mjs';

const runDir = resolve(opt('--run-dir', '.'));
const maxOpenMs = Number(opt('--max-open-ms', '3000'));
const shotFile = opt('--screenshot', '');
const expectDisturbed = opt('--expect', '') === 'disturbed';
const { PNG } = req('pngjs');

const reportPath = join(runDir, 'report.html');
const summaryPath = join(runDir, 'summary.json');
if (!existsSync(reportPath) || !existsSync(summaryPath)) {
  check('run folder holds report.html and summary.json', false, runDir);
  finish();
}
const summary = JSON.parse(readFileSync(summaryPath, 'utf8'));

// GIVEN the written report WHEN its bytes are scanned THEN there is none above 127: the page
// (template and inlined data) is pure ASCII, which keeps the browser on its fast decoding path.
{
  const bytes = readFileSync(reportPath);
  const at = bytes.findIndex((b) => b > 127);
  check('report.html is pure ASCII', at < 0,
    at < 0 ? `${(bytes.length / 1e6).toFixed(1)} MB` : `byte ${at}: ${JSON.stringify(bytes.subarray(Math.max(0, at - 30), at + 10).toString('latin1'))}`);
}
const reportUrl = pathToFileURL(reportPath).href;

/// Pixels of a PNG screenshot that differ from `bg` (or, with `other`, from that image).
function countDiff(pngA, pngB, bg, tol = 24) {
  const a = PNG.sync.read(pngA);
  const b = pngB ? PNG.sync.read(pngB) : null;
  let n = 0;
  const colours = new Set();
  for (let p = 0; p < a.data.length; p += 4) {
    const r = a.data[p], g = a.data[p + 1], bl = a.data[p + 2];
    const [r2, g2, b2] = b ? [b.data[p], b.data[p + 1], b.data[p + 2]] : bg;
    if (Math.abs(r - r2) + Math.abs(g - g2) + Math.abs(bl - b2) > tol) ++n;
    if (colours.size < 5000) colours.add((r >> 3) << 10 | (g >> 3) << 5 | (bl >> 3));
  }
  return { diff: n, total: a.data.length / 4, colours: colours.size };
}

/// The shown text equals the summary value (numbers to the 6 significant digits shown).
function sameValue(text, v) {
  if (v === null || v === undefined) return text === 'n/a';
  if (typeof v === 'boolean') return text === (v ? 'yes' : 'no') || text === (v ? 'held' : 'violated') ||
    text === (v ? 'All constraints held' : 'A constraint was violated');
  if (typeof v === 'number') {
    const x = Number(text);
    return Number.isFinite(x) && Math.abs(x - v) <= 5e-6 * Math.max(Math.abs(v), 1e-300);
  }
  if (Array.isArray(v)) {
    if (!v.length) return text === 'none';
    const parts = text.split(', ');
    return parts.length === v.length && v.every((e, k) => sameValue(parts[k], e));
  }
  if (typeof v === 'object') return text === JSON.stringify(v);
  return text === String(v);
}

const browser = await launchChromium(['--use-gl=swiftshader', '--enable-unsafe-swiftshader']);
try {
  const context = await browser.newContext({ viewport: { width: 1400, height: 1000 } });
  const page = await context.newPage();
  const { consoleErrors, requests } = watch(context, page, reportUrl);

  // Let the browser finish its own start-up work before timing the page.
  await page.goto('about:blank');
  await page.waitForTimeout(1500);

  // GIVEN the report of a finished run WHEN it is opened from disk and play is pressed THEN
  // the replay is drawn and moving within the time budget (the paper's 40 s run: 3 s),
  // counted on the page's clock from navigation start (browser start-up excluded).
  const t0 = Date.now();
  await page.goto(reportUrl, { waitUntil: 'domcontentloaded', timeout: 60000 });
  await page.waitForFunction(() => window.cotransReport && window.cotransReport.ready, null, { timeout: 60000 });
  const info = await page.evaluate(() => ({
    samples: window.cotransReport.samples, numUavs: window.cotransReport.numUavs,
    plots: window.cotransReport.plotCount, readyAt: window.cotransReport.readyAt,
  }));
  const opened = await page.evaluate(() => new Promise((resolve) => {
    const r = window.cotransReport;
    const k0 = r.index;
    document.getElementById('play').click();
    const poll = () => (r.index !== k0
      ? resolve({ at: performance.now(), firstFrameAt: r.firstFrameAt, plotsBuilt: r.plotsBuilt, software: r.softwareRenderer,
        marks: performance.getEntriesByType('mark').filter((m) => m.name.startsWith('cotrans:'))
          .map((m) => `${m.name.slice(8)} ${m.startTime.toFixed(0)}`).join(', ') })
      : requestAnimationFrame(poll));
    poll();
  }));
  const playAt = opened.at;
  await page.evaluate(() => window.cotransReport.pause());
  check('opens and plays in time', playAt <= maxOpenMs,
    `ready ${info.readyAt.toFixed(0)} ms, first frame out ${opened.firstFrameAt == null ? 'n/a' : opened.firstFrameAt.toFixed(0)} ms, ` +
    `first played frame ${playAt.toFixed(0)} ms after navigation start ` +
    `(limit ${maxOpenMs}; ${Date.now() - t0} ms wall incl. browser), ${info.samples} samples, N = ${info.numUavs}, ` +
    `${opened.plotsBuilt} plots drawn by then, ${opened.software ? 'software' : 'hardware'} WebGL; marks [ms]: ${opened.marks}`);

  // GIVEN the opened report WHEN its 3-D canvas is captured THEN it is not blank: many pixels
  // differ from the clear colour and many colours are present.
  const canvas = page.locator('#replay-canvas');
  await page.evaluate(() => window.cotransReport.setIndex(0));
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const shot0 = await canvas.screenshot();
  if (shotFile) writeFileSync(shotFile, shot0);
  const blank = countDiff(shot0, null, [0xf4, 0xf6, 0xf8]);
  check('3-D canvas rendered something', blank.diff > 0.01 * blank.total && blank.colours > 20,
    `${(100 * blank.diff / blank.total).toFixed(1)}% non-background pixels, ${blank.colours} colours`);

  // GIVEN frame 0 WHEN the time slider moves to its end (keyboard, as a user would) THEN the
  // replay shows another sample and the picture changes.
  const before = await page.evaluate(() => { window.cotransReport.setIndex(0); return window.cotransReport.index; });
  await page.locator('#time-slider').focus();
  await page.keyboard.press('End');
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const after = await page.evaluate(() => window.cotransReport.index);
  const shot1 = await canvas.screenshot();
  const moved = countDiff(shot0, shot1);
  check('slider changes the frame', after !== before && moved.diff > 0.001 * moved.total,
    `index ${before} -> ${after}, ${moved.diff} pixels changed`);

  // GIVEN the replay at its start WHEN play is pressed for about one second at 1x THEN the
  // replay time advances by about a second (or reaches the end of a shorter run).
  await page.evaluate(() => window.cotransReport.setIndex(0));
  await page.locator('#play').click();
  const tPlay = Date.now();
  await page.waitForTimeout(1000);
  const played = await page.evaluate(() => ({ time: window.cotransReport.time, end: window.cotransReport.tEnd }));
  const wall = (Date.now() - tPlay) / 1000;
  check('play advances the replay in real time', played.time >= 0.5 * Math.min(wall, played.end) &&
    played.time <= 1.6 * wall + 0.05, `t = ${played.time.toFixed(2)} s after ${wall.toFixed(2)} s wall (run ends at ${played.end} s)`);
  // GIVEN playback WHEN pause is pressed THEN the replay stays on its frame. The button is
  // pressed from inside the page (a DOM click through its own handler): a mouse click at
  // coordinates can land beside it while the lazily built plots still move the layout, which
  // made this check fail on a loaded machine without the replay being at fault.
  const pause = await page.evaluate(() => new Promise((resolve) => {
    const r = window.cotransReport;
    const button = document.getElementById('play');
    r.setIndex(0);
    if (!r.playing) button.click();
    setTimeout(() => {
      const wasPlaying = r.playing;
      button.click();
      const at = { playing: r.playing, index: r.index };
      setTimeout(() => resolve({ wasPlaying, at, still: r.index, playingAfter: r.playing }), 300);
    }, 100);
  }));
  check('pause stops it', pause.wasPlaying && !pause.at.playing && !pause.playingAfter && pause.still === pause.at.index,
    `playing before the press ${pause.wasPlaying}, after ${pause.at.playing} / ${pause.playingAfter} (300 ms later); ` +
    `index ${pause.at.index} -> ${pause.still}`);

  // GIVEN a still frame WHEN the camera is dragged THEN the view orbits (the picture changes).
  await page.evaluate(() => window.cotransReport.setIndex(0));
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const shotA = await canvas.screenshot();
  const box = await canvas.boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 150, box.y + box.height / 2 + 40, { steps: 8 });
  await page.mouse.up();
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const shotB = await canvas.screenshot();
  const orbit = countDiff(shotA, shotB);
  check('camera orbits on drag', orbit.diff > 0.01 * orbit.total, `${orbit.diff} pixels changed`);

  // GIVEN summary.json WHEN the summary section is read THEN every value shown equals the
  // file's, and the required entries are all there.
  const shown = await page.$$eval('#summary [data-key]', (els) => els.map((e) => {
    const c = e.cloneNode(true);
    c.querySelectorAll('.unit').forEach((u) => u.remove());  // "12.5 s" -> "12.5"
    return { key: e.getAttribute('data-key'), text: c.textContent.trim(), bool: e.getAttribute('data-bool') };
  }));
  const wrong = [];
  for (const s of shown) {
    const v = getPath(summary, s.key);
    if (s.bool !== null) { if (s.bool !== String(v)) wrong.push(`${s.key}: shown ${s.bool}, file ${v}`); continue; }
    if (!sameValue(s.text, v)) wrong.push(`${s.key}: shown "${s.text}", file ${JSON.stringify(v)}`);
  }
  // Each entry: one of these paths must be shown (summary schema variants).
  const required = [['constraints_held'], ['families.payload.held'], ['families.payload.worst_ratio'],
    ['families.payload.worst_time'], ['families.uav.held'], ['families.uav.worst_ratio'], ['families.uav.worst_time'],
    ['families.separation.held'], ['families.separation.worst_ratio'], ['families.separation.worst_time'],
    ['thrust.max_commanded'], ['thrust.max_applied'], ['thrust.time_saturated'],
    ['cables.min_tension', 'min_tension'], ['cables.slack_events', 'slack_events'], ['deadlock_events'],
    ['simulated_time'], ['wall_time']];
  const keys = new Set(shown.map((s) => s.key));
  const missing = required.filter((alts) => !alts.some((k) => keys.has(k))).map((alts) => alts.join('|'));
  check('summary numbers equal summary.json', wrong.length === 0 && missing.length === 0,
    `${shown.length} values compared${wrong.length ? `; wrong: ${wrong.slice(0, 5).join('; ')}` : ''}${missing.length ? `; missing: ${missing.join(', ')}` : ''}`);
  // GIVEN summary.json WHEN the page header and the verdict are read THEN they state the verdict
  // (held / the first violation) and the controller variant that flew.
  const head = await page.$$eval('#run-verdict', (els) => (els.length ? els[0].textContent : ''));
  const variant = getPath(summary, 'provenance.scenario.controller.variant');
  const shownVariant = await page.$$eval('#summary .verdict [data-key="provenance.scenario.controller.variant"]',
    (els) => els.map((e) => e.textContent));
  const fv = summary.first_violation;
  const headOk = (summary.constraints_held === true ? head.startsWith('All constraints held')
    : summary.constraints_held === false ? head.startsWith('A constraint was violated') : true) &&
    (!fv || head.includes(`first: ${fv.family}`)) && (typeof variant !== 'string' || head.includes(`${variant} controller`));
  check('verdict and controller variant shown', headOk &&
    (typeof variant !== 'string' || (shownVariant.length === 1 && shownVariant[0] === variant)),
    `header "${head}"; verdict box variant ${JSON.stringify(shownVariant)}; summary.json variant ${JSON.stringify(variant)}`);

  const scen = await page.$eval('details.scenario pre', (e) => e.textContent);
  check('scenario shown', scen === JSON.stringify(getPath(summary, 'provenance.scenario') ?? 'n/a', null, 2) ||
    (scen === 'n/a' && getPath(summary, 'provenance.scenario') === undefined));

  // GIVEN the time-series section WHEN every plot is scrolled into view THEN each one is
  // drawn (a uPlot canvas), and there are plots for Figures 6-10, tensions and margins.
  const ids = await page.$$eval('#plots .plot', (els) => els.map((e) => e.id));
  const tScroll = Date.now();
  for (const id of ids) {
    await page.locator(`#${id}`).scrollIntoViewIfNeeded();
    await page.waitForFunction((i) => document.getElementById(i).dataset.built === 'true', id, { timeout: 10000 });
  }
  const drawn = await page.$$eval('#plots .plot', (els) => els.filter((e) => e.querySelector('canvas')).length);
  const wanted = ['plot-margins', 'plot-fig6-payload', 'plot-fig6-uav', 'plot-fig7', 'plot-fig8-payload',
    'plot-fig9', 'plot-fig10-x', 'plot-tensions'];
  const absent = wanted.filter((w) => !ids.includes(w));
  check('time-series plots drawn', drawn === ids.length && absent.length === 0,
    `${drawn}/${ids.length} drawn in ${Date.now() - tScroll} ms${absent.length ? `; absent: ${absent.join(', ')}` : ''}`);

  // GIVEN a run with wind and sensing WHEN its plots are drawn THEN the wind at the payload
  // and the measured-minus-true errors are among them, each drawn from data that is not all
  // zero (the sensing errors and the wind of such a run never are); GIVEN a run without,
  // THEN neither appears.
  const disturbedIds = ['plot-wind', 'plot-sensing-position', 'plot-sensing-attitude'];
  const resolved = getPath(summary, 'provenance.scenario') ?? {};
  const hasWorld = Boolean(resolved.environment && resolved.environment.wind) && Boolean(resolved.sensing);
  if (expectDisturbed || hasWorld) {
    const shown = disturbedIds.filter((w) => ids.includes(w));
    const ranges = await page.evaluate((want) => want.map((id) => {
      const el = document.getElementById(id);
      return el ? el.dataset.yRange || '' : 'absent';
    }), disturbedIds);
    check('wind and measured-vs-true plots drawn', hasWorld && shown.length === disturbedIds.length,
      `${hasWorld ? '' : 'the run has no wind or no sensing; '}shown: ${shown.join(', ') || 'none'}; y ranges: ${ranges.join(' | ')}`);
    const flat = ranges.filter((r) => { const [lo, hi] = r.split(',').map(Number); return !(hi > lo); });
    check('wind and measured-vs-true plots show nonzero data', flat.length === 0, ranges.join(' | '));
  } else {
    const shown = disturbedIds.filter((w) => ids.includes(w));
    check('no wind or sensing plots for an undisturbed run', shown.length === 0, shown.join(', ') || 'none');
  }

  if (shotFile) {
    await page.evaluate(() => window.scrollTo(0, 0));
    await page.screenshot({ path: shotFile.replace(/\.png$/, '-page.png'), fullPage: true });
  }

  // THEN, over the whole session: no console error and no network request.
  check('no console errors', consoleErrors.length === 0, consoleErrors.slice(0, 5).join(' | '));
  check('no network requests', requests.length === 0, requests.slice(0, 5).join(' | '));
} catch (err) {
  check('browser session', false, String(err && err.stack || err));
} finally {
  await browser.close();
}
finish();
