// Pinpoint's live view: the part, its candidates, the pen tip with its trail and ε ball,
// the previewed grasp and its alternatives, the taught grasps; all in the part's (object)
// frame, drawn in millimetres. Data: GET /part once, GET /events (Server-Sent Events),
// commands by POST /command with the run's token.
import * as THREE from "three";
import { OrbitControls } from "three/addons/OrbitControls.js";

const token = document.querySelector('meta[name="pinpoint-token"]').content;
const $ = (id) => document.getElementById(id);
const MM = 1000; // scene units per metre
const TRAIL = 90; // tip positions in the trail
const state = { previews: 0, events: 0, part: null, best: null, selected: 0, taughtIds: new Set() };
// `?stop_after=N`: close the event stream after N previews (a still picture, for a
// screenshot or a headless browser whose virtual time waits for the network to go idle).
const stopAfter = Number(new URLSearchParams(location.search).get("stop_after")) || 0;

// Scene --------------------------------------------------------------------------------
let renderer = null;
try {
  renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
} catch (e) {
  $("renderer-state").textContent = "no WebGL here: numbers only (" + e.message + ")";
}
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x15181c);
const camera = new THREE.PerspectiveCamera(45, 1, 0.5, 20000);
camera.up.set(0, 0, 1);
camera.position.set(180, -220, 200);
scene.add(new THREE.AmbientLight(0xffffff, 0.55));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(200, -300, 500);
scene.add(sun);
scene.add(new THREE.AxesHelper(30));
let controls = null;
if (renderer) {
  $("scene").appendChild(renderer.domElement);
  controls = new OrbitControls(camera, renderer.domElement);
  controls.enableDamping = true;
}
const resize = () => {
  const el = $("scene");
  const w = Math.max(el.clientWidth, 1), h = Math.max(el.clientHeight, 1);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  if (renderer) renderer.setSize(w, h, false);
  if (renderer) { renderer.domElement.style.width = w + "px"; renderer.domElement.style.height = h + "px"; }
};
window.addEventListener("resize", resize);
resize();

const mm = (v) => new THREE.Vector3(v[0] * MM, v[1] * MM, v[2] * MM);
const quat = (q) => new THREE.Quaternion(q[0], q[1], q[2], q[3]);

// Pen tip, trail, ε ball.
const tip = new THREE.Mesh(new THREE.SphereGeometry(1.5, 16, 12), new THREE.MeshBasicMaterial({ color: 0xff4fd8 }));
tip.visible = false;
scene.add(tip);
const epsilonBall = new THREE.Mesh(new THREE.SphereGeometry(1, 24, 16),
  new THREE.MeshBasicMaterial({ color: 0xff4fd8, wireframe: true, transparent: true, opacity: 0.18 }));
epsilonBall.visible = false;
scene.add(epsilonBall);
const trailPositions = new Float32Array(TRAIL * 3);
const trailGeometry = new THREE.BufferGeometry();
trailGeometry.setAttribute("position", new THREE.BufferAttribute(trailPositions, 3));
trailGeometry.setDrawRange(0, 0);
scene.add(new THREE.Line(trailGeometry, new THREE.LineBasicMaterial({ color: 0xff9ff0 })));
let trailCount = 0;

// Gripper glyphs in the grasp frame (z = approach, the gripper behind the contact).
const glyphMaterial = (color, opacity) => new THREE.MeshStandardMaterial({ color, transparent: opacity < 1, opacity, roughness: 0.5 });
function suctionGlyph(material) {
  const g = new THREE.Group();
  const cup = new THREE.Mesh(new THREE.CylinderGeometry(10, 6, 8, 24, 1, true), material);
  cup.rotation.x = -Math.PI / 2; cup.position.z = -4;
  const shaft = new THREE.Mesh(new THREE.CylinderGeometry(3, 3, 60, 12), material);
  shaft.rotation.x = -Math.PI / 2; shaft.position.z = -38;
  g.add(cup, shaft);
  return g;
}
function jawGlyph(material, widthMm) {
  const g = new THREE.Group();
  const half = Math.max(widthMm, 4) / 2 + 3;
  for (const side of [-1, 1]) {
    const finger = new THREE.Mesh(new THREE.BoxGeometry(4, 12, 40), material);
    finger.position.set(side * half, 0, -8);
    g.add(finger);
  }
  const palm = new THREE.Mesh(new THREE.BoxGeometry(2 * half + 4, 14, 6), material);
  palm.position.z = -31;
  g.add(palm);
  return g;
}
function approachLine(grasp, color) {
  const geometry = new THREE.BufferGeometry().setFromPoints([mm(grasp.pre_grasp_in_object), mm(grasp.position_in_object)]);
  return new THREE.Line(geometry, new THREE.LineDashedMaterial({ color, dashSize: 4, gapSize: 3 }));
}
function graspGlyph(grasp, color, opacity) {
  const material = glyphMaterial(color, opacity);
  const body = grasp.gripper === "parallel_jaw" ? jawGlyph(material, (grasp.width_m || 0) * MM) : suctionGlyph(material);
  body.position.copy(mm(grasp.position_in_object));
  body.quaternion.copy(quat(grasp.quaternion_object_from_grasp));
  const group = new THREE.Group();
  group.add(body);
  if (grasp.pre_grasp_in_object) {
    const line = approachLine(grasp, color);
    line.computeLineDistances();
    group.add(line);
  }
  return group;
}
function dispose(object) {
  object.traverse((o) => { if (o.geometry) o.geometry.dispose(); if (o.material) o.material.dispose(); });
}
let graspGroup = new THREE.Group();
scene.add(graspGroup);
const taughtGroup = new THREE.Group();
scene.add(taughtGroup);

// The part --------------------------------------------------------------------------------
function bytes(b64) {
  const raw = atob(b64);
  const out = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
  return out;
}
const f32 = (b64) => new Float32Array(bytes(b64).buffer);
function qualityColour(q) { // red (0) → yellow → green (1)
  const c = new THREE.Color();
  c.setHSL(Math.max(0, Math.min(1, q)) * 0.33, 0.9, 0.5);
  return c;
}
const candidateClouds = {};
async function loadPart() {
  const response = await fetch("/part");
  const part = await response.json();
  state.part = part;
  const centre = new THREE.Vector3();
  if (part.mesh) {
    const geometry = new THREE.BufferGeometry();
    const positions = f32(part.mesh.positions_f32);
    for (let i = 0; i < positions.length; i++) positions[i] *= MM;
    geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3));
    geometry.setIndex(new THREE.BufferAttribute(new Uint32Array(bytes(part.mesh.indices_u32).buffer), 1));
    geometry.computeVertexNormals();
    geometry.computeBoundingSphere();
    centre.copy(geometry.boundingSphere.center);
    const mesh = new THREE.Mesh(geometry, new THREE.MeshStandardMaterial({ color: 0x9aa6b2, transparent: true, opacity: 0.55, roughness: 0.8, side: THREE.DoubleSide }));
    scene.add(mesh);
    scene.add(new THREE.LineSegments(new THREE.EdgesGeometry(geometry, 30), new THREE.LineBasicMaterial({ color: 0x5c6773 })));
  }
  const c = part.candidates;
  const positions = f32(c.positions_f32), quality = f32(c.quality_f32), gripper = bytes(c.gripper_u8);
  for (const g of c.grippers) {
    const idx = [];
    for (let i = 0; i < gripper.length; i++) if (gripper[i] === g.code) idx.push(i);
    if (idx.length === 0) continue;
    const p = new Float32Array(idx.length * 3), col = new Float32Array(idx.length * 3);
    idx.forEach((i, k) => {
      for (let a = 0; a < 3; a++) p[3 * k + a] = positions[3 * i + a] * MM;
      const colour = qualityColour(quality[i]);
      col[3 * k] = colour.r; col[3 * k + 1] = colour.g; col[3 * k + 2] = colour.b;
    });
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(p, 3));
    geometry.setAttribute("color", new THREE.BufferAttribute(col, 3));
    const cloud = new THREE.Points(geometry, new THREE.PointsMaterial({ size: 2.2, vertexColors: true, sizeAttenuation: true }));
    scene.add(cloud);
    candidateClouds[g.name] = cloud;
  }
  if (!part.mesh && c.shown > 0) {
    const box = new THREE.Box3().setFromArray(Array.from(positions, (v) => v * MM));
    box.getCenter(centre);
  }
  if (controls) { controls.target.copy(centre); controls.update(); }
  $("part-state").textContent = `part ${part.object_id}: ${part.mesh ? part.mesh.triangles + " triangles, " : "no mesh given, "}` +
    `${c.shown} of ${c.total} candidates shown (coloured by Q: red 0 → green 1)`;
}
$("gripper-filter").addEventListener("change", (e) => {
  for (const [name, cloud] of Object.entries(candidateClouds)) cloud.visible = e.target.value === "all" || e.target.value === name;
});

// Events -----------------------------------------------------------------------------------
const fmt = (v, digits) => (v === null || v === undefined || Number.isNaN(v)) ? "–" : Number(v).toFixed(digits);
const fmtMm = (p) => p ? p.map((v) => (v * MM).toFixed(1)).join(", ") : "–";
function describe(g) {
  return `${g.gripper} Q ${fmt(g.quality, 2)} · d ${fmt(g.distance_m * MM, 1)} mm · UGM ${fmt(g.ugm, 3)}`;
}
function showPreview(p) {
  state.previews = p.previews_received || state.previews + 1;
  $("previews-received").textContent = String(state.previews);
  document.body.dataset.previews = String(state.previews);
  const t = mm(p.tip_in_object);
  tip.position.copy(t); tip.visible = true;
  if (state.part === null || !Number.isFinite(t.x)) return;
  trailPositions.copyWithin(3, 0, (TRAIL - 1) * 3);
  trailPositions.set([t.x, t.y, t.z], 0);
  trailCount = Math.min(trailCount + 1, TRAIL);
  trailGeometry.setDrawRange(0, trailCount);
  trailGeometry.attributes.position.needsUpdate = true;
  $("tip-position").textContent = fmtMm(p.tip_in_object);
  if (p.best && p.best.gripper) {
    const b = p.best;
    $("best-gripper").textContent = b.gripper.replace("_", " ");
    $("best-quality").textContent = fmt(b.quality, 3);
    $("best-distance").textContent = fmt(b.distance_m * MM, 1);
    $("best-ugm").textContent = fmt(b.ugm, 3);
    $("best-position").textContent = fmtMm(b.position_in_object);
  } else {
    for (const id of ["best-gripper", "best-quality", "best-distance", "best-ugm", "best-position"]) $(id).textContent = "–";
  }
  const notes = [];
  if (p.stale) notes.push("pen not tracked: last good grasp shown");
  if (p.none_within_epsilon) notes.push(`no candidate within ε (nearest ${fmt(p.nearest_distance_m * MM, 1)} mm)`);
  if (p.no_collision_free) notes.push("every grasp within ε would collide");
  if (p.refused) notes.push(`a better grasp (UGM ${fmt(p.refused.ugm, 3)}) would hit the ${p.refused.obstacle}`);
  if (p.collision_checks_pending) notes.push("collision checks pending");
  $("best-note").textContent = notes.join(" · ");
  epsilonBall.scale.setScalar((p.epsilon_m || 0.05) * MM);
  epsilonBall.position.copy(t); epsilonBall.visible = true;
  state.selected = p.selected_alternative || 0;
  const list = $("alternatives");
  list.replaceChildren();
  const all = p.best && p.best.gripper ? [p.best, ...p.alternatives] : [];
  all.forEach((g, i) => {
    const li = document.createElement("li");
    li.textContent = (i === 0 ? "best: " : "") + describe(g);
    if (i === state.selected) li.className = "selected";
    list.appendChild(li);
  });
  scene.remove(graspGroup); dispose(graspGroup);
  graspGroup = new THREE.Group();
  all.forEach((g, i) => {
    const chosen = i === state.selected;
    graspGroup.add(graspGlyph(g, chosen ? 0x4fc3ff : 0x8fa3b5, chosen ? 0.95 : 0.25));
  });
  scene.add(graspGroup);
}
function showHealth(h) {
  $("pen-status").textContent = h.pen.replaceAll("_", " ");
  $("pen-rate").textContent = fmt(h.pen_samples_per_s, 0);
  $("latency-p50").textContent = fmt(h.latency_us && h.latency_us.p50, 0);
  $("latency-p99").textContent = fmt(h.latency_us && h.latency_us.p99, 0);
  const rows = $("station-rows");
  rows.replaceChildren();
  for (const s of h.stations) {
    const tr = document.createElement("tr");
    for (const v of [s.station, fmt(s.sweeps_per_s, 1), fmt(100 * s.used_share, 0), fmt(s.sensors_seen, 1), fmt(s.rms_residual_rad * 1e3, 3)]) {
      const td = document.createElement("td"); td.textContent = String(v); tr.appendChild(td);
    }
    rows.appendChild(tr);
  }
  $("object-pose").textContent = h.object_pose ? `object pose ${h.object_pose.seq}, ${fmt(h.object_pose.age_s, 1)} s old` : "object pose: the cell's default";
}
function showTaught(t) {
  const key = t.library_index + ":" + t.t_commit_ns;
  if (state.taughtIds.has(key)) return;
  state.taughtIds.add(key);
  const li = document.createElement("li");
  li.value = t.library_index;
  li.textContent = `${t.gripper} at ${fmtMm(t.position_in_object)} mm · Q ${fmt(t.quality, 2)} · UGM ${fmt(t.ugm, 3)}`;
  $("taught").appendChild(li);
  $("taught-count").textContent = String(state.taughtIds.size);
  taughtGroup.add(graspGlyph(t, 0x7dff8a, 0.6));
}
function connect() {
  const events = new EventSource("/events");
  events.onopen = () => { $("connection").textContent = "live"; };
  events.onerror = () => { $("connection").textContent = "reconnecting"; };
  events.onmessage = (e) => {
    const m = JSON.parse(e.data);
    if (m.type === "preview") {
      showPreview(m);
      state.events += 1;
      $("previews-shown").textContent = String(state.events);
      if (stopAfter > 0 && state.events >= stopAfter) {
        events.close();
        $("connection").textContent = `closed after ${state.events} previews (stop_after)`;
      }
    }
    else if (m.type === "health") showHealth(m);
    else if (m.type === "taught") showTaught(m);
  };
}

// Commands ---------------------------------------------------------------------------------
async function command(name) {
  const response = await fetch("/command", {
    method: "POST",
    headers: { "Content-Type": "application/json", "X-Pinpoint-Token": token },
    body: JSON.stringify({ command: name }),
  });
  const answer = await response.json();
  $("command-result").textContent = response.ok
    ? (name === "commit" ? `stored as grasp ${answer.library_index}` : `${name}: sent`)
    : `${name}: ${answer.error}`;
}
const run = (name) => command(name).catch((e) => { $("command-result").textContent = `${name}: ${e.message}`; });
$("commit").addEventListener("click", () => run("commit"));
$("next").addEventListener("click", () => run("next"));
$("clear").addEventListener("click", () => run("clear"));
window.addEventListener("keydown", (e) => {
  if (e.target.tagName === "SELECT" || e.ctrlKey || e.metaKey || e.altKey) return;
  const name = { c: "commit", n: "next", x: "clear" }[e.key.toLowerCase()];
  if (name) { e.preventDefault(); run(name); }
});

function frame() {
  if (controls) controls.update();
  if (renderer) renderer.render(scene, camera);
  requestAnimationFrame(frame);
}
$("script-state").textContent = "running";
loadPart().then(connect).catch((e) => { window.pinpointErrors.push(e.message); $("script-errors").textContent = String(window.pinpointErrors.length); $("errors").textContent = e.message; });
if (renderer) $("renderer-state").textContent = "WebGL: " + (renderer.getContext().getParameter(renderer.getContext().VERSION));
frame();
