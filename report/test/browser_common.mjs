// What the pages' browser tests share: command-line options, PASS/FAIL checks, the modules of
// the build tree's npm folder, headless Chromium (Debian's package, driven by
// playwright-core), and a watch on console errors and network requests.
import { createRequire } from 'node:module';
import { join, resolve } from 'node:path';

const args = process.argv.slice(2);
/// The value after `--name` on the command line, or `fallback`.
export function opt(name, fallback) {
  const k = args.indexOf(name);
  return k >= 0 && k + 1 < args.length ? args[k + 1] : fallback;
}

/// require() from the npm folder given by --modules (never the source tree).
export const req = createRequire(join(resolve(opt('--modules', 'node_modules')), 'noop.js'));

let passed = 0, failed = 0;
/// One check: prints "PASS name: detail" or "FAIL name: detail".
export function check(name, ok, detail = '') {
  if (ok) { ++passed; console.log(`PASS ${name}${detail ? `: ${detail}` : ''}`); }
  else { ++failed; console.log(`FAIL ${name}${detail ? `: ${detail}` : ''}`); }
}
/// Prints "N passed, M failed" and exits (status 1 on any failure).
export function finish() {
  console.log(`${passed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
}

/// Reads a dotted path ("a.b.0") from an object.
export function getPath(obj, path) {
  let v = obj;
  for (const key of path.split('.')) {
    if (v === null || v === undefined || typeof v !== 'object') return undefined;
    v = v[key];
  }
  return v;
}

/// Headless Chromium from --chromium (default /usr/bin/chromium), with `extra` arguments.
export async function launchChromium(extra = []) {
  const { chromium } = req('playwright-core');
  return chromium.launch({
    executablePath: opt('--chromium', '/usr/bin/chromium'),
    headless: true,
    args: ['--headless', '--no-sandbox', ...extra,
      '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run',
      // Chromium preloads its own omnibox WebUI at start-up; it competes with the page for CPU.
      '--disable-features=WebUIOmniboxPopup,PreloadTopChromeWebUI'],
  });
}

/// Collects the page's console errors and uncaught exceptions, and every request the context
/// makes other than `pageUrl` itself and data:/blob: URLs.
export function watch(context, page, pageUrl) {
  const consoleErrors = [];
  const requests = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(`uncaught: ${e.message}`));
  context.on('request', (r) => {
    const u = r.url();
    if (u !== pageUrl && !u.startsWith('data:') && !u.startsWith('blob:')) requests.push(u);
  });
  return { consoleErrors, requests };
}
