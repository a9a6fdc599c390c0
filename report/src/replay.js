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

/// An opaque surface. It is flagged transparent (at opacity 1) like the translucent ones, so that
/// every mesh of the scene shares one shader program: three compiles opaque and transparent
/// materials into different programs, and on a software rasteriser each program costs about a
/// tenth of a second before the first frame. Depth writes stay on, so it still hides what is
/// behind it.
function solid(color) {
  return new THREE.MeshLambertMaterial({ color, transparent: true, opacity: 1 });
}

/// A quadrotor: plus-frame arms (rotors front, right, rear, left, as in Remark 8), four
/// rotor discs and a body; size from the arm length.
function makeQuadrotor(color, arm) {
  const g = new THREE.Group();
  const mat = solid(color);
  const dark = solid('#333333');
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

/// Positions [x0, y0, z0, x1, ...] of columns (x, y, z) every `step` samples, nulls skipped.
function columnPositions(data, names, step = 1) {
  const [cx, cy, cz] = names.map((n) => data.col(n));
  if (!cx || !cy || !cz) return null;
  const out = new Float32Array(3 * Math.ceil(data.n / step));
  let m = 0;
  for (let k = 0; k < data.n; k += step) {
    const x = cx[k], y = cy[k], z = cz[k];
    if (x === null || y === null || z === null) continue;
    out[m++] = x; out[m++] = y; out[m++] = z;
  }
  return out.subarray(0, m);
}

function lineGeometry(positions) {
  return new THREE.BufferGeometry().setAttribute('position', new THREE.BufferAttribute(positions, 3));
}

function polyline(data, names, material, step = 1) {
  const p = columnPositions(data, names, step);
  return p ? new THREE.Line(lineGeometry(p), material) : null;
}

/// A dashed path as separate segments of one plain line material (dash and gap lengths along
/// the path). Same look as LineDashedMaterial, without its extra shader program: every line of
/// the scene shares one program, which matters on a software rasteriser (shader compilation
/// dominates the first frame there).
function dashedPolyline(data, names, material, dash, gap, step = 1) {
  const p = columnPositions(data, names, step);
  if (!p || p.length < 6) return null;
  const out = [];
  const period = dash + gap;
  let l0 = 0;  // arc length at the start of the current segment
  for (let k = 3; k < p.length; k += 3) {
    const ax = p[k - 3], ay = p[k - 2], az = p[k - 1];
    const dx = p[k] - ax, dy = p[k + 1] - ay, dz = p[k + 2] - az;
    const len = Math.hypot(dx, dy, dz);
    const l1 = l0 + len;
    // Dash j covers arc length [j * period, j * period + dash]; emit its part on this segment.
    for (let j = Math.floor(l0 / period); len > 0 && j * period < l1; ++j) {
      const s0 = Math.max(l0, j * period), s1 = Math.min(l1, j * period + dash);
      if (s1 <= s0) continue;
      const f0 = (s0 - l0) / len, f1 = (s1 - l0) / len;
      out.push(ax + f0 * dx, ay + f0 * dy, az + f0 * dz, ax + f1 * dx, ay + f1 * dy, az + f1 * dz);
    }
    l0 = l1;
  }
  return out.length ? new THREE.LineSegments(lineGeometry(new Float32Array(out)), material) : null;
}

/// Line segments [a0, b0, a1, b1, ...] in one colour.
function segments(points, color) {
  return new THREE.LineSegments(new THREE.BufferGeometry().setFromPoints(points), new THREE.LineBasicMaterial({ color }));
}

/// Axes of length `len` at the origin, x red, y green, z blue (as three's AxesHelper, but
/// with the scene's one line program instead of a vertex-colour one).
function axes(len) {
  const g = new THREE.Group();
  const o = new THREE.Vector3();
  g.add(segments([o, new THREE.Vector3(len, 0, 0)], '#ff0000'));
  g.add(segments([o, new THREE.Vector3(0, len, 0)], '#00ff00'));
  g.add(segments([o, new THREE.Vector3(0, 0, len)], '#0000ff'));
  return g;
}

/// A square grid in three's xz plane (size, divisions), centre lines darker, as GridHelper.
function grid(size, divisions, centreColor, lineColor) {
  const half = size / 2, stepSize = size / divisions;
  const centre = [], lines = [];
  for (let k = 0; k <= divisions; ++k) {
    const c = -half + k * stepSize;
    const dst = Math.abs(c) < 1e-9 * size ? centre : lines;
    dst.push(new THREE.Vector3(-half, 0, c), new THREE.Vector3(half, 0, c));
    dst.push(new THREE.Vector3(c, 0, -half), new THREE.Vector3(c, 0, half));
  }
  const g = new THREE.Group();
  if (lines.length) g.add(segments(lines, lineColor));
  if (centre.length) g.add(segments(centre, centreColor));
  return g;
}

/// A canvas of w x h device pixels with its WebGL2 context: multisampled unless the browser
/// reports a major performance caveat (a software rasteriser such as SwiftShader), where
/// multisampling costs far more than it gives. The size is set before the context exists:
/// resizing a live WebGL canvas reallocates its drawing buffers.
function makeCanvas(w, h) {
  const attrs = { alpha: false, depth: true, stencil: false, premultipliedAlpha: true,
    preserveDrawingBuffer: false, powerPreference: 'default' };
  const canvas = () => Object.assign(document.createElement('canvas'), { width: w, height: h });
  let c = canvas();
  const fast = c.getContext('webgl2', { ...attrs, antialias: true, failIfMajorPerformanceCaveat: true });
  if (fast) return { canvas: c, gl: fast, software: false };
  let gl = c.getContext('webgl2', { ...attrs, antialias: false });
  if (!gl) { c = canvas(); gl = c.getContext('webgl2', { ...attrs, antialias: false }); }  // a fresh canvas, in case
  if (!gl) throw new Error('WebGL 2 is not available in this browser: the 3-D replay cannot be shown');
  return { canvas: c, gl, software: true };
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
    // The canvas comes with its final size (three then works in device pixels: its pixel
    // ratio stays 1, see resize()).
    this.pixelRatio = Math.min(2, window.devicePixelRatio || 1);
    const [w0, h0] = this.viewSize();
    const { canvas, gl, software } = makeCanvas(Math.round(w0 * this.pixelRatio), Math.round(h0 * this.pixelRatio));
    canvas.id = 'replay-canvas';
    container.append(canvas);
    this.software = software;
    this.renderer = new THREE.WebGLRenderer({ canvas, context: gl });
    this.renderer.setClearColor('#f4f6f8');

    this.scene = new THREE.Scene();
    this.scene.add(new THREE.HemisphereLight('#ffffff', '#888888', 1.6));
    const sun = new THREE.DirectionalLight('#ffffff', 1.4);
    sun.position.set(5, 12, 8);
    this.scene.add(sun);

    this.world = new THREE.Group();
    this.world.rotation.x = Math.PI / 2;  // W (z down) -> three (y up), see header
    this.scene.add(this.world);
    this.world.add(axes(1.0));  // x red, y green, z (down) blue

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
      const s = new THREE.Mesh(dot, solid(uavColor(k + 1)));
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
    const ref = dashedPolyline(data, ['xdL', 'ydL', 'zdL'], new THREE.LineBasicMaterial({ color: '#000000' }), 0.25, 0.15, step);
    if (ref) this.world.add(ref);
    const pl = polyline(data, ['xL', 'yL', 'zL'], new THREE.LineBasicMaterial({ color: PAYLOAD_COLOR }));
    if (pl) { this.world.add(pl); this.trails.push(pl); }
    for (let i = 1; i <= N; ++i) {
      const r = dashedPolyline(data, [`xd${i}`, `yd${i}`, `zd${i}`], new THREE.LineBasicMaterial({ color: uavColor(i) }), 0.25, 0.15, step);
      if (r) this.world.add(r);
      const a = polyline(data, [`x${i}`, `y${i}`, `z${i}`], new THREE.LineBasicMaterial({ color: uavColor(i) }));
      if (a) { this.world.add(a); this.trails.push(a); }
    }
    // Desired positions now: translucent spheres (Lambert, like every mesh: one mesh program).
    this.refMarkers = [];
    const ghost = new THREE.SphereGeometry(0.07, 12, 8);
    for (let i = 0; i <= N; ++i) {
      const m = new THREE.Mesh(ghost, new THREE.MeshLambertMaterial({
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
    const ground = grid(Math.ceil(span * 1.4), Math.ceil(span * 1.4), '#b8c0c8', '#dde2e6');
    ground.position.set(centre.x, box.min.y - 0.05 * span, centre.z);
    this.scene.add(ground);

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

  viewSize() {
    return [Math.max(200, this.container.clientWidth), Math.max(200, this.container.clientHeight)];
  }

  resize() {
    const [w, h] = this.viewSize();
    if (w === this.width && h === this.height) return;
    this.width = w;
    this.height = h;
    // A resize reallocates the drawing buffers: only when the size in device pixels changes.
    const cw = Math.round(w * this.pixelRatio), ch = Math.round(h * this.pixelRatio);
    const canvas = this.renderer.domElement;
    if (canvas.width !== cw || canvas.height !== ch) this.renderer.setSize(cw, ch, false);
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
