// The report's interactive 3-D view (docs/report.md, "The 3-D view"). The page's data come from
// src/render/view.cpp, in <script id="hm-view-data">: reduced surfaces with one value per face (a
// compartment face's atom, a curation face's maximum), the kept atoms and curation's saddles, the
// run's recipe. Rotate, zoom, show or hide each part, cut with a plane; pick an atom, move it to
// another compartment and download the edited recipe for `heartmesh run --recipe`; recolour
// curation's clusters at any rho (the merge rule of src/curate/curate.cpp, replayed here).
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

const data = JSON.parse(document.getElementById('hm-view-data').textContent);
const root = document.getElementById('hm-view');
const NAMES = data.compartment_names; // LV RV LA RA AO PA: labels 1..6
const COLOURS = data.label_colours.map((c) => c.map((x) => x / 255));
const GREY = [0.62, 0.62, 0.62];

function decode(b64, Type) {
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) bytes[i] = bin.charCodeAt(i);
  return new Type(bytes.buffer);
}

function element(tag, attrs = {}, text = '') {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
}

// A surface drawn face by face: every face has its own three corners, so that each face takes
// its own colour, and the index lists the faces shown.
class FaceMesh {
  constructor(mesh, material) {
    const p = decode(mesh.positions, Float32Array);
    const t = decode(mesh.triangles, Uint32Array);
    this.values = decode(mesh.values, Int32Array);
    this.faces = this.values.length;
    const corners = new Float32Array(this.faces * 9);
    for (let f = 0; f < this.faces; ++f)
      for (let k = 0; k < 3; ++k)
        for (let d = 0; d < 3; ++d) corners[9 * f + 3 * k + d] = p[3 * t[3 * f + k] + d];
    this.geometry = new THREE.BufferGeometry();
    this.geometry.setAttribute('position', new THREE.BufferAttribute(corners, 3));
    this.geometry.computeVertexNormals();
    this.colour = new THREE.BufferAttribute(new Float32Array(this.faces * 9), 3);
    this.geometry.setAttribute('color', this.colour);
    this.geometry.computeBoundingBox();
    this.object = new THREE.Mesh(this.geometry, material);
    this.showFaces(() => true);
  }
  paint(colourOf) {
    const c = this.colour.array;
    for (let f = 0, i = 0; f < this.faces; ++f, i += 9) {
      const rgb = colourOf(f);
      c[i] = c[i + 3] = c[i + 6] = rgb[0];
      c[i + 1] = c[i + 4] = c[i + 7] = rgb[1];
      c[i + 2] = c[i + 5] = c[i + 8] = rgb[2];
    }
    this.colour.needsUpdate = true;
  }
  showFaces(shown) {
    const index = [];
    for (let f = 0; f < this.faces; ++f) if (shown(f)) index.push(3 * f, 3 * f + 1, 3 * f + 2);
    this.geometry.setIndex(index);
  }
  faceOfHit(hit) {
    return Math.floor(this.geometry.index.array[3 * hit.faceIndex] / 3);
  }
}

// ---- the scene ----------------------------------------------------------------------------
const clip = new THREE.Plane(new THREE.Vector3(0, 0, -1), 0);
const material = (opts) =>
  new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide, ...opts });
const compartments = new FaceMesh(data.compartments, material({}));
const byAtom = data.compartments_by === 'atom';
const atoms = byAtom
  ? { keys: data.atoms.keys, label: Int16Array.from(data.atoms.labels), volume: data.atoms.volume_ml }
  : null;
const original = atoms ? Int16Array.from(atoms.label) : null;
const labelOfFace = (f) => (byAtom ? atoms.label[compartments.values[f]] : compartments.values[f]);
const parts = [{ name: 'compartments', mesh: compartments }];
let wall = null;
if (data.wall) {
  wall = new FaceMesh(data.wall, material({ transparent: true, opacity: 0.35, depthWrite: false }));
  wall.paint(() => COLOURS[7]);
  parts.push({ name: 'wall', mesh: wall });
}
let vessels = null;
if (data.cut_vessels) {
  vessels = new FaceMesh(data.cut_vessels, material({}));
  vessels.paint(() => GREY);
  parts.push({ name: 'cut vessels', mesh: vessels });
}
// The valve planes (tags 31-34: mitral, tricuspid, aortic, pulmonary), drawn over the faces
// between the compartments they lie on.
const VALVES = { 31: ['mitral', [1, 0.84, 0]], 32: ['tricuspid', [0, 0.55, 0.55]], 33: ['aortic', [0.55, 0, 1]], 34: ['pulmonary', [0.6, 0.3, 0]] };
let valves = null;
if (data.valves) {
  valves = new FaceMesh(data.valves, material({ polygonOffset: true, polygonOffsetFactor: -2, polygonOffsetUnits: -2 }));
  valves.paint((f) => (VALVES[valves.values[f]] || [null, GREY])[1]);
  parts.push({ name: 'valves', mesh: valves });
}
let curation = null;
if (data.curation) {
  curation = new FaceMesh(data.curation.surface, material({}));
  curation.object.visible = false;
}

const scene = new THREE.Scene();
scene.background = new THREE.Color(1, 1, 1);
for (const p of parts) scene.add(p.mesh.object);
if (curation) scene.add(curation.object);
const box = compartments.geometry.boundingBox.clone();
if (wall) box.union(wall.geometry.boundingBox);
const centre = box.getCenter(new THREE.Vector3());
const radius = box.getSize(new THREE.Vector3()).length() / 2;

const width = Math.min(900, root.clientWidth || 900);
const height = 640;
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.outputColorSpace = THREE.LinearSRGBColorSpace; // the colours as the pictures' bytes
renderer.localClippingEnabled = true;
renderer.setSize(width, height);
renderer.domElement.id = 'hm-view-canvas';
const camera = new THREE.PerspectiveCamera(35, width / height, radius / 100, radius * 20);
// Anterior view, LPS millimetres: from the patient's front (-y), head (+z) up.
camera.up.set(0, 0, 1);
camera.position.copy(centre).add(new THREE.Vector3(0, -2.7 * radius, 0));
camera.lookAt(centre);
scene.add(new THREE.AmbientLight(0xffffff, 1.1));
const light = new THREE.DirectionalLight(0xffffff, 1.4);
camera.add(light);
scene.add(camera);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.copy(centre);
controls.update();
const render = () => renderer.render(scene, camera);
controls.addEventListener('change', render);

// ---- colours and visibility -------------------------------------------------------------------
const shownLabel = new Array(8).fill(true);
let selected = -1;
const WHITE = [1, 1, 0.55];
function paintCompartments() {
  compartments.paint((f) => {
    if (byAtom && compartments.values[f] === selected) return WHITE;
    const l = labelOfFace(f);
    return l > 0 ? COLOURS[l] : GREY;
  });
  compartments.showFaces((f) => shownLabel[labelOfFace(f)]);
}

// ---- controls ---------------------------------------------------------------------------------
const panel = element('div', { id: 'hm-view-panel', style: 'font-size:13px;margin:6px 0' });
root.append(renderer.domElement, panel);
const row = () => panel.appendChild(element('div', { style: 'margin:3px 0' }));
const toggles = row();
toggles.append('Show: ');
function checkbox(parent, id, text, checked, onChange) {
  const c = element('input', { type: 'checkbox', id });
  c.checked = checked;
  c.addEventListener('change', () => {
    onChange(c.checked);
    render();
  });
  const l = element('label', { for: id, style: 'margin-right:10px' }, text);
  parent.append(c, l);
  return c;
}
NAMES.forEach((name, i) =>
  checkbox(toggles, `hm-show-${name}`, name, true, (on) => {
    shownLabel[i + 1] = on;
    paintCompartments();
  }),
);
checkbox(toggles, 'hm-show-none', 'in no compartment', true, (on) => {
  shownLabel[0] = on;
  paintCompartments();
});
if (wall) checkbox(toggles, 'hm-show-wall', 'wall', true, (on) => (wall.object.visible = on));
if (vessels) checkbox(toggles, 'hm-show-vessels', 'cut vessels', true, (on) => (vessels.object.visible = on));
if (valves) checkbox(toggles, 'hm-show-valves', 'valve planes', true, (on) => (valves.object.visible = on));

// The clipping plane: normal along one patient axis, at a position across the model.
const cut = row();
const clipOn = checkbox(cut, 'hm-clip', 'Cut along', false, () => setClip());
const axis = element('select', { id: 'hm-clip-axis' });
[
  ['z', 'z (inferior-superior)'],
  ['y', 'y (anterior-posterior)'],
  ['x', 'x (right-left)'],
].forEach(([v, t]) => axis.append(element('option', { value: v }, t)));
const where = element('input', { type: 'range', id: 'hm-clip-at', min: 0, max: 1000, value: 500 });
cut.append(axis, ' at ', where);
function setClip() {
  const k = axis.value;
  const lo = box.min[k];
  const hi = box.max[k];
  const n = new THREE.Vector3();
  n[k] = -1; // keeps what lies below the plane along the axis
  clip.set(n, lo + ((hi - lo) * where.value) / 1000);
  const planes = clipOn.checked ? [clip] : [];
  for (const m of [compartments, wall, vessels, valves, curation]) if (m) m.object.material.clippingPlanes = planes;
  render();
}
axis.addEventListener('change', setClip);
where.addEventListener('input', setClip);

// Picking an atom and moving it to another compartment.
const info = row();
info.id = 'hm-atom';
const moveTo = element('select', { id: 'hm-move-to' });
[...NAMES, 'none'].forEach((n) => moveTo.append(element('option', { value: n }, n)));
const move = element('button', { id: 'hm-move', disabled: '' }, 'Move the atom');
const download = element('button', { id: 'hm-download' }, 'Download the edited recipe');
const edits = element('span', { id: 'hm-edits', style: 'margin-left:8px' });
if (byAtom) {
  info.textContent = 'Click a compartment to pick its atom.';
  row().append('Move to ', moveTo, ' ', move, ' ', download, edits);
} else {
  info.textContent = 'The compartments come from a label map: no atoms to pick.';
}
const nameOf = (l) => (l > 0 ? NAMES[l - 1] : 'none');
function describe(a) {
  const k = atoms.keys.slice(3 * a, 3 * a + 3).map((x) => x.toFixed(1));
  info.textContent =
    `Atom ${a + 1} of ${atoms.label.length}: ${nameOf(atoms.label[a])}` +
    (atoms.label[a] !== original[a] ? ` (was ${nameOf(original[a])})` : '') +
    `, ${atoms.volume[a].toFixed(2)} mL, key (${k.join(', ')}) mm`;
  info.dataset.atom = String(a);
  info.dataset.compartment = nameOf(atoms.label[a]);
}
const raycaster = new THREE.Raycaster();
function atomAt(clientX, clientY) {
  const r = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(((clientX - r.left) / r.width) * 2 - 1, -((clientY - r.top) / r.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const planes = compartments.object.material.clippingPlanes || [];
  for (const hit of raycaster.intersectObject(compartments.object)) {
    if (planes.some((p) => p.distanceToPoint(hit.point) < 0)) continue; // clipped away
    return compartments.values[compartments.faceOfHit(hit)];
  }
  return -1;
}
let down = null;
renderer.domElement.addEventListener('pointerdown', (e) => (down = [e.clientX, e.clientY]));
renderer.domElement.addEventListener('pointerup', (e) => {
  if (!byAtom || !down || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 3) return; // a drag
  const a = atomAt(e.clientX, e.clientY);
  if (a < 0) return;
  selected = a;
  describe(a);
  moveTo.value = nameOf(atoms.label[a]);
  move.disabled = false;
  paintCompartments();
  render();
});
move.addEventListener('click', () => {
  if (selected < 0) return;
  atoms.label[selected] = moveTo.value === 'none' ? 0 : NAMES.indexOf(moveTo.value) + 1;
  describe(selected);
  const moved = atoms.label.filter((l, i) => l !== original[i]).length;
  edits.textContent = `${moved} atom${moved === 1 ? '' : 's'} moved`;
  paintCompartments();
  render();
});
// The recipe with each moved atom's key in the list of its new compartment.
function editedRecipe() {
  const recipe = JSON.parse(JSON.stringify(data.recipe));
  const lists = recipe.segment.assignments;
  for (let a = 0; a < atoms.label.length; ++a) {
    if (atoms.label[a] === original[a]) continue;
    const key = atoms.keys.slice(3 * a, 3 * a + 3);
    const from = lists[nameOf(original[a])];
    const i = from.findIndex((k) => k[0] === key[0] && k[1] === key[1] && k[2] === key[2]);
    if (i >= 0) from.splice(i, 1);
    (lists[nameOf(atoms.label[a])] ||= []).push(key);
  }
  return recipe;
}
download.addEventListener('click', () => {
  const blob = new Blob([JSON.stringify(editedRecipe(), null, 2) + '\n'], { type: 'application/json' });
  const a = element('a', { href: URL.createObjectURL(blob), download: 'recipe.json' });
  document.body.append(a);
  a.click();
  a.remove();
});

// Curation's clusters at any rho: the saddles by h descending, each cluster keeping its largest
// maximum; two clusters merge iff the larger of their maxima <= rho * the saddle's h.
const rhoRow = row();
const PALETTE = [
  [0.86, 0.16, 0.16], [0.2, 0.35, 0.86], [0.96, 0.63, 0.12], [0.16, 0.78, 0.9], [0.9, 0.24, 0.78],
  [0.24, 0.75, 0.27], [0.55, 0.35, 0.2], [0.5, 0.2, 0.7], [0.9, 0.85, 0.2], [0.1, 0.5, 0.5],
];
let clusterAt = null;
if (curation) {
  const c = data.curation;
  const h = decode(c.h, Float64Array);
  const volume = decode(c.volume_mm3, Float64Array);
  const pairs = decode(c.saddles, Int32Array);
  const sh = decode(c.saddle_h, Float64Array);
  const n = h.length;
  const total = volume.reduce((s, v) => s + v, 0);
  const parent = new Int32Array(n);
  const hmax = new Float64Array(n);
  const find = (x) => {
    while (parent[x] !== x) x = parent[x] = parent[parent[x]];
    return x;
  };
  const vol = new Float64Array(n);
  const rank = new Int32Array(n); // per maximum: its cluster's place by volume (PALETTE.length: below the first ten)
  const rootRank = new Int32Array(n);
  const K = PALETTE.length;
  const top = new Int32Array(K); // the K largest clusters' roots, largest first
  clusterAt = (rho) => {
    for (let i = 0; i < n; ++i) parent[i] = i;
    hmax.set(h);
    for (let s = 0; s < sh.length; ++s) {
      const a = find(pairs[2 * s]);
      const b = find(pairs[2 * s + 1]);
      if (a === b || !(Math.max(hmax[a], hmax[b]) <= rho * sh[s])) continue;
      const r = Math.min(a, b);
      parent[Math.max(a, b)] = r;
      hmax[r] = Math.max(hmax[a], hmax[b]);
    }
    vol.fill(0);
    for (let i = 0; i < n; ++i) vol[find(i)] += volume[i];
    // The K largest clusters in order (by volume, ties by the smallest member, which is the
    // root: roots are visited in ascending order, so a tie goes after the one found first).
    let count = 0;
    let clusters = 0;
    for (let r = 0; r < n; ++r) {
      if (parent[r] !== r) continue;
      if (vol[r] >= 0.01 * total) clusters += 1;
      if (count === K && !(vol[r] > vol[top[K - 1]])) continue;
      let k = count < K ? count++ : K - 1;
      for (; k > 0 && vol[top[k - 1]] < vol[r]; --k) top[k] = top[k - 1];
      top[k] = r;
    }
    rootRank.fill(K);
    for (let k = 0; k < count; ++k) rootRank[top[k]] = k;
    for (let i = 0; i < n; ++i) rank[i] = rootRank[find(i)];
    return { clusters, largest_ml: count ? vol[top[0]] / 1000 : 0, rank };
  };
  const show = checkbox(rhoRow, 'hm-curation', "Curation's clusters at rho", false, (on) => {
    curation.object.visible = on;
    const box = { wall: 'hm-show-wall', 'cut vessels': 'hm-show-vessels', valves: 'hm-show-valves' };
    for (const p of parts) p.mesh.object.visible = !on && (p.name === 'compartments' || document.getElementById(box[p.name]).checked);
    if (on) recolour();
  });
  const lo = Math.log(1);
  const hi = Math.log(40);
  const slider = element('input', { type: 'range', id: 'hm-rho', min: 0, max: 1000, value: 0 });
  const rhoOf = () => Math.exp(lo + ((hi - lo) * slider.value) / 1000);
  slider.value = String(Math.round((1000 * (Math.log(c.rho_clean) - lo)) / (hi - lo)));
  const readout = element('span', { id: 'hm-rho-readout', style: 'margin-left:8px' });
  rhoRow.append(' ', slider, readout, ` (rho_clean ${c.rho_clean.toFixed(3)}, rho_split ${c.rho_split.toFixed(3)})`);
  // A rho given exactly (the test's sweep values) or by the slider.
  function recolour(rho = rhoOf()) {
    const t0 = performance.now();
    const k = clusterAt(rho);
    const values = curation.values;
    curation.paint((f) => {
      const r = k.rank[values[f]];
      return r < K ? PALETTE[r] : GREY;
    });
    const ms = performance.now() - t0;
    readout.textContent = `rho ${rho.toFixed(3)}: ${k.clusters} cluster${k.clusters === 1 ? '' : 's'} of at least 1 % of the blood, the largest ${k.largest_ml.toFixed(1)} mL (recoloured in ${ms.toFixed(1)} ms)`;
    readout.dataset.rho = String(rho);
    readout.dataset.clusters = String(k.clusters);
    readout.dataset.ms = String(ms);
    render();
  }
  slider.addEventListener('input', () => {
    if (!show.checked) show.click();
    recolour();
  });
  window.heartmeshRecolour = recolour;
  recolour(); // once at load (at rho_clean), so that the first move of the slider runs compiled code
}

paintCompartments();
setClip();
render();
// For the browser test and for scripts: the view's state.
window.heartmeshView = {
  ready: true,
  render,
  editedRecipe: byAtom ? editedRecipe : null,
  clusterAt,
  colours: COLOURS,
  valveColours: Object.fromEntries(Object.entries(VALVES).map(([tag, [name, c]]) => [name, c.map((x) => Math.round(255 * x))])),
  names: NAMES,
  faces: () => parts.reduce((s, p) => s + p.mesh.faces, 0) + (curation ? curation.faces : 0),
};
