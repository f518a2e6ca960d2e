// The live 3D view (three.js): the floor grid (world z up, metres), each rig camera as a frustum with
// its name, the markers as spheres labelled with their IDs and coloured by provenance (measured,
// predicted by the causal filler, filled offline), short trails, each marker's 95 % uncertainty
// ellipsoid where it is larger than the sphere, and rigid bodies as axes.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

export const PROVENANCE_COLOURS = { measured: 0x35e06b, predicted: 0xff9f1a, filled: 0x4aa3ff };
const TRAIL = 40;  // positions kept per marker

function label(text, colour = '#ffffff', size = 0.1) {
  const canvas = document.createElement('canvas');
  canvas.width = 128;
  canvas.height = 48;
  const ctx = canvas.getContext('2d');
  ctx.font = 'bold 30px sans-serif';
  ctx.fillStyle = colour;
  ctx.textBaseline = 'middle';
  ctx.fillText(text, 4, 24);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(canvas), depthTest: false }));
  sprite.scale.set(size * 128 / 48, size, 1);
  return sprite;
}

// Frustum lines of a camera: centre to the image corners at `depth` metres.
export function frustumPoints(cam, depth) {
  const R = cam.R;  // cam_from_world, row-major: world = centre + R^T * p_cam
  const toWorld = (x, y, z) => new THREE.Vector3(
    cam.centre[0] + R[0] * x + R[3] * y + R[6] * z,
    cam.centre[1] + R[1] * x + R[4] * y + R[7] * z,
    cam.centre[2] + R[2] * x + R[5] * y + R[8] * z);
  const corner = (u, v) => toWorld((u - cam.cx) / cam.fx * depth, (v - cam.cy) / cam.fy * depth, depth);
  const c = toWorld(0, 0, 0);
  const k = [corner(0, 0), corner(cam.width, 0), corner(cam.width, cam.height), corner(0, cam.height)];
  return [c, k[0], c, k[1], c, k[2], c, k[3], k[0], k[1], k[1], k[2], k[2], k[3], k[3], k[0]];
}

export class Scene3D {
  constructor(root) {
    this.root = root;
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x15181d);
    this.camera = new THREE.PerspectiveCamera(50, 1, 0.05, 100);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(3.2, -4.2, 2.6);
    try {
      this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    } catch (e) {
      this.error = `3D view unavailable: ${e.message}`;
      root.textContent = this.error;
      this.renderer = null;
    }
    const grid = new THREE.GridHelper(6, 12, 0x555a66, 0x30343c);
    grid.rotation.x = Math.PI / 2;  // into the floor plane z = 0
    this.scene.add(grid);
    this.scene.add(new THREE.AxesHelper(0.5));
    this.cameraGroup = new THREE.Group();
    this.markerGroup = new THREE.Group();
    this.bodyGroup = new THREE.Group();
    this.scene.add(this.cameraGroup, this.markerGroup, this.bodyGroup);
    this.markers = new Map();  // id -> { mesh, label, trail, line, prov, p, ellipsoid }
    this.sphere = new THREE.SphereGeometry(0.03, 16, 12);
    this.unitSphere = new THREE.SphereGeometry(1, 16, 12);
    this.ellipsoidMaterial = new THREE.MeshBasicMaterial({ color: 0xffffff, wireframe: true, transparent: true, opacity: 0.35 });
    this.materials = {};
    for (const [k, c] of Object.entries(PROVENANCE_COLOURS)) this.materials[k] = new THREE.MeshBasicMaterial({ color: c });
    if (this.renderer) {
      root.appendChild(this.renderer.domElement);
      this.controls = new OrbitControls(this.camera, this.renderer.domElement);
      this.controls.target.set(0, 0, 0.9);
      this.controls.update();
      this.controls.addEventListener('start', () => { this.userMoved = true; });
      new ResizeObserver(() => this.resize()).observe(root);
      this.resize();
      const loop = () => {
        this.renderer.render(this.scene, this.camera);
        requestAnimationFrame(loop);
      };
      requestAnimationFrame(loop);
    }
  }

  resize() {
    const w = Math.max(100, this.root.clientWidth), h = Math.max(100, this.root.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.frameAll();
  }

  // Points the view at the box around `points` (THREE.Vector3) from the usual direction (south-east,
  // above), far enough that the whole box fits the field of view both ways.
  fit(points) {
    if (points.length === 0) return;
    const box = new THREE.Box3().setFromPoints(points);
    const centre = box.getCenter(new THREE.Vector3());
    const radius = Math.max(0.5, box.getBoundingSphere(new THREE.Sphere()).radius);
    const half = THREE.MathUtils.degToRad(this.camera.fov / 2);
    const halfMin = Math.min(half, Math.atan(Math.tan(half) * this.camera.aspect));
    const distance = 1.1 * radius / Math.sin(halfMin);
    const direction = new THREE.Vector3(0.55, -0.72, 0.42).normalize();
    this.camera.position.copy(centre).addScaledVector(direction, distance);
    this.camera.near = Math.max(0.01, distance / 200);
    this.camera.far = distance * 10;
    this.camera.updateProjectionMatrix();
    this.controls?.target.copy(centre);
    this.controls?.update();
  }

  // The default framing: every camera (centre and frustum) and the markers seen so far, until the
  // user moves the view.
  frameAll() {
    if (this.userMoved) return;
    const points = [new THREE.Vector3(0, 0, 0)];
    for (const cam of this.cameraList ?? []) points.push(...frustumPoints(cam, 0.4));
    for (const e of this.markers.values()) points.push(new THREE.Vector3(...e.p));
    this.fit(points);
  }

  // Which of the cameras' centres and the markers are inside the view now (the state hook reads it).
  framing() {
    this.camera.updateMatrixWorld();
    const inside = (p) => {
      const v = new THREE.Vector3(...p).project(this.camera);
      return Math.abs(v.x) <= 1 && Math.abs(v.y) <= 1 && v.z > -1 && v.z < 1;
    };
    return {
      cameras: (this.cameraList ?? []).map((c) => ({ name: c.name, inside: inside(c.centre) })),
      markers: [...this.markers.values()].map((e) => inside(e.p)),
    };
  }

  setCameras(cameras, colour = 0x9aa4b5) {
    this.cameraList = cameras;
    this.framedMarkers = false;
    this.cameraGroup.clear();
    for (const cam of cameras) {
      const geometry = new THREE.BufferGeometry().setFromPoints(frustumPoints(cam, 0.4));
      this.cameraGroup.add(new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: colour })));
      const name = label(cam.name, '#c8d0dc', 0.12);
      name.position.set(cam.centre[0], cam.centre[1], cam.centre[2] + 0.15);
      this.cameraGroup.add(name);
    }
    this.frameAll();
  }

  // A marker's 95 % uncertainty ellipsoid at true scale (ell: its semi-axes as the columns of a
  // row-major 3x3 matrix, metres; null or absent: unknown), hidden where it is no larger than the sphere.
  setEllipsoid(e, m) {
    const a = m.ell;
    if (!e.ellipsoid) {
      e.ellipsoid = new THREE.Mesh(this.unitSphere, this.ellipsoidMaterial);
      e.ellipsoid.matrixAutoUpdate = false;
      this.markerGroup.add(e.ellipsoid);
    }
    const largest = a ? Math.max(...[0, 1, 2].map((c) => Math.hypot(a[c], a[3 + c], a[6 + c]))) : 0;
    e.ellipsoid.visible = largest > 0.03;
    e.size = largest;
    if (!e.ellipsoid.visible) return;
    e.ellipsoid.matrix.set(a[0], a[1], a[2], m.p[0], a[3], a[4], a[5], m.p[1], a[6], a[7], a[8], m.p[2], 0, 0, 0, 1);
    e.ellipsoid.matrixWorldNeedsUpdate = true;
  }

  // markers: [{id, p: [x, y, z], prov, ell}]; bodies: [{name, tracked, q: [w, x, y, z], t}]
  update(markers, bodies = []) {
    const seen = new Set();
    for (const m of markers) {
      seen.add(m.id);
      let e = this.markers.get(m.id);
      if (!e) {
        e = { mesh: new THREE.Mesh(this.sphere, this.materials.measured), label: label(String(m.label ?? m.id)), trail: [] };
        const trailGeometry = new THREE.BufferGeometry();
        trailGeometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3 * TRAIL), 3));
        e.line = new THREE.Line(trailGeometry, new THREE.LineBasicMaterial({ color: 0x6b7bff, transparent: true, opacity: 0.6 }));
        this.markerGroup.add(e.mesh, e.label, e.line);
        this.markers.set(m.id, e);
      }
      e.prov = m.prov;
      e.p = m.p;
      e.mesh.material = this.materials[m.prov] ?? this.materials.measured;
      e.mesh.position.set(m.p[0], m.p[1], m.p[2]);
      e.label.position.set(m.p[0], m.p[1], m.p[2] + 0.06);
      this.setEllipsoid(e, m);
      e.trail.push(new THREE.Vector3(m.p[0], m.p[1], m.p[2]));
      if (e.trail.length > TRAIL) e.trail.shift();
      const attr = e.line.geometry.getAttribute('position');
      e.trail.forEach((v, i) => attr.setXYZ(i, v.x, v.y, v.z));
      attr.needsUpdate = true;
      e.line.geometry.setDrawRange(0, e.trail.length);
      e.line.geometry.computeBoundingSphere();
    }
    for (const [id, e] of this.markers) {
      if (seen.has(id)) continue;
      this.markerGroup.remove(e.mesh, e.label, e.line);
      if (e.ellipsoid) this.markerGroup.remove(e.ellipsoid);
      e.line.geometry.dispose();
      this.markers.delete(id);
    }
    if (!this.framedMarkers && markers.length > 0) {
      this.framedMarkers = true;  // once: markers that wander later do not move the view
      this.frameAll();
    }
    this.bodyGroup.clear();
    for (const b of bodies) {
      if (!b.tracked) continue;
      const axes = new THREE.AxesHelper(0.2);
      axes.position.set(b.t[0], b.t[1], b.t[2]);
      axes.quaternion.set(b.q[1], b.q[2], b.q[3], b.q[0]);
      const name = label(b.name, '#ffe066');
      name.position.set(b.t[0], b.t[1], b.t[2] + 0.25);
      this.bodyGroup.add(axes, name);
    }
  }

  clearTrails() {
    for (const e of this.markers.values()) e.trail = [];
  }

  // What the scene holds now (the page's state hook reads it).
  snapshot() {
    return [...this.markers.entries()].map(([id, e]) => ({ id, prov: e.prov, p: e.p, ellipsoid: e.size ?? 0 }));
  }
}
