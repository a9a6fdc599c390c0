// Entry point of the cotrans run report (bundled by build.mjs into report-template.html).
// Reads the inlined run data, renders the summary and the 3-D replay, starts the replay's frame
// loop, and only then lays out the time series (drawn later, one per idle slot, as they come
// into view: src/plots.js), so that a long run shows its 3-D view and plays at once.
// Wires play/pause, speed, the time slider and the plots' time marker together.
// window.cotransReport exposes the state for the browser test (report/test/).
import 'uplot/dist/uPlot.min.css';
import { loadRunData } from './data.js';
import { renderSummary, verdictLine } from './summary.js';
import { renderPlots, whenIdle } from './plots.js';
import { Replay, TENSION_GRADIENT_CSS } from './replay.js';

function $(id) { return document.getElementById(id); }

function start() {
  const t0 = performance.now();
  performance.mark('cotrans:start');
  const data = loadRunData();
  performance.mark('cotrans:data');
  const name = data.summary && (data.summary.scenario_name || (data.summary.provenance && data.summary.provenance.name));
  $('run-title').textContent = `cotrans run report${name ? ` — ${name}` : ''}`;
  document.title = name ? `cotrans: ${name}` : 'cotrans run report';
  const verdict = verdictLine(data.summary);
  $('run-verdict').textContent = verdict.text;
  $('run-verdict').className = `headline ${verdict.cls}`;
  renderSummary($('summary'), data);
  performance.mark('cotrans:summary');

  const replay = new Replay($('replay-view'), data);
  performance.mark('cotrans:replay');
  const slider = $('time-slider');
  const readout = $('time-readout');
  const playBtn = $('play');
  const speedSel = $('speed');
  slider.min = '0';
  slider.max = String(Math.max(0, data.n - 1));
  slider.value = '0';
  $('tension-bar').style.background = TENSION_GRADIENT_CSS;
  $('tension-max').textContent = `${replay.tMax.toFixed(1)} N`;
  $('payload-kind').textContent = {
    box: 'payload drawn as its box (scenario payload.shape.box)',
    prism: 'payload drawn as its prism (scenario payload.shape.prism)',
    hull: 'payload drawn as the convex hull of its attachment points (no payload.shape given)',
  }[replay.payloadKind];

  let plots = null;
  let playing = false;
  let simTime = data.n ? data.t[0] : 0;
  let lastWall = 0;
  let frames = 0;
  let firstFrameAt = null;  // when the first frame with the 3-D view was out (the next frame began)
  const tEnd = data.n ? data.t[data.n - 1] : 0;

  // Shows output sample k; the replay clock jumps there unless playback keeps its own.
  const show = (k, fromSlider = false, keepClock = false) => {
    replay.setIndex(k);
    if (!keepClock) simTime = data.t[replay.index] ?? 0;
    if (!fromSlider) slider.value = String(replay.index);
    const shown = data.t[replay.index] ?? 0;
    readout.textContent = `t = ${shown.toFixed(2)} s / ${tEnd.toFixed(2)} s`;
    if (plots) plots.setTime(shown);
  };
  const setPlaying = (p) => {
    playing = p && data.n > 1;
    playBtn.textContent = playing ? '❚❚ Pause' : '▶ Play';
    lastWall = performance.now();
    if (playing && replay.index >= data.n - 1) show(0);
  };

  slider.addEventListener('input', () => show(Number(slider.value), true));
  playBtn.addEventListener('click', () => setPlaying(!playing));
  $('follow').addEventListener('change', (e) => replay.setFollow(e.target.checked));
  document.addEventListener('keydown', (e) => {
    if (e.code === 'Space' && e.target === document.body) { e.preventDefault(); setPlaying(!playing); }
  });

  const frame = (now) => {
    if (frames < 2 && ++frames === 2) firstFrameAt = performance.now();
    if (playing) {
      const speed = Number(speedSel.value) || 1;
      // A frame's time stamp can precede the click that started playback: never step back.
      simTime += Math.max(0, now - lastWall) / 1000 * speed;
      lastWall = Math.max(lastWall, now);
      if (simTime >= tEnd) { simTime = tEnd; show(data.n - 1); setPlaying(false); }
      else { const k = data.indexAt(simTime); if (k !== replay.index) show(k, false, true); }
    }
    if (replay.needsRender) replay.render();
    requestAnimationFrame(frame);
  };

  show(0);
  replay.render();
  performance.mark('cotrans:render');
  requestAnimationFrame(frame);

  // The time series come after the first frame with the 3-D view: their layout (placeholders)
  // in the first idle slot after that frame, each plot drawn later when it nears the viewport.
  let plotsFailed = null;
  requestAnimationFrame(() => whenIdle(() => {
    try {
      plots = renderPlots($('plots'), data, (t) => show(data.indexAt(t)));
      plots.setTime(data.t[replay.index] ?? 0);
      performance.mark('cotrans:plots');
    } catch (err) {
      plotsFailed = err;
      $('plots').textContent = `The time series could not be shown: ${err.message}`;
      throw err;
    }
  }, 300));

  window.cotransReport = {
    ready: true,
    readyMs: performance.now() - t0,   // time spent in start()
    readyAt: performance.now(),        // since navigation start
    numUavs: data.numUavs,
    samples: data.n,
    tEnd,
    payloadKind: replay.payloadKind,
    softwareRenderer: replay.software,
    get firstFrameAt() { return firstFrameAt; },
    get index() { return replay.index; },
    get time() { return simTime; },
    get playing() { return playing; },
    get renderCount() { return replay.renderCount; },
    get plotsLaidOut() { return plots !== null || plotsFailed !== null; },
    get plotCount() { return plots ? plots.count : 0; },
    get plotsBuilt() { return plots ? plots.built : 0; },
    setIndex: (k) => show(k),
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
  };
}

try {
  start();
} catch (err) {
  const box = document.getElementById('fatal');
  if (box) { box.hidden = false; box.textContent = `The report could not be shown: ${err.message}`; }
  throw err;
}
