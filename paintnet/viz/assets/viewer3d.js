// paintnet 3-D view: three.js (inlined before this script as the global THREE) over the JSON in
// <script id="paintnet-view-data"> (schema: paintnet/viz/view3d.py). The part is shaded and
// coloured by a film map; every layer's strokes can be switched on and off; a time slider plays
// the gun along one layer in execution order and lays its film frame by frame. Drag: orbit;
// right-drag / shift-drag: pan; wheel: zoom; r: reset the camera.
// Status for the headless-browser tests: document.title and body[data-status] become "ok" after
// the first render ("playing" while #play=all runs, "error:<message>" on failure), with
// data-frame, data-frames, data-time, data-film-mean, data-faces and data-layer beside it and
// window.paintnetStatus holding the same. Hash options: play=end | play=all, layer=NAME,
// dump=film (the displayed film as JSON in the hidden pre#paintnet-film), dump=robot (the
// drawn arm chain in pre#paintnet-robot; dump=film,robot for both), camera=cell (frame the
// part and the robot's every sample). With a robot block the
// arm of the cell check follows the gun (robot-samples, robot-sample, robot-status,
// robot-station in the status).
(function () {
  "use strict";
  var body = document.body;
  var status = { status: "loading" };
  window.paintnetStatus = status;
  function publish() {
    document.title = status.status;
    Object.keys(status).forEach(function (k) {
      body.setAttribute(k === "status" ? "data-status" : "data-" + k, String(status[k]));
    });
  }
  function fail(msg) {
    status.status = "error:" + msg;
    publish();
  }
  window.addEventListener("error", function (e) { fail(e && e.message ? e.message : "unknown"); });

  function bytes(s) {
    var bin = atob(s), n = bin.length, buf = new ArrayBuffer(n), u8 = new Uint8Array(buf);
    for (var i = 0; i < n; i++) u8[i] = bin.charCodeAt(i);
    return buf;
  }
  function f32(s) { return s ? new Float32Array(bytes(s)) : new Float32Array(0); }
  function u8(s) { return s ? new Uint8Array(bytes(s)) : new Uint8Array(0); }
  function u16(s) { return s ? new Uint16Array(bytes(s)) : new Uint16Array(0); }
  function u32(s) { return s ? new Uint32Array(bytes(s)) : new Uint32Array(0); }
  function lin(c) { return Math.pow(c, 2.2); } // sRGB-ish to linear for vertex colours
  function hsv(h, s, v) {
    var i = Math.floor(h * 6), f = h * 6 - i, p = v * (1 - s), q = v * (1 - f * s), t = v * (1 - (1 - f) * s);
    return [[v, t, p], [q, v, p], [p, v, t], [p, q, v], [t, p, v], [v, p, q]][i % 6];
  }
  function strokeRGB(k) { return hsv((k * 0.618033988749895) % 1, 0.85, 0.9); }
  // Film palette of paintnet.viz.film: grey unpainted, green -> yellow up to the scale's top.
  var GREEN = [0.0, 0.5, 0.0], YELLOW = [1.0, 0.92, 0.0], GREY = [0.62, 0.62, 0.62];
  var BELOW = [0.84, 0.16, 0.16], PLAIN = [0.80, 0.81, 0.84];
  function filmRGB(t, top) {
    var s = Math.max(0, Math.min(1, t / top));
    return [GREEN[0] + s * (YELLOW[0] - GREEN[0]), GREEN[1] + s * (YELLOW[1] - GREEN[1]), GREEN[2] + s * (YELLOW[2] - GREEN[2])];
  }
  function hashOptions() {
    var out = {};
    (window.location.hash || "").replace(/^#/, "").split("&").forEach(function (kv) {
      if (!kv) return;
      var i = kv.indexOf("=");
      out[decodeURIComponent(i < 0 ? kv : kv.slice(0, i))] = i < 0 ? "" : decodeURIComponent(kv.slice(i + 1));
    });
    return out;
  }
  function lastAtOrBefore(arr, t) { // largest i with arr[i] <= t, or -1
    var lo = 0, hi = arr.length - 1, ans = -1;
    while (lo <= hi) {
      var mid = (lo + hi) >> 1;
      if (arr[mid] <= t) { ans = mid; lo = mid + 1; } else hi = mid - 1;
    }
    return ans;
  }

  var data = JSON.parse(document.getElementById("paintnet-view-data").textContent);
  var opts = hashOptions();
  var T = window.THREE;
  if (!T || !T.WebGLRenderer) throw new Error("three.js is missing");
  var root = document.getElementById("pn-canvas");
  var renderer;
  try {
    renderer = new T.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    root.appendChild(document.createTextNode("This view needs WebGL, which this browser does not offer."));
    throw new Error("WebGL unavailable");
  }
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  root.insertBefore(renderer.domElement, root.firstChild);
  var scene = new T.Scene();
  scene.background = new T.Color(0xf4f4f6);

  // --- the part
  var V = data.mesh ? f32(data.mesh.vertices) : new Float32Array(0);
  var F = data.mesh ? u32(data.mesh.faces) : new Uint32Array(0);
  var W = data.mesh ? f32(data.mesh.weights) : new Float32Array(0);
  var nv = V.length / 3, nf = F.length / 3, wsum = 0;
  for (var i = 0; i < W.length; i++) wsum += W[i];
  var colours = new Float32Array(nv * 3);
  var part = null;
  if (nf) {
    var geo = new T.BufferGeometry();
    geo.setAttribute("position", new T.BufferAttribute(V, 3));
    geo.setIndex(new T.BufferAttribute(F, 1));
    geo.setAttribute("color", new T.BufferAttribute(colours, 3));
    geo.computeVertexNormals();
    part = new T.Mesh(geo, new T.MeshLambertMaterial({
      vertexColors: true, side: T.DoubleSide, flatShading: true,
      polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1,
    }));
    scene.add(part);
  }

  // --- bounds, camera, lights
  var box = new T.Box3();
  for (var j = 0; j < nv; j++) box.expandByPoint(new T.Vector3(V[3 * j], V[3 * j + 1], V[3 * j + 2]));
  var layers = data.layers.map(function (L) {
    var strokes = L.strokes.map(function (s) { return { id: s.id, p: f32(s.poses) }; });
    return { spec: L, strokes: strokes, times: f32(L.times) };
  });
  layers.forEach(function (L) {
    L.strokes.forEach(function (s) {
      for (var k = 0; k < s.p.length; k += 6) box.expandByPoint(new T.Vector3(s.p[k], s.p[k + 1], s.p[k + 2]));
    });
  });
  if (box.isEmpty()) box.set(new T.Vector3(-1, -1, -1), new T.Vector3(1, 1, 1));
  var centre = box.getCenter(new T.Vector3());
  var radius = Math.max(1e-6, box.getSize(new T.Vector3()).length() / 2);
  var standoff = data.standoff_mm || radius * 0.2;
  var offset = radius * 0.004;
  var cellBox = box.clone(); // the part and every drawn arm sample ("whole cell" framing)
  var R = data.robot && data.robot.samples > 0 ? data.robot : null;
  var armChain = R ? f32(R.chain) : null, armDrawn = R ? u8(R.drawn) : null;
  if (R) {
    if (armChain.length !== R.samples * R.points * 3 || armDrawn.length !== R.samples) throw new Error("robot chain does not match its samples");
    for (var ai = 0; ai < R.samples; ai++) {
      if (!armDrawn[ai]) continue;
      for (var aj = 0; aj < R.points; aj++) {
        var ao = 3 * (ai * R.points + aj);
        cellBox.expandByPoint(new T.Vector3(armChain[ao], armChain[ao + 1], armChain[ao + 2]));
      }
    }
  }
  var cellRadius = Math.max(radius, cellBox.getSize(new T.Vector3()).length() / 2);
  var camera = new T.PerspectiveCamera(30, 1, radius * 0.01, Math.max(radius * 40, cellRadius * 12));
  camera.up.set(0, 0, 1);
  scene.add(new T.HemisphereLight(0xffffff, 0x6a6a70, 1.6));
  var sun = new T.DirectionalLight(0xffffff, 1.8);
  sun.position.set(0.3, 0.6, 1.0);
  camera.add(sun);
  scene.add(camera);
  var controls = new T.OrbitControls(camera, renderer.domElement);
  function resetCamera(whole) { // whole: frame the part and the robot's every sample
    var e = (data.camera.elev_deg * Math.PI) / 180, a = (data.camera.azim_deg * Math.PI) / 180;
    var eye = new T.Vector3(Math.cos(e) * Math.cos(a), Math.cos(e) * Math.sin(a), Math.sin(e));
    var fov = (camera.fov * Math.PI) / 180;
    var half = Math.min(fov, 2 * Math.atan(Math.tan(fov / 2) * camera.aspect)) / 2;
    var c = whole ? cellBox.getCenter(new T.Vector3()) : centre, r = whole ? cellRadius : radius;
    camera.position.copy(c).addScaledVector(eye, (1.05 * r) / Math.sin(half));
    controls.target.copy(c);
    controls.update();
  }

  // --- strokes, arrows, air moves per layer
  function lines(positions, cols, width) {
    var g = new T.BufferGeometry();
    g.setAttribute("position", new T.BufferAttribute(new Float32Array(positions), 3));
    g.setAttribute("color", new T.BufferAttribute(new Float32Array(cols), 3));
    return new T.LineSegments(g, new T.LineBasicMaterial({ vertexColors: true, linewidth: width }));
  }
  layers.forEach(function (L, li) {
    var seg = [], segCol = [], segPose = [], arr = [], arrCol = [], air = [], airCol = [];
    var total = 0;
    L.strokes.forEach(function (s) { total += s.p.length / 6; });
    var step = Math.max(1, Math.ceil(total / 400)), pose = 0, prev = null;
    L.strokes.forEach(function (s, k) {
      var rgb = strokeRGB(k).map(lin), p = s.p, n = p.length / 6;
      for (var q = 0; q < n; q++) {
        var o = 6 * q;
        if (q + 1 < n) {
          seg.push(p[o] - offset * p[o + 3], p[o + 1] - offset * p[o + 4], p[o + 2] - offset * p[o + 5],
            p[o + 6] - offset * p[o + 9], p[o + 7] - offset * p[o + 10], p[o + 8] - offset * p[o + 11]);
          segCol.push(rgb[0], rgb[1], rgb[2], rgb[0], rgb[1], rgb[2]);
          segPose.push(pose + q + 1);
        }
        if (q % step === 0 || q === n - 1) {
          var len = standoff * 0.5;
          arr.push(p[o] - len * p[o + 3], p[o + 1] - len * p[o + 4], p[o + 2] - len * p[o + 5], p[o], p[o + 1], p[o + 2]);
          arrCol.push(rgb[0], rgb[1], rgb[2], rgb[0], rgb[1], rgb[2]);
        }
      }
      if (prev && n) {
        air.push(prev[0] - standoff * prev[3], prev[1] - standoff * prev[4], prev[2] - standoff * prev[5],
          p[0] - standoff * p[3], p[1] - standoff * p[4], p[2] - standoff * p[5]);
        airCol.push(0.45, 0.45, 0.5, 0.45, 0.45, 0.5);
      }
      if (n) prev = p.slice(6 * (n - 1), 6 * n);
      pose += n;
    });
    L.segs = lines(seg, segCol, 2);
    L.segPose = new Float32Array(segPose); // pose index reached at each segment's end
    L.arrows = lines(arr, arrCol, 1);
    L.air = lines(air, airCol, 1);
    L.poses = new Float32Array(6 * pose);
    var at = 0;
    L.strokes.forEach(function (s) { L.poses.set(s.p, at); at += s.p.length; });
    L.strokeEnd = [];
    at = 0;
    L.strokes.forEach(function (s) { at += s.p.length / 6; L.strokeEnd.push(at - 1); });
    L.group = new T.Group();
    L.group.add(L.segs, L.arrows, L.air);
    scene.add(L.group);
    var fl = L.spec.film;
    if (fl) {
      L.film = { frames: fl.frames, scale: fl.scale_um, q: u16(fl.data), time: fl.time_s, stroke: fl.stroke, played: fl.played };
      if (L.film.q.length !== fl.frames * nv) throw new Error("film frames do not match the mesh");
    }
  });

  // --- keep-out zones
  var keepOut = null;
  if (data.keep_out) {
    keepOut = new T.Group();
    data.keep_out.boxes.forEach(function (b) {
      var size = new T.Vector3(b[1][0] - b[0][0], b[1][1] - b[0][1], b[1][2] - b[0][2]);
      var edges = new T.EdgesGeometry(new T.BoxGeometry(size.x, size.y, size.z));
      var ln = new T.LineSegments(edges, new T.LineBasicMaterial({ color: 0xd62728 }));
      ln.position.set((b[0][0] + b[1][0]) / 2, (b[0][1] + b[1][1]) / 2, (b[0][2] + b[1][2]) / 2);
      keepOut.add(ln);
    });
    var tri = f32(data.keep_out.triangles);
    if (tri.length) {
      var kg = new T.BufferGeometry();
      kg.setAttribute("position", new T.BufferAttribute(tri, 3));
      keepOut.add(new T.Mesh(kg, new T.MeshBasicMaterial({
        color: 0xd62728, transparent: true, opacity: 0.45, side: T.DoubleSide,
        polygonOffset: true, polygonOffsetFactor: -1, polygonOffsetUnits: -4,
      })));
    }
    scene.add(keepOut);
  }

  // --- the gun
  var gun = new T.ArrowHelper(new T.Vector3(0, 0, -1), new T.Vector3(), standoff, 0xd62728,
    standoff * 0.3, standoff * 0.14);
  scene.add(gun);

  // --- the robot arm: the cell check's link chain at sampled poses of one layer, in the part
  // frame (schema: paintnet/viz/view3d.py, built by paintnet/robot/view.py)
  var arm = null;
  if (R) {
    var armLayer = -1;
    layers.forEach(function (L, li) { if (L.spec.name === R.layer) armLayer = li; });
    if (armLayer < 0) throw new Error("the robot's layer " + R.layer + " is missing");
    arm = {
      n: R.samples, J: R.points, layer: armLayer, chain: armChain, drawn: armDrawn,
      pose: u32(R.pose), piece: u32(R.piece), station: u16(R.station), status: u8(R.status),
      group: new T.Group(), links: [], joints: [], pts: new Float32Array(3 * R.points),
      sample: -1, shown: false,
    };
    if (arm.pose.length !== arm.n || arm.piece.length !== arm.n || arm.station.length !== arm.n || arm.status.length !== arm.n) {
      throw new Error("robot samples do not match");
    }
    var kind = R.statuses.map(function (s) { return R.failed.indexOf(s) >= 0 ? 2 : R.warned.indexOf(s) >= 0 ? 1 : 0; });
    arm.kind = kind;
    arm.mat = [new T.MeshLambertMaterial({ color: 0xf08c1e }), new T.MeshLambertMaterial({ color: 0xe6c229 }),
      new T.MeshLambertMaterial({ color: 0xd62728 })];
    var jointMat = new T.MeshLambertMaterial({ color: 0x4a4d55 });
    var cyl = new T.CylinderGeometry(1, 1, 1, 20), ball = new T.SphereGeometry(1, 20, 14);
    for (var lk = 0; lk < R.points - 1; lk++) {
      var m = new T.Mesh(cyl, arm.mat[0]);
      arm.links.push(m); arm.group.add(m);
    }
    for (var jk = 0; jk < R.points; jk++) {
      var rj = R.radii_mm[Math.min(jk, R.radii_mm.length - 1)] * (jk === R.points - 1 ? 0.6 : 1.15);
      var b = new T.Mesh(ball, jointMat);
      b.scale.set(rj, rj, rj);
      arm.joints.push(b); arm.group.add(b);
    }
    // the robot's base at the station drawn, and every station's base (faint)
    var disc = new T.CylinderGeometry(1, 1, 1, 32);
    arm.base = new T.Mesh(disc, jointMat);
    arm.base.rotation.x = Math.PI / 2;
    arm.base.scale.set(R.radii_mm[0] * 1.4, 40, R.radii_mm[0] * 1.4);
    arm.group.add(arm.base);
    arm.cell = new T.Group();
    R.stations.forEach(function (st) {
      var ring = new T.Mesh(disc, new T.MeshBasicMaterial({ color: 0x9a9ca3, transparent: true, opacity: 0.35 }));
      ring.rotation.x = Math.PI / 2;
      ring.scale.set(R.radii_mm[0] * 1.4, 10, R.radii_mm[0] * 1.4);
      ring.position.set(st.base[0], st.base[1], st.base[2]);
      arm.cell.add(ring);
    });
    if (R.positioner && R.positioner.kind === "hanger") { // the hanger's spindle above the part
      var top = box.max.z, ax = R.positioner.axis_mm;
      arm.cell.add(lines([ax[0], ax[1], top, ax[0], ax[1], top + Math.max(2 * radius, 400)], [0.35, 0.35, 0.4, 0.35, 0.35, 0.4], 1));
    }
    scene.add(arm.group, arm.cell);
  }
  var up = new T.Vector3(0, 1, 0);
  function placeArm(at) { // at: the gun's fractional pose index on the timeline layer
    if (!arm) return;
    var on = show.robot && timeline === arm.layer && at >= 0;
    arm.cell.visible = show.robot;
    arm.sample = -1;
    arm.shown = false;
    if (!on) { arm.group.visible = false; return; }
    var s = Math.max(0, lastAtOrBefore(arm.pose, at + 1e-6)), s2 = s, a = 0, J = arm.J;
    if (s + 1 < arm.n && arm.piece[s + 1] === arm.piece[s] && arm.station[s + 1] === arm.station[s] && arm.drawn[s] && arm.drawn[s + 1]) {
      s2 = s + 1;
      a = Math.min(1, Math.max(0, (at - arm.pose[s]) / Math.max(1e-9, arm.pose[s2] - arm.pose[s])));
    }
    var near = a >= 0.5 ? s2 : s;
    arm.sample = near;
    if (!arm.drawn[s]) { arm.group.visible = false; return; }
    var P = arm.pts, C = arm.chain;
    for (var k = 0; k < 3 * J; k++) P[k] = C[3 * J * s + k] * (1 - a) + C[3 * J * s2 + k] * a;
    var mat = arm.mat[arm.kind[arm.status[near]] || 0];
    var p0 = new T.Vector3(), p1 = new T.Vector3(), dir = new T.Vector3();
    for (var q = 0; q < J - 1; q++) {
      p0.set(P[3 * q], P[3 * q + 1], P[3 * q + 2]);
      p1.set(P[3 * q + 3], P[3 * q + 4], P[3 * q + 5]);
      dir.subVectors(p1, p0);
      var len = dir.length(), ln = arm.links[q], r = data.robot.radii_mm[q];
      ln.visible = len > 1e-6 && r > 0;
      if (!ln.visible) continue;
      ln.material = mat;
      ln.position.copy(p0).add(p1).multiplyScalar(0.5);
      ln.quaternion.setFromUnitVectors(up, dir.multiplyScalar(1 / len));
      ln.scale.set(r, len, r);
    }
    for (var jq = 0; jq < J; jq++) arm.joints[jq].position.set(P[3 * jq], P[3 * jq + 1], P[3 * jq + 2]);
    var st = data.robot.stations[arm.station[near]];
    arm.base.position.set(st.base[0], st.base[1], st.base[2]);
    arm.group.visible = true;
    arm.shown = true;
  }

  // --- controls
  var filmSel = document.getElementById("pn-film");
  var layerBox = document.getElementById("pn-layers");
  var show = { part: true, air: false, arrows: false, below: false, robot: true };
  layers.forEach(function (L, li) {
    var lab = document.createElement("label");
    var cb = document.createElement("input");
    cb.type = "checkbox";
    cb.checked = !!L.spec.visible;
    cb.addEventListener("change", function () { L.spec.visible = cb.checked; refresh(); });
    lab.appendChild(cb);
    lab.appendChild(document.createTextNode(" " + L.spec.name + " (" + L.strokes.length + " strokes)"));
    layerBox.appendChild(lab);
    if (L.film) {
      var o = document.createElement("option");
      o.value = String(li);
      o.textContent = L.spec.name + (L.film.played ? " (laid along the program)" : "");
      filmSel.appendChild(o);
    }
  });
  var none = document.createElement("option");
  none.value = "-1";
  none.textContent = "none";
  filmSel.appendChild(none);
  var active = -1; // the layer whose film is shown and along which the gun plays
  layers.forEach(function (L, li) { if (active < 0 && L.film) active = li; });
  if (opts.layer) layers.forEach(function (L, li) { if (L.spec.name === opts.layer) active = li; });
  if (active >= 0 && layers[active].film) filmSel.value = String(active); else filmSel.value = "-1";
  var timeline = active >= 0 ? active : 0;
  if (opts.layer) layers[timeline].spec.visible = true;
  if (keepOut) {
    var kl = document.createElement("label");
    kl.innerHTML = '<input type="checkbox" id="pn-keepout" checked> keep-out zones';
    layerBox.appendChild(kl);
    document.getElementById("pn-keepout").addEventListener("change", function (e) {
      keepOut.visible = e.target.checked; render();
    });
  }
  if (arm) {
    var rl = document.createElement("label");
    var rcb = document.createElement("input");
    rcb.type = "checkbox";
    rcb.id = "pn-robot";
    rcb.checked = true;
    rl.appendChild(rcb);
    rl.appendChild(document.createTextNode(" robot " + R.name)); // a name from a file: text only
    layerBox.appendChild(rl);
    rcb.addEventListener("change", function (e) {
      show.robot = e.target.checked; robotNote.style.display = show.robot ? "block" : "none"; refresh();
    });
    var wb = document.createElement("button");
    wb.type = "button";
    wb.textContent = "whole cell";
    wb.title = "frame the part and the arm at every pose (r: back to the part)";
    wb.addEventListener("click", function () { resetCamera(true); render(); });
    layerBox.appendChild(wb);
    var robotNote = document.createElement("div");
    robotNote.id = "pn-robot-note";
    robotNote.style.cssText = "position:absolute;left:8px;bottom:8px;max-width:45%;background:rgba(255,255,255,.85);padding:3px 6px;color:#333";
    var sm = R.summary, st1 = sm.stations === 1 ? "" : "s";
    var cellText = R.positioner ? "hanger, " + sm.stations + " hanger state" + st1 : sm.stations + " station" + st1;
    robotNote.textContent = "robot " + R.name + " (" + cellText + "): " +
      sm.reachable_without_collision_percent.toFixed(1) + " % of " + R.num_poses + " poses reachable without collision, robot cycle " +
      sm.cycle_time_s.toFixed(1) + " s. Orange: runs; amber: wrist flip or near a singularity; red: fails (out of reach, joint limit or collision)." +
      (R.note ? " " + R.note.charAt(0).toUpperCase() + R.note.slice(1) + "." : "");
    root.appendChild(robotNote);
  }
  ["part", "air", "arrows", "below"].forEach(function (k) {
    var cb = document.getElementById("pn-" + k);
    cb.checked = show[k];
    cb.addEventListener("change", function () { show[k] = cb.checked; refresh(); });
  });
  filmSel.addEventListener("change", function () {
    var v = parseInt(filmSel.value, 10);
    active = v;
    if (v >= 0) { timeline = v; layers[v].spec.visible = true; syncLayerBoxes(); }
    refresh();
  });
  function syncLayerBoxes() {
    var boxes = layerBox.querySelectorAll("label > input");
    layers.forEach(function (L, li) { boxes[li].checked = !!L.spec.visible; });
  }
  var slider = document.getElementById("pn-time");
  var clock = document.getElementById("pn-clock");
  var info = document.getElementById("pn-info");
  function cycle() { return layers.length ? layers[timeline].spec.cycle_s : 0; }
  var t = cycle();
  slider.addEventListener("input", function () { t = (cycle() * slider.value) / 1000; stop(); refresh(); });

  // --- legend: the colour scale in µm, the target marked
  var scale = data.film_scale;
  function legend() {
    var cv = document.getElementById("pn-legend"), ctx = cv.getContext("2d");
    ctx.clearRect(0, 0, cv.width, cv.height);
    if (active < 0) { cv.style.display = "none"; return; }
    cv.style.display = "block";
    var x0 = 10, x1 = cv.width - 10, y = 18, h = 12;
    for (var x = x0; x <= x1; x++) {
      var c = filmRGB(((x - x0) / (x1 - x0)) * scale.max_um, scale.max_um);
      if (show.below && ((x - x0) / (x1 - x0)) * scale.max_um < scale.target_um) c = BELOW;
      ctx.fillStyle = "rgb(" + Math.round(c[0] * 255) + "," + Math.round(c[1] * 255) + "," + Math.round(c[2] * 255) + ")";
      ctx.fillRect(x, y, 1, h);
    }
    var xt = x0 + ((x1 - x0) * scale.target_um) / scale.max_um;
    ctx.fillStyle = "#000";
    ctx.fillRect(xt - 1, y - 3, 2, h + 6);
    ctx.font = "11px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.fillText("target " + scale.target_um.toPrecision(3) + " " + scale.unit, Math.min(Math.max(xt, x0 + 45), x1 - 45), y - 6);
    ctx.textAlign = "left";
    ctx.fillText("0", x0, y + h + 13);
    ctx.textAlign = "right";
    ctx.fillText(scale.max_um.toPrecision(3) + " " + scale.unit + " and more", x1, y + h + 13);
    ctx.textAlign = "center";
    ctx.fillText("film", (x0 + x1) / 2, y + h + 13);
  }

  // --- state at time t
  var shown = new Float32Array(nv), shownFrame = 0;
  function paint() {
    var L = active >= 0 ? layers[active] : null, fl = L ? L.film : null;
    shownFrame = 0;
    shown.fill(0);
    if (fl) {
      var f = fl.played && active === timeline ? lastAtOrBefore(fl.time, t + 1e-9) : fl.frames - 1;
      if (t >= cycle() - 1e-9) f = fl.frames - 1;
      if (f >= 0) {
        var q = fl.q, base = f * nv;
        for (var v = 0; v < nv; v++) shown[v] = q[base + v] * fl.scale;
      }
      shownFrame = f + 1;
    }
    for (var k = 0; k < nv; k++) {
      var c = !fl ? PLAIN : shown[k] <= 1e-8 ? GREY : show.below && shown[k] < scale.target_um ? BELOW : filmRGB(shown[k], scale.max_um);
      colours[3 * k] = lin(c[0]); colours[3 * k + 1] = lin(c[1]); colours[3 * k + 2] = lin(c[2]);
    }
    if (part) { part.geometry.attributes.color.needsUpdate = true; part.visible = show.part; }
  }
  function place() {
    var L = layers[timeline];
    if (!L || !L.times.length) { gun.visible = false; return -1; }
    var tm = L.times, i = Math.max(0, lastAtOrBefore(tm, t)), P = L.poses;
    var j = Math.min(i + 1, tm.length - 1), span = tm[j] - tm[i];
    var a = span > 0 ? Math.min(1, Math.max(0, (t - tm[i]) / span)) : 0;
    var d = new T.Vector3(), p = new T.Vector3();
    d.set(P[6 * i + 3] * (1 - a) + P[6 * j + 3] * a, P[6 * i + 4] * (1 - a) + P[6 * j + 4] * a, P[6 * i + 5] * (1 - a) + P[6 * j + 5] * a);
    if (d.lengthSq() < 1e-12) d.set(P[6 * i + 3], P[6 * i + 4], P[6 * i + 5]);
    d.normalize();
    p.set(P[6 * i] * (1 - a) + P[6 * j] * a, P[6 * i + 1] * (1 - a) + P[6 * j + 1] * a, P[6 * i + 2] * (1 - a) + P[6 * j + 2] * a);
    gun.position.copy(p).addScaledVector(d, -standoff);
    gun.setDirection(d);
    gun.visible = true;
    return i + a;
  }
  function refresh(quiet) { // quiet: update the state without drawing (#play=all's frames)
    var at = place();
    placeArm(at);
    layers.forEach(function (L, li) {
      L.group.visible = !!L.spec.visible;
      L.air.visible = show.air;
      L.arrows.visible = show.arrows;
      var n = L.segPose.length;
      if (li === timeline) n = lastAtOrBefore(L.segPose, at + 1e-6) + 1;
      L.segs.geometry.setDrawRange(0, 2 * n);
    });
    paint();
    legend();
    var L = layers[timeline], c = cycle(), mean = 0;
    for (var v = 0; v < nv; v++) mean += W[v] * shown[v];
    mean = wsum > 0 ? mean / wsum : 0;
    var stroke = L ? Math.min(L.strokeEnd.length, lastAtOrBefore(L.strokeEnd, Math.floor(at + 1e-6) - 1) + 2) : 0;
    if (!(c > 0)) stroke = L ? L.strokeEnd.length : 0;
    slider.value = String(c > 0 ? Math.round((1000 * t) / c) : 1000);
    var fl = active >= 0 ? layers[active].film : null;
    clock.textContent = "t " + t.toFixed(1) + " / " + c.toFixed(1) + " s";
    info.textContent = (L ? L.spec.name + ": stroke " + stroke + " / " + L.strokeEnd.length : "") +
      (fl ? " \u00b7 film " + layers[active].spec.name + ", frame " + shownFrame + " / " + fl.frames +
        ", mean " + mean.toFixed(2) + " " + scale.unit : "");
    status.frame = shownFrame;
    status.frames = fl ? fl.frames : 0;
    status.time = t.toFixed(3);
    status["film-mean"] = mean.toPrecision(7);
    status.faces = nf;
    status.layer = active >= 0 ? layers[active].spec.name : "";
    if (arm) {
      var rs = arm.sample;
      status["robot-samples"] = arm.n;
      status["robot-sample"] = arm.shown ? rs : -1;
      status["robot-status"] = rs >= 0 ? data.robot.statuses[arm.status[rs]] : "";
      status["robot-station"] = rs >= 0 ? arm.station[rs] : -1;
      if (rs >= 0) {
        var stn = data.robot.stations[arm.station[rs]];
        info.textContent += " \u00b7 robot: pose " + arm.pose[rs] + " " + status["robot-status"] + ", station " + arm.station[rs] +
          (stn.positioner_deg !== null && stn.positioner_deg !== undefined ? " (hanger " + Number(stn.positioner_deg).toFixed(0) + "\u00b0)" : "") +
          (arm.shown ? "" : ", no joint solution");
      }
    }
    if (!quiet) render();
  }
  function render() { renderer.render(scene, camera); }
  function resize() {
    var w = Math.max(160, root.clientWidth), h = Math.max(160, root.clientHeight);
    renderer.setSize(w, h);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }

  // --- playing: the whole program in about 20 s
  var playing = false, last = 0;
  var playBtn = document.getElementById("pn-play");
  function stop() { playing = false; playBtn.textContent = "play"; }
  function tick(now) {
    if (!playing) return;
    var dt = last ? (now - last) / 1000 : 0;
    last = now;
    t = Math.min(cycle(), t + (dt * cycle()) / 20);
    refresh();
    if (t >= cycle()) { stop(); return; }
    window.requestAnimationFrame(tick);
  }
  playBtn.addEventListener("click", function () {
    if (playing) { stop(); return; }
    if (t >= cycle()) t = 0;
    playing = true; last = 0; playBtn.textContent = "pause";
    window.requestAnimationFrame(tick);
  });
  controls.addEventListener("change", render);
  window.addEventListener("resize", function () { resize(); render(); });
  window.addEventListener("keydown", function (e) { if (e.key === "r") { resetCamera(); render(); } });

  function dumpInto(id, value) {
    var pre = document.getElementById(id) || document.createElement("pre");
    pre.id = id;
    pre.style.display = "none";
    pre.textContent = JSON.stringify(value);
    body.appendChild(pre);
  }
  function dump() {
    var what = (opts.dump || "").split(",");
    if (what.indexOf("film") >= 0) dumpInto("paintnet-film", Array.prototype.slice.call(shown));
    if (what.indexOf("robot") >= 0 && arm) {
      var pts = [];
      for (var k = 0; k < arm.J; k++) pts.push([arm.pts[3 * k], arm.pts[3 * k + 1], arm.pts[3 * k + 2]]);
      dumpInto("paintnet-robot", { sample: arm.shown ? arm.sample : -1, pose: arm.sample >= 0 ? arm.pose[arm.sample] : -1, chain: arm.shown ? pts : null });
    }
  }

  resize();
  resetCamera(opts.camera === "cell" && !!arm);
  if (opts.play === "all") {
    // every frame of the played film in turn (each decoded and coloured; the last one drawn:
    // software WebGL takes ~0.2 s a picture), then "ok"
    var fl = active >= 0 ? layers[active].film : null;
    var stops = fl && fl.played ? fl.time.slice() : [];
    if (!stops.length) stops = [cycle()];
    stops.push(cycle());
    var s = 0;
    t = 0;
    status.status = "playing";
    refresh();
    publish();
    var next = function () {
      t = stops[s++];
      refresh(s < stops.length);
      if (s < stops.length) { window.setTimeout(next, 0); return; }
      dump();
      status.status = "ok";
      publish();
    };
    window.setTimeout(next, 0);
  } else {
    t = opts.play === "start" ? 0 : cycle(); // the finished program unless asked otherwise
    refresh();
    dump();
    status.status = "ok";
    publish();
  }
})();
