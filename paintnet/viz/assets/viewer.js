// paintnet offline viewer: a small canvas-2D renderer (no WebGL, no network, no libraries).
// Reads the JSON in <script id="paintnet-data">, draws the part (flat shaded, painter's
// algorithm), strokes (one colour each) and spray arrows, in one panel per scene with a shared
// orbit camera. Drag: orbit; shift/right-drag: pan; wheel: zoom; r: reset view.
// After the first draw it sets document.title and body[data-status] to "ok:<triangles drawn>";
// any error sets them to "error:<message>" (the headless-browser test reads this).
(function () {
  "use strict";
  function setStatus(s) {
    document.title = s;
    document.body.setAttribute("data-status", s);
  }
  window.addEventListener("error", function (e) {
    setStatus("error:" + (e && e.message ? e.message : "unknown"));
  });

  function bytes(s) {
    var bin = atob(s), n = bin.length, buf = new ArrayBuffer(n), u8 = new Uint8Array(buf);
    for (var i = 0; i < n; i++) u8[i] = bin.charCodeAt(i);
    return buf;
  }
  function f32(s) { return s ? new Float32Array(bytes(s)) : null; }
  function u32(s) { return s ? new Uint32Array(bytes(s)) : null; }

  // A compact perceptual colour map (viridis, 9 stops) for film thickness.
  var VIRIDIS = [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
    [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]];
  function cmap(t) {
    t = Math.max(0, Math.min(1, t)) * (VIRIDIS.length - 1);
    var i = Math.min(VIRIDIS.length - 2, Math.floor(t)), f = t - i, a = VIRIDIS[i], b = VIRIDIS[i + 1];
    return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])];
  }
  function strokeColour(k) {
    var h = (k * 0.618033988749895) % 1, s = 0.85, v = 0.9;
    var i = Math.floor(h * 6), f = h * 6 - i, p = v * (1 - s), q = v * (1 - f * s), t = v * (1 - (1 - f) * s);
    var rgb = [[v, t, p], [q, v, p], [p, v, t], [p, q, v], [t, p, v], [v, p, q]][i % 6];
    return "rgb(" + Math.round(rgb[0] * 255) + "," + Math.round(rgb[1] * 255) + "," + Math.round(rgb[2] * 255) + ")";
  }

  var data = JSON.parse(document.getElementById("paintnet-data").textContent);
  var V = f32(data.mesh ? data.mesh.vertices : null) || new Float32Array(0);
  var F = u32(data.mesh ? data.mesh.faces : null) || new Uint32Array(0);
  var nv = V.length / 3, nf = F.length / 3;

  // Scenes: strokes as flat pose arrays, line segments offset towards the gun.
  var scenes = data.scenes.map(function (sc) {
    var strokes = sc.strokes.map(function (s) { return { id: s.id, p: f32(s.poses) }; });
    var th = f32(sc.thickness);
    return { title: sc.title, strokes: strokes, thickness: th, thmax: sc.thickness_max || 1, unit: sc.thickness_unit || "" };
  });

  // Bounding box of the part (or of all poses without a part) sets centre and zoom.
  var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  function grow(x, y, z) {
    if (x < lo[0]) lo[0] = x; if (y < lo[1]) lo[1] = y; if (z < lo[2]) lo[2] = z;
    if (x > hi[0]) hi[0] = x; if (y > hi[1]) hi[1] = y; if (z > hi[2]) hi[2] = z;
  }
  for (var i = 0; i < nv; i++) grow(V[3 * i], V[3 * i + 1], V[3 * i + 2]);
  scenes.forEach(function (sc) {
    sc.strokes.forEach(function (s) { for (var j = 0; j < s.p.length; j += 6) grow(s.p[j], s.p[j + 1], s.p[j + 2]); });
  });
  if (!isFinite(lo[0])) { lo = [-1, -1, -1]; hi = [1, 1, 1]; }
  var centre = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  var radius = Math.max(1e-9, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2);
  var arrowLen = data.arrow_mm || radius * 0.08, offset = data.offset_mm || radius * 0.004;
  // At most ~400 arrows per panel, evenly spread over the poses, so strokes stay readable.
  scenes.forEach(function (sc) {
    var n = 0;
    sc.strokes.forEach(function (s) { n += s.p.length / 6; });
    sc.arrowStep = Math.max(1, Math.ceil(n / 400));
  });

  // Face normals (world) once.
  var FN = new Float32Array(nf * 3);
  for (var f = 0; f < nf; f++) {
    var a = 3 * F[3 * f], b = 3 * F[3 * f + 1], c = 3 * F[3 * f + 2];
    var ux = V[b] - V[a], uy = V[b + 1] - V[a + 1], uz = V[b + 2] - V[a + 2];
    var vx = V[c] - V[a], vy = V[c + 1] - V[a + 1], vz = V[c + 2] - V[a + 2];
    var nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx, nn = Math.hypot(nx, ny, nz) || 1;
    FN[3 * f] = nx / nn; FN[3 * f + 1] = ny / nn; FN[3 * f + 2] = nz / nn;
  }

  var cam0 = { yaw: -0.9, pitch: 0.55, zoom: 1, panx: 0, pany: 0 };
  var cam = Object.assign({}, cam0);
  var show = { part: true, strokes: true, arrows: true };

  // View transform: yaw about world z, then elevation; orthographic. Returns [u, v, w] with w
  // pointing at the viewer.
  function viewer() {
    var cy = Math.cos(cam.yaw), sy = Math.sin(cam.yaw), cp = Math.cos(cam.pitch), sp = Math.sin(cam.pitch);
    return function (x, y, z, out, o) {
      x -= centre[0]; y -= centre[1]; z -= centre[2];
      var x1 = cy * x - sy * y, y1 = sy * x + cy * y;
      out[o] = x1; out[o + 1] = cp * z + sp * y1; out[o + 2] = -cp * y1 + sp * z;
    };
  }

  var panels = [];
  var root = document.getElementById("panels");
  scenes.forEach(function (sc, k) {
    var div = document.createElement("div");
    div.className = "panel";
    var cap = document.createElement("div");
    cap.className = "caption";
    var text = sc.title + " \u2014 " + sc.strokes.length + " strokes";
    if (sc.thickness) text += " \u2014 film 0 to " + sc.thmax.toPrecision(3) + " " + sc.unit;
    cap.textContent = text;
    var canvas = document.createElement("canvas");
    div.appendChild(cap);
    div.appendChild(canvas);
    root.appendChild(div);
    panels.push({ scene: sc, canvas: canvas });
  });

  function draw() {
    var tris = 0;
    var T = viewer();
    var VT = new Float32Array(nv * 3);
    for (var i = 0; i < nv; i++) T(V[3 * i], V[3 * i + 1], V[3 * i + 2], VT, 3 * i);
    var cy = Math.cos(cam.yaw), sy = Math.sin(cam.yaw), cp = Math.cos(cam.pitch), sp = Math.sin(cam.pitch);
    panels.forEach(function (pn) {
      var sc = pn.scene, cv = pn.canvas, ctx = cv.getContext("2d");
      var W = cv.width, H = cv.height, s = cam.zoom * 0.45 * Math.min(W, H) / radius;
      var cx = W / 2 + cam.panx, cyy = H / 2 + cam.pany;
      ctx.fillStyle = "#f4f4f6";
      ctx.fillRect(0, 0, W, H);
      // Primitives: faces (kind 0) and line segments (kind 1), sorted far to near.
      var lines = [];
      var tmp = new Float32Array(6);
      sc.strokes.forEach(function (st, k) {
        var p = st.p, col = strokeColour(k), n = p.length / 6;
        for (var j = 0; j < n; j++) {
          var o = 6 * j, dx = p[o + 3], dy = p[o + 4], dz = p[o + 5];
          var x = p[o] - offset * dx, y = p[o + 1] - offset * dy, z = p[o + 2] - offset * dz;
          if (show.strokes && j + 1 < n) {
            var q = o + 6;
            T(x, y, z, tmp, 0);
            T(p[q] - offset * p[q + 3], p[q + 1] - offset * p[q + 4], p[q + 2] - offset * p[q + 5], tmp, 3);
            lines.push([tmp[0], tmp[1], tmp[3], tmp[4], (tmp[2] + tmp[5]) / 2, col, 2.2]);
          }
          if (show.arrows && (j % sc.arrowStep === 0 || j === n - 1)) {
            T(p[o] - arrowLen * dx, p[o + 1] - arrowLen * dy, p[o + 2] - arrowLen * dz, tmp, 0);
            T(p[o], p[o + 1], p[o + 2], tmp, 3);
            lines.push([tmp[0], tmp[1], tmp[3], tmp[4], Math.max(tmp[2], tmp[5]), col, 0.8]);
          }
        }
      });
      var nfd = show.part ? nf : 0, total = nfd + lines.length;
      var depth = new Float32Array(total), order = new Uint32Array(total);
      for (var f = 0; f < nfd; f++) {
        depth[f] = (VT[3 * F[3 * f] + 2] + VT[3 * F[3 * f + 1] + 2] + VT[3 * F[3 * f + 2] + 2]) / 3;
      }
      var bias = radius * 0.01;
      for (var l = 0; l < lines.length; l++) depth[nfd + l] = lines[l][4] + bias;
      for (var m = 0; m < total; m++) order[m] = m;
      var ord = Array.prototype.slice.call(order).sort(function (a, b) { return depth[a] - depth[b]; });
      var th = sc.thickness;
      ctx.lineJoin = "round";
      for (var r = 0; r < total; r++) {
        var id = ord[r];
        if (id < nfd) {
          var a = 3 * F[3 * id], b = 3 * F[3 * id + 1], c = 3 * F[3 * id + 2];
          var nx = FN[3 * id], ny = FN[3 * id + 1], nz = FN[3 * id + 2];
          var y1 = sy * nx + cy * ny, nw = -cp * y1 + sp * nz;
          var shade = 0.35 + 0.65 * Math.abs(nw), rgb;
          if (th) {
            rgb = cmap((th[F[3 * id]] + th[F[3 * id + 1]] + th[F[3 * id + 2]]) / (3 * sc.thmax));
          } else {
            rgb = [205, 207, 214];
          }
          var fill = "rgb(" + (rgb[0] * shade | 0) + "," + (rgb[1] * shade | 0) + "," + (rgb[2] * shade | 0) + ")";
          ctx.beginPath();
          ctx.moveTo(cx + s * VT[a], cyy - s * VT[a + 1]);
          ctx.lineTo(cx + s * VT[b], cyy - s * VT[b + 1]);
          ctx.lineTo(cx + s * VT[c], cyy - s * VT[c + 1]);
          ctx.closePath();
          ctx.fillStyle = fill;
          ctx.strokeStyle = fill;
          ctx.lineWidth = 0.6;
          ctx.fill();
          ctx.stroke();
          tris++;
        } else {
          var L = lines[id - nfd];
          ctx.beginPath();
          ctx.moveTo(cx + s * L[0], cyy - s * L[1]);
          ctx.lineTo(cx + s * L[2], cyy - s * L[3]);
          ctx.strokeStyle = L[5];
          ctx.lineWidth = L[6];
          ctx.stroke();
        }
      }
    });
    return tris;
  }

  var pending = false;
  function redraw() {
    if (pending) return;
    pending = true;
    window.requestAnimationFrame(function () { pending = false; draw(); });
  }
  function resize() {
    var bar = document.getElementById("bar").offsetHeight + 48;
    var n = panels.length;
    var w = Math.max(160, Math.floor((window.innerWidth - 16 - 8 * (n - 1)) / n) - 2);
    var h = Math.max(160, window.innerHeight - bar);
    panels.forEach(function (pn) { pn.canvas.width = w; pn.canvas.height = h; });
  }

  var drag = null;
  panels.forEach(function (pn) {
    var cv = pn.canvas;
    cv.addEventListener("contextmenu", function (e) { e.preventDefault(); });
    cv.addEventListener("mousedown", function (e) {
      drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
    });
    cv.addEventListener("wheel", function (e) {
      e.preventDefault();
      cam.zoom *= Math.exp(-e.deltaY * 0.0015);
      redraw();
    }, { passive: false });
  });
  window.addEventListener("mousemove", function (e) {
    if (!drag) return;
    var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) { cam.panx += dx; cam.pany += dy; } else {
      cam.yaw += dx * 0.01;
      cam.pitch = Math.max(-1.57, Math.min(1.57, cam.pitch + dy * 0.01));
    }
    redraw();
  });
  window.addEventListener("mouseup", function () { drag = null; });
  window.addEventListener("keydown", function (e) {
    if (e.key === "r") { cam = Object.assign({}, cam0); redraw(); }
  });
  ["part", "strokes", "arrows"].forEach(function (k) {
    var box = document.getElementById("show-" + k);
    box.addEventListener("change", function () { show[k] = box.checked; redraw(); });
  });
  window.addEventListener("resize", function () { resize(); redraw(); });

  resize();
  var drawn = draw();
  setStatus("ok:" + drawn);
})();
