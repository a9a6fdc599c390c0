// 3-D replay (three.js): payload as its real shape, UAVs, cables coloured by tension,
// reference paths, obstacles; play/pause, speed, time slider, orbiting camera.
//
// Frames: everything is built inside one group `world` in cotrans' world frame W (z DOWN,
// docs/notation.md). The group is rotated +90° about x, which maps W's (x, y, z) to three's
// (x, −z, y): a proper rotation (no mirror), with height −z pointing up on screen.
// Body attitudes are ZYX Euler angles, R = Rz(ψ) Ry(θ) Rx(φ) (eq. (3)) = three's order 'ZYX'.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { ConvexGeometry } from 'three/examples/jsm/geometries/ConvexGeometry.js';
import { PAYLOAD_COLOR, uavColor } from './data.js';

const SLACK_COLOR = new THREE.Color('#9a9a9a');

/// Tension colour map (low = blue, high = red), t in [0, 1].
export function tensionColor(t, out = new THREE.Color()) {
  const x = Math.min(1, Math.max(0, t));
  const stops = [[0, [0.19, 0.21, 0.58]], [0.35, [0.13, 0.57, 0.55]], [0.7, [0.99, 0.75, 0.2]], [1, [0.84, 0.1, 0.11]]];
  for (let k = 1; k < stops.length; ++k) {
    if (x <= stops[k][0]) {
      const [x0, c0] = stops[k - 1], [x1, c1] = stops[k];
      const f = (x - x0) / (x1 - x0);
      return out.setRGB(c0[0] + f * (c1[0] - c0[0]), c0[1] + f * (c1[1] - c0[1]), c0[2] + f * (c1[2] - c0[2]));
    }
  }
  return out.setRGB(...stops[stops.length - 1][1]);
}
export const TENSION_GRADIENT_CSS =
  'linear-gradient(to right, rgb(48,54,148), rgb(33,145,140) 35%, rgb(252,191,51) 70%, rgb(214,26,28))';

function vec(a) { return Array.isArray(a) && a.length >= 3 ? new THREE.Vector3(+a[0], +a[1], +a[2]) : null; }

/// Geometry of the payload in its body frame L: the scenario's shape, or the convex hull of
/// the attachment points (never derived from the inertia).
export function payloadGeometry(scenario) {
  const shape = scenario && scenario.payload && scenario.payload.shape;
  if (shape && Array.isArray(shape.box) && shape.box.length === 3) {
    const [sx, sy, sz] = shape.box.map(Number);
    return { geometry: new THREE.BoxGeometry(sx, sy, sz), kind: 'box' };
  }
  if (shape && shape.prism && Array.isArray(shape.prism.vertices) && shape.prism.vertices.length >= 3) {
    const h = Number(shape.prism.height) || 0.05;
    const s = new THREE.Shape(shape.prism.vertices.map((v) => new THREE.Vector2(+v[0], +v[1])));
    const g = new THREE.ExtrudeGeometry(s, { depth: h, bevelEnabled: false });
    g.translate(0, 0, -h / 2);  // centred on the payload frame's xy plane
    return { geometry: g, kind: 'prism' };
  }
  const pts = (scenario.quadrotors || []).map((q) => vec(q && q.attachment)).filter(Boolean);
  return { geometry: hullGeometry(pts), kind: 'hull' };
}

/// Convex hull of points; a flat polygon (thin slab) when they are coplanar.
function hullGeometry(pts) {
  if (pts.length < 3) return new THREE.SphereGeometry(0.1, 16, 12);
  const c = pts.reduce((a, p) => a.add(p), new THREE.Vector3()).divideScalar(pts.length);
  // A plane through three well-spread points; coplanar when every point lies on it.
  let n = null;
  for (let a = 0; a < pts.length && !n; ++a) {
    for (let b = a + 1; b < pts.length && !n; ++b) {
      for (let d = b + 1; d < pts.length && !n; ++d) {
        const cr = new THREE.Vector3().subVectors(pts[b], pts[a]).cross(new THREE.Vector3().subVectors(pts[d], pts[a]));
        if (cr.length() > 1e-9) n = cr.normalize();
      }
    }
  }
  if (!n) return new THREE.SphereGeometry(0.1, 16, 12);
  const span = Math.max(...pts.map((p) => p.distanceTo(c)));
  const off = Math.max(...pts.map((p) => Math.abs(n.dot(new THREE.Vector3().subVectors(p, c)))));
  if (pts.length >= 4 && off > 1e-3 * span) return new ConvexGeometry(pts);
  // Coplanar: 2-D hull in the plane, extruded 2% of the span.
  const u = new THREE.Vector3().subVectors(pts[0], c);
  if (u.length() < 1e-12) u.set(1, 0, 0);
  u.sub(n.clone().multiplyScalar(n.dot(u))).normalize();
  const v = new THREE.Vector3().crossVectors(n, u);
  const p2 = pts.map((p) => { const d = new THREE.Vector3().subVectors(p, c); return new THREE.Vector2(d.dot(u), d.dot(v)); });
  const hull = hull2d(p2);
  const depth = 0.02 * span;
  const g = new THREE.ExtrudeGeometry(new THREE.Shape(hull), { depth, bevelEnabled: false });
  g.translate(0, 0, -depth / 2);
  const m = new THREE.Matrix4().makeBasis(u, v, n).setPosition(c);
  g.applyMatrix4(m);
  return g;
}

function hull2d(p) {
  const s = [...p].sort((a, b) => a.x - b.x || a.y - b.y);
  const cross = (o, a, b) => (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
  const lower = [], upper = [];
  for (const q of s) { while (lower.length >= 2 && cross(lower[lower.length - 2], lower[lower.length - 1], q) <= 0) lower.pop(); lower.push(q); }
  for (const q of s.reverse()) { while (upper.length >= 2 && cross(upper[upper.length - 2], upper[upper.length - 1], q) <= 0) upper.pop(); upper.push(q); }
  return lower.slice(0, -1).concat(upper.slice(0, -1));
}

/// A quadrotor: plus-frame arms (rotors front, right, rear, left, as in Remark 8), four
/// rotor discs and a body; size from the arm length.
function makeQuadrotor(color, arm) {
  const g = new THREE.Group();
  const mat = new THREE.MeshLambertMaterial({ color });
  const dark = new THREE.MeshLambertMaterial({ color: '#333333' });
  for (const ang of [0, Math.PI / 2]) {
    const a = new THREE.Mesh(new THREE.BoxGeometry(2 * arm, 0.03, 0.02), dark);
    a.rotation.z = ang;
    g.add(a);
  }
  g.add(new THREE.Mesh(new THREE.BoxGeometry(0.12, 0.12, 0.06), mat));
  const disc = new THREE.CylinderGeometry(0.4 * arm, 0.4 * arm, 0.01, 20);
  for (let k = 0; k < 4; ++k) {
    const r = new THREE.Mesh(disc, mat);
    const ang = k * Math.PI / 2;  // front (+x), right (+y), rear, left
    // Rotors sit on the body's −z side (up, since thrust acts along −e_z of the body).
    r.position.set(arm * Math.cos(ang), arm * Math.sin(ang), -0.03);
    r.rotation.x = Math.PI / 2;  // cylinder axis (local y) onto the body z axis
    g.add(r);
  }
  return g;
}

function polyline(data, names, material, step = 1) {
  const [cx, cy, cz] = names.map((n) => data.col(n));
  if (!cx || !cy || !cz) return null;
  const pts = [];
  for (let k = 0; k < data.n; k += step) {
    if (cx[k] === null || cy[k] === null || cz[k] === null) continue;
    pts.push(new THREE.Vector3(cx[k], cy[k], cz[k]));
  }
  const geo = new THREE.BufferGeometry().setFromPoints(pts);
  const l = new THREE.Line(geo, material);
  if (material.isLineDashedMaterial) l.computeLineDistances();
  return l;
}

function finite(v) { return v !== null && v !== undefined && Number.isFinite(v); }

export class Replay {
  constructor(container, data) {
    this.data = data;
    this.container = container;
    this.index = 0;
    this.renderCount = 0;
    this.needsRender = true;

    const scenario = data.scenario();
    this.renderer = new THREE.WebGLRenderer({ antialias: true });
    this.renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
    this.renderer.setClearColor('#f4f6f8');
    container.append(this.renderer.domElement);
    this.renderer.domElement.id = 'replay-canvas';

    this.scene = new THREE.Scene();
    this.scene.add(new THREE.HemisphereLight('#ffffff', '#888888', 1.6));
    const sun = new THREE.DirectionalLight('#ffffff', 1.4);
    sun.position.set(5, 12, 8);
    this.scene.add(sun);

    this.world = new THREE.Group();
    this.world.rotation.x = Math.PI / 2;  // W (z down) -> three (y up), see header
    this.scene.add(this.world);
    this.world.add(new THREE.AxesHelper(1.0));  // x red, y green, z (down) blue

    const N = data.numUavs;
    const quads = Array.isArray(scenario.quadrotors) ? scenario.quadrotors : [];
    this.attach = [];
    for (let i = 1; i <= N; ++i) this.attach.push(vec(quads[i - 1] && quads[i - 1].attachment) || new THREE.Vector3());

    // Payload: shape, edges, attachment points.
    this.payload = new THREE.Group();
    const pg = payloadGeometry(scenario);
    this.payloadKind = pg.kind;
    this.payload.add(new THREE.Mesh(pg.geometry, new THREE.MeshLambertMaterial({
      color: '#8d99ae', transparent: true, opacity: 0.85 })));
    this.payload.add(new THREE.LineSegments(new THREE.EdgesGeometry(pg.geometry, 20),
      new THREE.LineBasicMaterial({ color: PAYLOAD_COLOR })));
    const dot = new THREE.SphereGeometry(0.04, 12, 8);
    this.attach.forEach((r, k) => {
      const s = new THREE.Mesh(dot, new THREE.MeshLambertMaterial({ color: uavColor(k + 1) }));
      s.position.copy(r);
      this.payload.add(s);
    });
    this.world.add(this.payload);

    // UAVs.
    const arm = Number(quads[0] && quads[0].rotor && quads[0].rotor.arm_length) || 0.2;  // Remark 8 l_i
    this.uavs = [];
    for (let i = 1; i <= N; ++i) {
      const q = makeQuadrotor(uavColor(i), arm);
      this.world.add(q);
      this.uavs.push(q);
    }

    // Cables: one segment each, colour by tension.
    this.cables = [];
    this.tMax = 0;
    for (let i = 1; i <= N; ++i) {
      const c = data.col(`T${i}`);
      if (c) for (const v of c) if (finite(v) && v > this.tMax) this.tMax = v;
    }
    for (let i = 1; i <= N; ++i) {
      const geo = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3()]);
      const l = new THREE.Line(geo, new THREE.LineBasicMaterial({ color: '#555555' }));
      this.world.add(l);
      this.cables.push(l);
    }

    // Paths: references dashed, actual paths solid and revealed up to the current time.
    const step = Math.max(1, Math.floor(data.n / 2000));
    this.trails = [];
    const ref = polyline(data, ['xdL', 'ydL', 'zdL'], new THREE.LineDashedMaterial({ color: '#000000', dashSize: 0.25, gapSize: 0.15 }), step);
    if (ref) this.world.add(ref);
    const pl = polyline(data, ['xL', 'yL', 'zL'], new THREE.LineBasicMaterial({ color: PAYLOAD_COLOR }));
    if (pl) { this.world.add(pl); this.trails.push(pl); }
    for (let i = 1; i <= N; ++i) {
      const r = polyline(data, [`xd${i}`, `yd${i}`, `zd${i}`], new THREE.LineDashedMaterial({ color: uavColor(i), dashSize: 0.25, gapSize: 0.15 }), step);
      if (r) this.world.add(r);
      const a = polyline(data, [`x${i}`, `y${i}`, `z${i}`], new THREE.LineBasicMaterial({ color: uavColor(i) }));
      if (a) { this.world.add(a); this.trails.push(a); }
    }
    // Desired positions now: translucent spheres.
    this.refMarkers = [];
    const ghost = new THREE.SphereGeometry(0.07, 12, 8);
    for (let i = 0; i <= N; ++i) {
      const m = new THREE.Mesh(ghost, new THREE.MeshBasicMaterial({
        color: i === 0 ? '#000000' : uavColor(i), transparent: true, opacity: 0.45 }));
      this.world.add(m);
      this.refMarkers.push(m);
    }

    // Camera and ground grid frame the flight (paths and bodies), not the obstacles.
    this.scene.updateMatrixWorld(true);
    const box = new THREE.Box3().setFromObject(this.world);
    const size = box.getSize(new THREE.Vector3());
    const centre = box.getCenter(new THREE.Vector3());
    const span = Math.max(size.x, size.y, size.z, 1);
    const grid = new THREE.GridHelper(Math.ceil(span * 1.4), Math.ceil(span * 1.4), '#b8c0c8', '#dde2e6');
    grid.position.set(centre.x, box.min.y - 0.05 * span, centre.z);
    this.scene.add(grid);

    // Obstacles: vertical cylinders, centre [x, y], radius, z range.
    this.obstacles = [];
    for (const ob of Array.isArray(scenario.obstacles) ? scenario.obstacles : []) {
      if (!ob || !Array.isArray(ob.center) || !(ob.radius > 0)) continue;
      const z = Array.isArray(ob.z) && ob.z.length === 2 ? ob.z.map(Number) : [this.zRange()[0], this.zRange()[1]];
      const h = Math.abs(z[1] - z[0]) || 1;
      const m = new THREE.Mesh(new THREE.CylinderGeometry(ob.radius, ob.radius, h, 40, 1, false),
        new THREE.MeshLambertMaterial({ color: '#b08968', transparent: true, opacity: 0.35, depthWrite: false }));
      m.rotation.x = Math.PI / 2;  // cylinder axis (local y) onto world z
      m.position.set(+ob.center[0], +ob.center[1], (z[0] + z[1]) / 2);
      this.world.add(m);
      this.obstacles.push(m);
    }

    this.camera = new THREE.PerspectiveCamera(45, 1, 0.01, span * 50);
    const radius = 0.5 * size.length();
    const dist = 0.85 * radius / Math.sin(THREE.MathUtils.degToRad(45 / 2));
    this.camera.position.copy(centre).addScaledVector(new THREE.Vector3(0.9, 0.6, 1.1).normalize(), dist);
    this.followDistance = 3 * Math.max(1, ...quads.map((q) => Number(q && q.cable_length) || 0)) + 2;
    this.follow = false;
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.copy(centre);
    this.controls.update();
    this.controls.addEventListener('change', () => { this.needsRender = true; });

    this.resize();
    new ResizeObserver(() => this.resize()).observe(container);
    this.setIndex(0);
  }

  zRange() {
    let lo = Infinity, hi = -Infinity;
    for (const n of ['zL', ...this.uavs.map((_, k) => `z${k + 1}`)]) {
      const c = this.data.col(n);
      if (c) for (const v of c) if (finite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    }
    return Number.isFinite(lo) ? [lo - 1, hi + 1] : [-1, 1];
  }

  resize() {
    const w = Math.max(200, this.container.clientWidth), h = Math.max(200, this.container.clientHeight);
    if (w === this.width && h === this.height) return;  // a resize reallocates the drawing buffer
    this.width = w;
    this.height = h;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.needsRender = true;
  }

  /// Poses every object at output sample k.
  setIndex(k) {
    const d = this.data;
    k = Math.max(0, Math.min(d.n - 1, k | 0));
    this.index = k;
    const v = (n) => { const c = d.col(n); return c && finite(c[k]) ? c[k] : 0; };
    this.payload.position.set(v('xL'), v('yL'), v('zL'));
    this.payload.rotation.set(v('phiL'), v('thetaL'), v('psiL'), 'ZYX');
    this.payload.updateMatrixWorld(true);
    this.refMarkers[0].position.set(v('xdL'), v('ydL'), v('zdL'));
    const a = new THREE.Vector3();
    for (let i = 1; i <= this.uavs.length; ++i) {
      const q = this.uavs[i - 1];
      q.position.set(v(`x${i}`), v(`y${i}`), v(`z${i}`));
      q.rotation.set(v(`phi${i}`), v(`theta${i}`), v(`psi${i}`), 'ZYX');
      this.refMarkers[i].position.set(v(`xd${i}`), v(`yd${i}`), v(`zd${i}`));
      // Attachment point a_i = p_L + R_WL r_i (payload group's local -> world group).
      a.copy(this.attach[i - 1]).applyEuler(this.payload.rotation).add(this.payload.position);
      const cable = this.cables[i - 1];
      const pos = cable.geometry.attributes.position;
      pos.setXYZ(0, q.position.x, q.position.y, q.position.z);
      pos.setXYZ(1, a.x, a.y, a.z);
      pos.needsUpdate = true;
      cable.geometry.computeBoundingSphere();
      const T = d.col(`T${i}`);
      const tension = T && finite(T[k]) ? T[k] : null;
      if (tension === null || tension <= 1e-9) cable.material.color.copy(SLACK_COLOR);
      else tensionColor(this.tMax > 0 ? tension / this.tMax : 0, cable.material.color);
    }
    for (const tr of this.trails) tr.geometry.setDrawRange(0, k + 1);
    if (this.follow) this.trackPayload(false);
    this.needsRender = true;
  }

  /// Camera follows the payload (orbit target on it); `zoom` also moves in close.
  setFollow(on) {
    this.follow = on;
    if (on) this.trackPayload(true);
    this.needsRender = true;
  }

  trackPayload(zoom) {
    const target = this.payload.getWorldPosition(new THREE.Vector3());
    if (zoom) {
      const dir = new THREE.Vector3().subVectors(this.camera.position, this.controls.target).normalize();
      this.camera.position.copy(target).addScaledVector(dir, this.followDistance);
    } else {
      this.camera.position.add(new THREE.Vector3().subVectors(target, this.controls.target));
    }
    this.controls.target.copy(target);
    this.controls.update();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
    this.needsRender = false;
    ++this.renderCount;
  }
}
