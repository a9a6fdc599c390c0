// Bundles the two pages' front ends with esbuild and inlines each script and its CSS into its
// HTML template:
//   - the run report: src/main.js (three.js, uPlot) into src/template.html -> --out, filled by
//     src/io/report.cc with a run's data (it replaces the one __COTRANS_RUN_DATA__ marker);
//   - the sweep page: src/sweep_main.js into src/sweep_template.html -> --sweep-out, filled by
//     src/io/sweep_report.cc (marker __COTRANS_SWEEP_DATA__).
//
//   node build.mjs --modules DIR/node_modules --out FILE [--sweep-out FILE] [--no-minify]
//
// Run by CMake (report/CMakeLists.txt) after `npm ci` in the build tree; node_modules is
// never in the source tree, so modules are resolved through esbuild's nodePaths.
import { readFileSync, writeFileSync, mkdirSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const opt = (name, fallback) => {
  const k = args.indexOf(name);
  return k >= 0 && k + 1 < args.length ? args[k + 1] : fallback;
};
const modules = resolve(opt('--modules', join(here, 'node_modules')));
const out = resolve(opt('--out', join(here, 'dist', 'report-template.html')));
const sweepOut = resolve(opt('--sweep-out', join(dirname(out), 'sweep-template.html')));
const minify = !args.includes('--no-minify');

const esbuild = createRequire(join(modules, 'noop.js'))('esbuild');

async function buildPage({ entry, template, marker, out: target }) {
  const result = await esbuild.build({
    entryPoints: [join(here, 'src', entry)],
    bundle: true,
    format: 'iife',
    target: ['chrome100', 'firefox100', 'safari15'],
    minify,
    write: false,
    outdir: 'out',
    nodePaths: [modules],
    legalComments: 'eof',
    charset: 'ascii',  // non-ASCII as \u escapes: the page stays pure ASCII (see below)
    logLevel: 'warning',
  });
  const text = (ext) => {
    const f = result.outputFiles.find((o) => o.path.endsWith(ext));
    return f ? f.text : '';
  };
  // Inline-safe: no closing tag may appear inside the inlined script or style.
  const js = text('.js').replace(/<\/script/gi, '<\\/script');
  const css = text('.css').replace(/<\/style/gi, '<\\/style');

  const html = readFileSync(join(here, 'src', template), 'utf8')
    .replace('/*__COTRANS_STYLE__*/', () => css)
    .replace('/*__COTRANS_BUNDLE__*/', () => js);
  const markers = html.split(marker).length - 1;
  if (markers !== 1) {
    console.error(`build.mjs: expected one ${marker} marker in ${template}, found ${markers}`);
    process.exit(1);
  }
  // Pure ASCII: the browser then decodes the page (megabytes of inlined data) on its fast
  // path; one byte above 127 anywhere makes it decode and tokenize everything as UTF-16.
  const nonAscii = html.search(/[^\x00-\x7f]/);
  if (nonAscii >= 0) {
    const line = html.slice(0, nonAscii).split('\n').length;
    console.error(`build.mjs: ${template} must give a pure ASCII page (use an HTML entity); line ${line}: ${JSON.stringify(html.slice(nonAscii - 20, nonAscii + 20))}`);
    process.exit(1);
  }
  mkdirSync(dirname(target), { recursive: true });
  writeFileSync(target, html);
  console.log(`page template: ${target} (${(html.length / 1024).toFixed(0)} KiB)`);
}

await buildPage({ entry: 'main.js', template: 'template.html', marker: '__COTRANS_RUN_DATA__', out });
await buildPage({ entry: 'sweep_main.js', template: 'sweep_template.html', marker: '__COTRANS_SWEEP_DATA__', out: sweepOut });
