// The report's 3-D view in a real browser: Debian's chromium, headless, WebGL in software
// (SwiftShader), driven by playwright-core. On a run of the small phantom:
//  - the canvas shows each compartment's colour (each shown alone with the page's checkboxes);
//  - each valve plane of the blood mesh is on the canvas in its colour;
//  - the clipping plane removes part of the picture;
//  - a click on a compartment picks an atom; moved to another compartment, the downloaded recipe
//    differs from the run's in exactly that atom, and a run with it (to the segmentation) moves
//    exactly that atom;
//  - curation's clusters recoloured in the page agree with the run's own rho sweep at every rho.
// Usage: node view_test.mjs HEARTMESH_BINARY WORK_DIR [CT FIRST_RUN] (CTest gives the end-to-end
// fixture's run of the small phantom; without it, the test makes one). Exit 77 (CTest's skip)
// without chromium.
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const [heartmesh, work, givenCt, givenRun] = process.argv.slice(2);
const chromiumPath = '/usr/bin/chromium';
if (!fs.existsSync(chromiumPath)) {
  console.log('SKIPPED: /usr/bin/chromium is absent (scripts/install-deps.sh installs it)');
  process.exit(77);
}
const here = path.dirname(fileURLToPath(import.meta.url));
const { chromium } = await import(path.join(here, '../../web/node_modules/playwright-core/index.mjs'));

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures += 1;
}
const readJson = (p) => JSON.parse(fs.readFileSync(p, 'utf8'));
const run = (...args) => execFileSync(heartmesh, args, { stdio: ['ignore', 'ignore', 'inherit'] });

fs.rmSync(work, { recursive: true, force: true });
fs.mkdirSync(work, { recursive: true });
const ct = givenCt || path.join(work, 'ct.nii.gz');
const first = givenRun || path.join(work, 'first');
if (!givenRun) {
  run('phantom', '--size', 'small', '-o', ct, '-q');
  run('run', ct, '-o', first, '-q');
}
const summary = readJson(path.join(first, 'summary.json'));
const recipe = readJson(path.join(first, 'recipe.json'));

const browser = await chromium.launch({
  executablePath: chromiumPath,
  args: ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-sandbox'],
});
const page = await browser.newPage({ viewport: { width: 1000, height: 1000 }, acceptDownloads: true });
const errors = [];
page.on('pageerror', (e) => errors.push(String(e)));
page.on('console', (m) => m.type() === 'error' && errors.push(m.text()));
await page.goto('file://' + path.join(first, 'report.html'));
await page.waitForFunction(() => window.heartmeshView && window.heartmeshView.ready, null, { timeout: 120000 });
const names = await page.evaluate(() => window.heartmeshView.names);

// Pixels of the canvas whose chromaticity is that of a label's colour (shading scales the three
// channels alike: no tone mapping, linear output).
// `label`: a compartment's label, or a colour (bytes).
async function pixels(label) {
  return page.evaluate((label) => {
    const v = window.heartmeshView;
    v.render();
    const c = document.getElementById('hm-view-canvas');
    const t = document.createElement('canvas');
    t.width = c.width;
    t.height = c.height;
    const g = t.getContext('2d');
    g.drawImage(c, 0, 0);
    const d = g.getImageData(0, 0, t.width, t.height).data;
    const want = Array.isArray(label) ? label : v.colours[label];
    const ws = want[0] + want[1] + want[2];
    const r = c.getBoundingClientRect();
    // The pixels of the colour's chromaticity (and bright enough to have one), as [x, y].
    const found = [];
    for (let i = 0; i < d.length; i += 4) {
      const s = d[i] + d[i + 1] + d[i + 2];
      if (s < 60) continue;
      let dist = 0;
      for (let k = 0; k < 3; ++k) dist = Math.max(dist, Math.abs(d[i + k] / s - want[k] / ws));
      if (dist <= 0.04) found.push([(i / 4) % t.width, Math.floor(i / 4 / t.width)]);
    }
    const n = found.length;
    // The pixel nearest the mean of them: where to click the colour.
    let at = null;
    if (n) {
      const mx = found.reduce((a, p) => a + p[0], 0) / n;
      const my = found.reduce((a, p) => a + p[1], 0) / n;
      let bd = Infinity;
      for (const p of found) {
        const dd = (p[0] - mx) ** 2 + (p[1] - my) ** 2;
        if (dd < bd) (bd = dd), (at = p);
      }
    }
    return { n, at, left: r.left, top: r.top, scale: r.width / t.width };
  }, label);
}
async function setChecked(id, on) {
  const box = page.locator('#' + id);
  if ((await box.isChecked()) !== on) await box.click();
}
async function showOnly(label) {
  for (let l = 1; l <= 6; ++l) await setChecked(`hm-show-${names[l - 1]}`, l === label);
  await setChecked('hm-show-none', false);
  for (const id of ['hm-show-wall', 'hm-show-vessels', 'hm-show-valves'])
    if (await page.locator('#' + id).count()) await setChecked(id, false);
}

// Each compartment of the model, shown alone, is on the canvas in its colour.
const found = {};
for (let l = 1; l <= 6; ++l) {
  const name = names[l - 1];
  if (!(summary.segmentation.compartments[name].volume_ml > 0)) continue;
  await showOnly(l);
  found[l] = await pixels(l);
  check(found[l].n > 200, `${name} shown alone covers ${found[l].n} pixels of its colour`);
  for (let o = 1; o <= 6; ++o)
    if (o !== l) check((await pixels(o)).n < 20, `  and ${names[o - 1]}'s colour is absent`);
}

// The valve planes alone: each of the run's is on the canvas in its colour.
await showOnly(0);
await setChecked('hm-show-valves', true);
const valveColours = await page.evaluate(() => window.heartmeshView.valveColours);
for (const [name, v] of Object.entries(summary.valves)) {
  if (!(v.faces > 0)) continue;
  const n = (await pixels(valveColours[name])).n;
  check(n > 50, `the ${name} valve plane covers ${n} pixels of its colour`);
}
await setChecked('hm-show-valves', false);

// The clipping plane through the middle removes part of the aorta's picture.
const AO = names.indexOf('AO') + 1;
await showOnly(AO);
const whole = (await pixels(AO)).n;
await setChecked('hm-clip', true);
const clipped = (await pixels(AO)).n;
check(clipped > 0 && clipped < 0.9 * whole, `the clipping plane leaves ${clipped} of the aorta's ${whole} pixels`);
await setChecked('hm-clip', false);

// Pick an atom of the aorta (the compartment with the most atoms) with a click, move it to PA.
const at = await pixels(AO);
await page.mouse.click(at.left + (at.at[0] + 0.5) * at.scale, at.top + (at.at[1] + 0.5) * at.scale);
const picked = await page.locator('#hm-atom').evaluate((e) => ({ ...e.dataset, text: e.textContent }));
check(picked.compartment === 'AO', `the click picks an atom of AO: "${picked.text}"`);
await page.selectOption('#hm-move-to', 'PA');
await page.click('#hm-move');
check((await page.locator('#hm-atom').evaluate((e) => e.dataset.compartment)) === 'PA', 'the atom is now in PA');
const [download] = await Promise.all([page.waitForEvent('download'), page.click('#hm-download')]);
const editedPath = path.join(work, 'edited_recipe.json');
await download.saveAs(editedPath);
const edited = readJson(editedPath);
const keyOf = (k) => k.join(',');
const asSets = (r) =>
  Object.fromEntries(Object.entries(r.segment.assignments).map(([n, l]) => [n, new Set(l.map(keyOf))]));
const before = asSets(recipe);
const after = asSets(edited);
const movedOut = [...before.AO].filter((k) => !after.AO.has(k));
const movedIn = [...after.PA].filter((k) => !before.PA.has(k));
check(movedOut.length === 1 && movedIn.length === 1 && movedOut[0] === movedIn[0],
  `the downloaded recipe moves exactly one atom from AO to PA (${movedOut.length} out, ${movedIn.length} in)`);
for (const n of Object.keys(before))
  if (n !== 'AO' && n !== 'PA') check(before[n].size === after[n].size && [...before[n]].every((k) => after[n].has(k)), `  ${n}'s atoms unchanged`);
const rest = (r) => JSON.stringify({ ...r, segment: { ...r.segment, assignments: null } });
check(rest(edited) === rest(recipe), 'the rest of the recipe is the run\'s');

// Curation's clusters: the page's merge rule against the run's sweep, at every rho of the sweep.
await setChecked('hm-curation', true);
const sweep = summary.curation['clean_sweep [rho, clusters, largest_ml, second_ml]'];
const counts = await page.evaluate((rhos) => rhos.map((r) => window.heartmeshView.clusterAt(r).clusters), sweep.map((s) => s[0]));
const differ = sweep.filter((s, i) => s[1] !== counts[i]);
check(differ.length === 0, `the page's clusters agree with the run's sweep at all ${sweep.length} rhos (${differ.length} differ)`);
// The slider recolours: moved to its lowest rho, the readout and the picture follow.
await page.locator('#hm-rho').evaluate((e) => {
  e.value = '0';
  e.dispatchEvent(new Event('input'));
});
const readout = await page.locator('#hm-rho-readout').evaluate((e) => ({ ...e.dataset }));
check(Number(readout.rho) === 1 && Number(readout.clusters) === sweep[0][1],
  `the slider at rho 1 shows ${readout.clusters} clusters (the sweep: ${sweep[0][1]}); recoloured in ${Number(readout.ms).toFixed(1)} ms`);
check(errors.length === 0, `no error on the page (${errors.join('; ')})`);
await browser.close();

// The edited recipe replayed: exactly that atom moves. The names are the segment stage's, so the
// replay stops after it (`heartmesh segment`: the same pipeline, the same files up to there).
const second = path.join(work, 'second');
run('segment', ct, '-o', second, '--recipe', editedPath, '-q');
const replayed = asSets(readJson(path.join(second, 'recipe.json')));
for (const n of Object.keys(after))
  check(replayed[n].size === after[n].size && [...after[n]].every((k) => replayed[n].has(k)), `replayed: ${n} holds the edited recipe's atoms`);
const vol = (s, n) => s.segmentation.compartments[n].volume_ml;
const s2 = readJson(path.join(second, 'summary.json'));
const moved = vol(summary, 'AO') - vol(s2, 'AO');
check(moved > 0 && Math.abs(vol(s2, 'PA') - vol(summary, 'PA') - moved) < 1e-9 &&
  ['LV', 'RV', 'LA', 'RA'].every((n) => vol(s2, n) === vol(summary, n)),
  `replayed: AO gives ${moved.toFixed(3)} mL to PA, the other compartments are unchanged`);
console.log(failures ? `${failures} check(s) failed` : 'all checks passed');
process.exit(failures ? 1 : 0);
