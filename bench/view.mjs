// The report's 3-D view in Debian's chromium (headless, software WebGL): seconds until the view
// is ready, the page's triangles, and the time to recolour curation's clusters at each rho of
// the run's sweep (the merge rule replayed in the page and the faces repainted; median, 95th
// percentile and max).
// Run: node bench/view.mjs RUN_DIR   (a run's output folder with report.html and summary.json);
// VIEW_MS=1 prints each rho's milliseconds too.
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const dir = path.resolve(process.argv[2]);
const here = path.dirname(fileURLToPath(import.meta.url));
const { chromium } = await import(path.join(here, '../web/node_modules/playwright-core/index.mjs'));
const summary = JSON.parse(fs.readFileSync(path.join(dir, 'summary.json'), 'utf8'));
const sweep = summary.curation['clean_sweep [rho, clusters, largest_ml, second_ml]'].map((s) => s[0]);
const browser = await chromium.launch({
  executablePath: '/usr/bin/chromium',
  args: ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-sandbox'],
});
const page = await browser.newPage({ viewport: { width: 1000, height: 1000 } });
const t0 = Date.now();
await page.goto('file://' + path.join(dir, 'report.html'));
await page.waitForFunction(() => window.heartmeshView && window.heartmeshView.ready, null, { timeout: 300000 });
const ready = (Date.now() - t0) / 1000;
const r = await page.evaluate((rhos) => {
  document.getElementById('hm-curation').click();
  const ms = rhos.map((rho) => {
    window.heartmeshRecolour(rho);
    return Number(document.getElementById('hm-rho-readout').dataset.ms);
  });
  return { ms, faces: window.heartmeshView.faces() };
}, sweep);
await browser.close();
const ms = [...r.ms].sort((a, b) => a - b);
if (process.env.VIEW_MS) console.log(r.ms.map((x) => x.toFixed(1)).join(" "));
const mb = fs.statSync(path.join(dir, 'report.html')).size / 1e6;
console.log(`report.html ${mb.toFixed(1)} MB; view ready in ${ready.toFixed(1)} s; ${r.faces} triangles`);
const p95 = ms[Math.floor(0.95 * (ms.length - 1))];
console.log(`recolour at ${ms.length} rhos: median ${ms[ms.length >> 1].toFixed(1)} ms, 95th percentile ${p95.toFixed(1)} ms, max ${ms[ms.length - 1].toFixed(1)} ms (bound: 20 ms)`);
