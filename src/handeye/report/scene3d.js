// The handeye report's 3-D view: line segments in the robot base frame, projected
// orthographically onto a canvas and drawn far to near. Drag turns the scene about the base's
// z axis (and tilts it), the wheel zooms, shift-drag pans, double-click resets; hovering near a
// view's camera, board or flange highlights that view. Reads the JSON of #scene3d-data (see
// handeye/report/scene3d.py for its fields); sets data-drawn (segments drawn) and
// data-highlight (the highlighted view, -1 for none) on #scene3d at every draw.
(function () {
  "use strict";
  var root = document.getElementById("scene3d");
  var data = JSON.parse(document.getElementById("scene3d-data").textContent);
  var canvas = root.querySelector("canvas");
  var ctx = canvas.getContext("2d");
  var tip = root.querySelector(".scene-tip");
  var pick = root.querySelector("select[name=view]");
  var showFrames = root.querySelector("input[name=frames]");
  var showRays = root.querySelector("input[name=rays]");
  var AXIS = ["#d62728", "#2ca02c", "#1f77b4"];
  var GREY = "#777", SUSPECT = "#e8590c", BOARD = "#333";
  var HOME = { az: -2.2, el: 0.5, zoom: 1, panX: 0, panY: 0 };
  var view = Object.assign({}, HOME);
  var hover = -1, pinned = -1, drag = null;
  var segs = [], labels = [], anchors = [];

  function apply(T, p) {
    return [
      T[0] * p[0] + T[1] * p[1] + T[2] * p[2] + T[3],
      T[4] * p[0] + T[5] * p[1] + T[6] * p[2] + T[7],
      T[8] * p[0] + T[9] * p[1] + T[10] * p[2] + T[11],
    ];
  }
  function origin(T) { return [T[3], T[7], T[11]]; }
  function seg(a, b, color, width, idx, kind, dash) {
    segs.push({ a: a, b: b, color: color, width: width, idx: idx, kind: kind, dash: !!dash });
  }
  function axes(T, len, width, idx, kind) {
    var o = origin(T);
    for (var k = 0; k < 3; k++) {
      var e = [0, 0, 0];
      e[k] = len;
      seg(o, apply(T, e), AXIS[k], width, idx, kind);
    }
  }
  function loop(T, pts, color, idx, kind) {
    var c = pts.map(function (p) { return apply(T, [p[0], p[1], p[2] || 0]); });
    for (var i = 0; i < c.length; i++) seg(c[i], c[(i + 1) % c.length], color, 1.2, idx, kind);
    return c;
  }
  function camera(T, color, idx) {
    var c = loop(T, data.frustum, color, idx, "cam");
    for (var i = 0; i < 4; i++) seg(origin(T), c[i], color, 1.2, idx, "cam");
  }
  function board(T, color, idx) { if (data.board) loop(T, data.board, color, idx, "board"); }

  function build() {
    var L = data.axis, g = data.grid;
    for (var x = g.lo[0]; x <= g.hi[0] + 1e-9; x += g.step)
      seg([x, g.lo[1], 0], [x, g.hi[1], 0], "#e6e6e6", 1, -1, "grid");
    for (var y = g.lo[1]; y <= g.hi[1] + 1e-9; y += g.step)
      seg([g.lo[0], y, 0], [g.hi[0], y, 0], "#e6e6e6", 1, -1, "grid");
    data.fixed.forEach(function (f) {
      axes(f.T, 2 * L, 3, -1, "fixed");
      if (f.cam) camera(f.T, BOARD, -1);
      if (f.name === "target") board(f.T, BOARD, -1);
      labels.push({ p: origin(f.T), text: f.name, idx: -1, bold: true });
    });
    ["x", "y", "z"].forEach(function (t, k) {
      var e = [0, 0, 0];
      e[k] = 2.25 * L;
      labels.push({ p: e, text: t, idx: -1, color: AXIS[k] });
    });
    data.views.forEach(function (v, i) {
      var col = v.suspect ? SUSPECT : GREY;
      axes(v.flange, 0.6 * L, 1.2, i, "frames");
      var camT = v.cam || data.fixed[1].T, tgtT = v.target || data.fixed[1].T;
      if (v.cam) { camera(v.cam, col, i); axes(v.cam, 0.5 * L, 1, i, "frames"); }
      if (v.target) { board(v.target, col, i); axes(v.target, 0.5 * L, 1, i, "frames"); }
      seg(origin(camT), origin(tgtT), "#bbb", 1, i, "rays", true);
      anchors.push({ p: origin(v.cam || v.target), idx: i });
      anchors.push({ p: origin(v.flange), idx: i });
      labels.push({ p: origin(v.cam || v.target), text: v.name, idx: i, suspect: v.suspect });
    });
  }

  var center = [0, 0, 0], radius = 1;
  function bounds() {
    var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    segs.forEach(function (s) {
      if (s.kind === "grid") return;
      [s.a, s.b].forEach(function (p) {
        for (var k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); }
      });
    });
    center = lo.map(function (l, k) { return (l + hi[k]) / 2; });
    radius = Math.max(1e-3, 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
  }

  // World point -> [screen x, screen y (CSS px), depth toward the viewer].
  function project(p, W, H) {
    var ca = Math.cos(view.az), sa = Math.sin(view.az), ce = Math.cos(view.el), se = Math.sin(view.el);
    var x = p[0] - center[0], y = p[1] - center[1], z = p[2] - center[2];
    var x1 = ca * x - sa * y, y1 = sa * x + ca * y;
    var up = se * y1 + ce * z, depth = -ce * y1 + se * z;
    var s = view.zoom * 0.46 * Math.min(W, H) / radius;
    return [W / 2 + view.panX + s * x1, H / 2 + view.panY - s * up, depth];
  }

  function visible(s) {
    if (s.kind === "frames" && !showFrames.checked) return false;
    return !(s.kind === "rays" && !showRays.checked);
  }

  function draw() {
    var dpr = window.devicePixelRatio || 1, W = canvas.clientWidth, H = canvas.clientHeight;
    if (canvas.width !== Math.round(W * dpr)) { canvas.width = Math.round(W * dpr); canvas.height = Math.round(H * dpr); }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, W, H);
    var sel = pinned >= 0 ? pinned : hover;
    var list = segs.filter(visible).map(function (s) {
      var a = project(s.a, W, H), b = project(s.b, W, H);
      return { s: s, a: a, b: b, d: (a[2] + b[2]) / 2 + (s.idx === sel && sel >= 0 ? 1e6 : 0) };
    });
    list.sort(function (u, v) { return u.d - v.d; });
    list.forEach(function (q) {
      var s = q.s, on = sel >= 0 && s.idx === sel;
      ctx.globalAlpha = sel >= 0 && s.idx >= 0 && !on ? 0.25 : 1;
      ctx.strokeStyle = s.color;
      ctx.lineWidth = s.width + (on ? 1.5 : 0);
      ctx.setLineDash(s.dash ? [2, 3] : []);
      ctx.beginPath();
      ctx.moveTo(q.a[0], q.a[1]);
      ctx.lineTo(q.b[0], q.b[1]);
      ctx.stroke();
    });
    ctx.globalAlpha = 1;
    ctx.setLineDash([]);
    drawLabels(W, H, sel);
    root.setAttribute("data-drawn", String(list.length));
    root.setAttribute("data-highlight", String(sel));
  }

  // Labels: fixed frames and axis letters always, view names only for the highlighted view and
  // the suspects; a label that would overlap one already drawn is left out.
  function drawLabels(W, H, sel) {
    var boxes = [];
    ctx.textBaseline = "bottom";
    labels.forEach(function (l) {
      if (l.idx >= 0 && l.idx !== sel && !l.suspect) return;
      var p = project(l.p, W, H);
      ctx.font = (l.bold || l.idx === sel ? "bold " : "") + "12px system-ui, sans-serif";
      var w = ctx.measureText(l.text).width, x = p[0] + 5, y = p[1] - 4;
      var box = [x, y - 13, x + w, y];
      var clash = boxes.some(function (b) { return box[0] < b[2] && b[0] < box[2] && box[1] < b[3] && b[1] < box[3]; });
      if (clash && l.idx !== sel) return;
      boxes.push(box);
      ctx.lineWidth = 3;
      ctx.strokeStyle = "rgba(255,255,255,0.9)";
      ctx.strokeText(l.text, x, y);
      ctx.fillStyle = l.color || (l.suspect ? SUSPECT : "#222");
      ctx.fillText(l.text, x, y);
    });
  }

  function nearest(mx, my) {
    var W = canvas.clientWidth, H = canvas.clientHeight, best = -1, bd = 12;
    anchors.forEach(function (a) {
      var p = project(a.p, W, H), d = Math.hypot(p[0] - mx, p[1] - my);
      if (d < bd) { bd = d; best = a.idx; }
    });
    return best;
  }

  function showTip(i, mx, my) {
    if (i < 0) { tip.style.display = "none"; return; }
    var v = data.views[i];
    tip.textContent = v.name + ": " + v.info;
    tip.style.display = "block";
    tip.style.left = Math.min(mx + 14, canvas.clientWidth - 260) + "px";
    tip.style.top = my + 14 + "px";
  }

  canvas.addEventListener("pointerdown", function (e) {
    drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey };
    try { canvas.setPointerCapture(e.pointerId); } catch (err) { /* pointer already gone */ }
  });
  canvas.addEventListener("pointermove", function (e) {
    var r = canvas.getBoundingClientRect(), mx = e.clientX - r.left, my = e.clientY - r.top;
    if (drag) {
      var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX;
      drag.y = e.clientY;
      if (drag.pan) { view.panX += dx; view.panY += dy; } else {
        view.az -= 0.01 * dx;
        view.el = Math.max(-1.55, Math.min(1.55, view.el + 0.01 * dy));
      }
      draw();
      return;
    }
    var i = nearest(mx, my);
    if (i !== hover) { hover = i; draw(); }
    showTip(pinned >= 0 ? pinned : i, mx, my);
  });
  canvas.addEventListener("pointerup", function () { drag = null; });
  canvas.addEventListener("pointerleave", function () { hover = -1; showTip(-1); draw(); });
  canvas.addEventListener("wheel", function (e) {
    e.preventDefault();
    view.zoom = Math.max(0.2, Math.min(50, view.zoom * Math.exp(-0.0015 * e.deltaY)));
    draw();
  }, { passive: false });
  function reset() { view = Object.assign({}, HOME); draw(); }
  canvas.addEventListener("dblclick", reset);
  root.querySelector("button[name=reset]").addEventListener("click", reset);
  pick.addEventListener("change", function () { pinned = parseInt(pick.value, 10); draw(); });
  showFrames.addEventListener("change", draw);
  showRays.addEventListener("change", draw);
  window.addEventListener("resize", draw);

  build();
  bounds();
  draw();
})();
