// handdyn report: the 3D view of the hand and the object, the time cursor shared with the plots.
// Data (the JSON block with id hd-data, written by handdyn.report): geom (static geometry), anim (frames), plots
// (a Plotly figure with the time series), tables, meta. Poses are 3x4 row-major [R | p] in the palm frame (m).
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("hd-data").textContent);
  const G = D.geom, A = D.anim, F = A.t.length, K = G.finger_names.length;
  const NAX = G.planar ? 1 : 2;              // index of the contact normal among the contact frame's axes
  const TAN = G.planar ? [0, 2] : [0, 1];    // the tangent axes
  const sceneDiv = document.getElementById("hd-scene");
  const plotsDiv = document.getElementById("hd-plots");
  const hasPlots = !!(D.plots && D.plots.data && D.plots.data.length);

  // ---------------------------------------------------------------- small geometry helpers
  const apply = (g, p) => [g[0] * p[0] + g[1] * p[1] + g[2] * p[2] + g[3],
                           g[4] * p[0] + g[5] * p[1] + g[6] * p[2] + g[7],
                           g[8] * p[0] + g[9] * p[1] + g[10] * p[2] + g[11]];
  const axis = (g, j) => [g[j], g[4 + j], g[8 + j]];
  const origin = (g) => [g[3], g[7], g[11]];
  const add = (a, b, s) => [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]];
  const norm = (a) => Math.hypot(a[0], a[1], a[2]);

  function sphereMesh(n1, n2) {      // unit sphere: points and triangles
    const pts = [], I = [], J = [], Kk = [];
    for (let a = 0; a <= n1; a++) {
      const th = Math.PI * a / n1;
      for (let b = 0; b < n2; b++) {
        const ph = 2 * Math.PI * b / n2;
        pts.push([Math.sin(th) * Math.cos(ph), Math.sin(th) * Math.sin(ph), Math.cos(th)]);
      }
    }
    for (let a = 0; a < n1; a++) for (let b = 0; b < n2; b++) {
      const p = a * n2 + b, q = a * n2 + (b + 1) % n2;
      I.push(p, q); J.push(p + n2, p + n2); Kk.push(q, q + n2);
    }
    return { pts, i: I, j: J, k: Kk };
  }
  function boxMesh(s) {
    const h = [s[0] / 2, s[1] / 2, s[2] / 2], pts = [];
    for (let c = 0; c < 8; c++) pts.push([(c & 1 ? 1 : -1) * h[0], (c & 2 ? 1 : -1) * h[1], (c & 4 ? 1 : -1) * h[2]]);
    const quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]];
    const I = [], J = [], Kk = [];
    for (const q of quads) { I.push(q[0], q[0]); J.push(q[1], q[2]); Kk.push(q[2], q[3]); }
    const edges = [[0, 1], [1, 3], [3, 2], [2, 0], [4, 5], [5, 7], [7, 6], [6, 4], [0, 4], [1, 5], [2, 6], [3, 7]];
    return { pts, i: I, j: J, k: Kk, edges };
  }
  function cylinderMesh(r, h, n) {
    const pts = [], I = [], J = [], Kk = [], edges = [];
    for (let b = 0; b < n; b++) {
      const ph = 2 * Math.PI * b / n;
      pts.push([r * Math.cos(ph), r * Math.sin(ph), -h / 2], [r * Math.cos(ph), r * Math.sin(ph), h / 2]);
    }
    pts.push([0, 0, -h / 2], [0, 0, h / 2]);
    for (let b = 0; b < n; b++) {
      const p = 2 * b, q = 2 * ((b + 1) % n);
      I.push(p, p + 1, p, p + 1); J.push(q, q, q, q + 1); Kk.push(q + 1, p + 1, 2 * n, 2 * n + 1);
      edges.push([p, q], [p + 1, q + 1]);
    }
    return { pts, i: I, j: J, k: Kk, edges };
  }
  function objectMesh(o) {
    if (o.shape === "box") return boxMesh(o.size);
    if (o.shape === "cylinder") return cylinderMesh(o.radius, o.height, 32);
    if (o.shape === "mesh") {
      const f = o.faces;
      return { pts: o.vertices, i: f.map((x) => x[0]), j: f.map((x) => x[1]), k: f.map((x) => x[2]), edges: [] };
    }
    const s = sphereMesh(16, 24);
    s.pts = s.pts.map((p) => [o.radius * p[0], o.radius * p[1], o.radius * p[2]]);
    s.edges = [];
    for (const ax of [[0, 1], [1, 2], [0, 2]]) for (let b = 0; b < 48; b++) {   // three great circles
      const e = [0, 0, 0], a0 = 2 * Math.PI * b / 48;
      e[ax[0]] = o.radius * Math.cos(a0); e[ax[1]] = o.radius * Math.sin(a0);
      s.edges.push(e);
    }
    s.circles = true;
    return s;
  }
  const OBJ = objectMesh(G.object), TIP = sphereMesh(8, 14), NCONE = 20;
  const CONE_I = [], CONE_J = [], CONE_K = [];
  for (let b = 0; b < NCONE; b++) { CONE_I.push(0); CONE_J.push(1 + b); CONE_K.push(1 + (b + 1) % NCONE); }

  function edgeLine(mesh, g) {       // the object's edges (or great circles) as one polyline with gaps
    const x = [], y = [], z = [];
    const push = (p) => { x.push(p[0]); y.push(p[1]); z.push(p[2]); };
    const gap = () => { x.push(null); y.push(null); z.push(null); };
    if (mesh.circles) {
      for (let c = 0; c < 3; c++) { for (let b = 0; b <= 48; b++) push(apply(g, mesh.edges[c * 48 + b % 48])); gap(); }
    } else {
      for (const e of mesh.edges) { push(apply(g, mesh.pts[e[0]])); push(apply(g, mesh.pts[e[1]])); gap(); }
    }
    return [x, y, z];
  }
  function cols(pts) { return [pts.map((p) => p[0]), pts.map((p) => p[1]), pts.map((p) => p[2])]; }

  // ---------------------------------------------------------------- traces (fixed order; index map for updates)
  const traces = [], idx = {};
  const light = { ambient: 0.55, diffuse: 0.7, specular: 0.2, roughness: 0.6 };
  function addTrace(key, t) { idx[key] = traces.length; traces.push(t); }
  const mesh = (m, color, opacity, name, extra) => Object.assign({
    type: "mesh3d", x: [], y: [], z: [], i: m.i, j: m.j, k: m.k, color, opacity, name, flatshading: false,
    lighting: light, hoverinfo: "name", showlegend: false }, extra || {});
  const line = (color, width, name, extra) => Object.assign({
    type: "scatter3d", mode: "lines", x: [], y: [], z: [], line: { color, width }, name, hoverinfo: "name",
    showlegend: false, connectgaps: false }, extra || {});
  addTrace("obj", mesh(OBJ, G.object_color, 0.45, G.object_label, { showlegend: true, legendgroup: "obj" }));
  addTrace("objedge", line("#34495e", 3, "object edges", { legendgroup: "obj" }));
  if (A.g_d) addTrace("des", line("#7f8c8d", 2, "desired object pose", { showlegend: true, line: {
    color: "#7f8c8d", width: 2, dash: "dash" } }));
  for (let i = 0; i < K; i++) {
    const c = G.colors[i];
    addTrace("link" + i, { type: "scatter3d", mode: "lines+markers", x: [], y: [], z: [], name: G.finger_names[i],
      line: { color: c, width: 9 }, marker: { color: c, size: 4, line: { color: "#222", width: 1 } },
      legendgroup: "f" + i, showlegend: true, hoverinfo: "name" });
    addTrace("tip" + i, mesh(TIP, c, 1.0, G.finger_names[i] + " fingertip", { legendgroup: "f" + i }));
    addTrace("cone" + i, mesh({ i: CONE_I, j: CONE_J, k: CONE_K }, c, 0.22, "friction cone, μ = " + G.mu[i],
      { legendgroup: "cones", showlegend: i === 0, name: "friction cones (μ " + G.mu_text + ")" }));
  }
  const forceKinds = [["force", "#c0392b", G.force_label], ["force_model", "#2c3e50", "model contact forces"]];
  for (const [key, color, name] of forceKinds) {
    if (!A[key]) continue;
    addTrace(key, line(color, key === "force" ? 7 : 3, name, { showlegend: true, legendgroup: key }));
    addTrace(key + "_head", mesh({ i: [], j: [], k: [] }, color, 1.0, name, { legendgroup: key }));
  }
  if (A.torsion) addTrace("torsion", line("#e84393", 5, G.torsion_label, { showlegend: true, legendgroup: "torsion" }));
  const frameColors = ["#e74c3c", "#27ae60", "#2980b9"];
  for (let a = 0; a < 3; a++) addTrace("axis" + a, line(frameColors[a], 4, "contact frames (x red, y green, " +
    "z blue; normal: " + "xyz"[NAX] + ")", { legendgroup: "frames", showlegend: a === 0 }));
  addTrace("cpts", { type: "scatter3d", mode: "markers", x: [], y: [], z: [], name: "contact points",
    marker: { color: "#111", size: 3 }, hoverinfo: "name", showlegend: false, legendgroup: "frames" });

  // ---------------------------------------------------------------- one frame's geometry
  function arrows(vecs, f, scale, out) {      // force arrows ending at the contact points, heads as cones
    const x = [], y = [], z = [], hx = [], hy = [], hz = [], I = [], J = [], Kk = [];
    for (let i = 0; i < K; i++) {
      const v = vecs[f][i], p = origin(A.g_pc[f][i]), n = norm(v), o = hx.length;
      for (let b = 0; b < 12; b++) { I.push(o); J.push(o + 1 + b); Kk.push(o + 1 + (b + 1) % 12); }
      if (!(n > 1e-9)) {            // no force: a collapsed head keeps the mesh's topology fixed
        for (let b = 0; b < 13; b++) { hx.push(p[0]); hy.push(p[1]); hz.push(p[2]); }
        continue;
      }
      const u = [v[0] / n, v[1] / n, v[2] / n], len = n * scale, hl = Math.min(0.35 * len, G.head_length);
      const tail = add(p, u, -len), base = add(p, u, -hl);
      x.push(tail[0], base[0], null); y.push(tail[1], base[1], null); z.push(tail[2], base[2], null);
      const e1 = Math.abs(u[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
      let w1 = [u[1] * e1[2] - u[2] * e1[1], u[2] * e1[0] - u[0] * e1[2], u[0] * e1[1] - u[1] * e1[0]];
      const nw = norm(w1); w1 = [w1[0] / nw, w1[1] / nw, w1[2] / nw];
      const w2 = [u[1] * w1[2] - u[2] * w1[1], u[2] * w1[0] - u[0] * w1[2], u[0] * w1[1] - u[1] * w1[0]];
      const r = 0.45 * hl;
      hx.push(p[0]); hy.push(p[1]); hz.push(p[2]);
      for (let b = 0; b < 12; b++) {
        const a0 = 2 * Math.PI * b / 12, q = add(add(base, w1, r * Math.cos(a0)), w2, r * Math.sin(a0));
        hx.push(q[0]); hy.push(q[1]); hz.push(q[2]);
      }
    }
    out.line = [x, y, z]; out.head = [hx, hy, hz, I, J, Kk];
  }

  function torsionArcs(f) {     // soft-finger torsion: an arc about the contact normal, its angle ∝ |τ|, a barb
    const out = [[], [], []], rho = G.torsion_radius, NSEG = 24;   // at its end turning the right-hand way of τ
    const push = (q) => { for (let d = 0; d < 3; d++) out[d].push(q === null ? null : q[d]); };
    for (let i = 0; i < K; i++) {
      const tau = A.torsion[f][i];
      if (!(Math.abs(tau) > 1e-12)) continue;
      const g = A.g_pc[f][i], p = origin(g), t1 = axis(g, TAN[0]), t2 = axis(g, TAN[1]), sg = tau < 0 ? -1 : 1;
      const ext = sg * 2 * Math.PI * Math.min(Math.abs(tau) / G.torsion_ref, 0.97);
      const at = (a, r) => add(add(p, t1, r * Math.cos(a)), t2, r * Math.sin(a));
      for (let b = 0; b <= NSEG; b++) push(at(ext * b / NSEG, rho));
      const back = ext - sg * 0.35;   // the barb: two short strokes back from the end
      push(null); push(at(back, 0.8 * rho)); push(at(ext, rho)); push(at(back, 1.2 * rho)); push(null);
    }
    return out;
  }

  function frameData(f) {
    const X = [], Y = [], Z = [], ids = [], topo = {};
    const put = (key, xyz) => { ids.push(idx[key]); X.push(xyz[0]); Y.push(xyz[1]); Z.push(xyz[2]); };
    put("obj", cols(OBJ.pts.map((p) => apply(A.g_po[f], p))));
    put("objedge", edgeLine(OBJ, A.g_po[f]));
    if (A.g_d) put("des", edgeLine(OBJ, A.g_d[f]));
    const cp = [[], [], []], ax = [0, 1, 2].map(() => [[], [], []]);
    for (let i = 0; i < K; i++) {
      put("link" + i, cols(A.links[f][i]));
      const c = A.tips[f][i], r = G.tip_radius[i];
      put("tip" + i, cols(TIP.pts.map((p) => [c[0] + r * p[0], c[1] + r * p[1], c[2] + r * p[2]])));
      const g = A.g_pc[f][i], p = origin(g), nrm = axis(g, NAX), t1 = axis(g, TAN[0]), t2 = axis(g, TAN[1]);
      const h = G.cone_height, rr = G.mu[i] * h, cone = [p];
      for (let b = 0; b < NCONE; b++) {      // opens away from the object: the arrows' tails lie inside it
        const a0 = 2 * Math.PI * b / NCONE;
        cone.push(add(add(add(p, nrm, -h), t1, rr * Math.cos(a0)), t2, rr * Math.sin(a0)));
      }
      put("cone" + i, cols(cone));
      for (let d = 0; d < 3; d++) cp[d].push(p[d]);
      for (let a = 0; a < 3; a++) {
        const e = add(p, axis(g, a), G.frame_length);
        for (let d = 0; d < 3; d++) ax[a][d].push(p[d], e[d], null);
      }
    }
    if (A.torsion) put("torsion", torsionArcs(f));
    for (let a = 0; a < 3; a++) put("axis" + a, ax[a]);
    put("cpts", cp);
    for (const [key] of forceKinds) {
      if (!A[key]) continue;
      const out = {};
      arrows(A[key], f, G.force_scale, out);
      put(key, out.line);
      put(key + "_head", out.head);
      topo[idx[key + "_head"]] = out.head.slice(3);
    }
    return { ids, X, Y, Z, topo };
  }

  // ---------------------------------------------------------------- the 3D figure
  const d0 = frameData(0);
  d0.ids.forEach((id, n) => { traces[id].x = d0.X[n]; traces[id].y = d0.Y[n]; traces[id].z = d0.Z[n]; });
  for (const id in d0.topo) [traces[id].i, traces[id].j, traces[id].k] = d0.topo[id];
  const B = G.bounds, span = [0, 1, 2].map((d) => B[1][d] - B[0][d]), big = Math.max(...span);
  const axisStyle = (d, title) => ({ title: { text: title }, range: [B[0][d], B[1][d]], showbackground: true,
    backgroundcolor: "#f4f6f8", gridcolor: "#d5d8dc", zerolinecolor: "#aab", tickformat: ".2f" });
  const layout = {
    margin: { l: 0, r: 0, t: 64, b: 0 }, paper_bgcolor: "#fff", uirevision: "keep",
    legend: { orientation: "h", x: 0.0, y: 1.0, yanchor: "bottom", bgcolor: "rgba(255,255,255,0.85)", font: { size: 11 } },
    annotations: [{ text: G.view_title, showarrow: false, xref: "paper", yref: "paper", x: 1, y: 0, xanchor: "right",
                    yanchor: "bottom", font: { size: 11, color: "#555" } }],
    scene: { domain: { x: [0, 1], y: [0, 1] }, aspectmode: "manual",
      aspectratio: { x: span[0] / big, y: span[1] / big, z: span[2] / big },
      xaxis: axisStyle(0, "x (m)"), yaxis: axisStyle(1, "y (m)"), zaxis: axisStyle(2, "z (m)"),
      camera: { eye: { x: G.camera[0], y: G.camera[1], z: G.camera[2] }, up: { x: G.up[0], y: G.up[1], z: G.up[2] } } },
  };
  const config = { displaylogo: false, responsive: true };

  // ---------------------------------------------------------------- the time cursor
  const slider = document.getElementById("hd-slider"), timeLabel = document.getElementById("hd-time");
  const playBtn = document.getElementById("hd-play"), speedSel = document.getElementById("hd-speed");
  let frame = 0, playing = false, simTime = A.t[0], lastWall = null, pending = false;
  slider.max = String(F - 1);

  function frameAt(t) {                        // the last frame at or before t
    let lo = 0, hi = F - 1;
    if (t >= A.t[hi]) return hi;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (A.t[mid] <= t) lo = mid; else hi = mid; }
    return lo;
  }
  function draw() {
    pending = false;
    const d = frameData(frame);
    Plotly.restyle(sceneDiv, { x: d.X, y: d.Y, z: d.Z }, d.ids);
    moveCursor();
  }
  // The plots' time cursor: one line over every row (their time axes are matched), moved without redrawing them.
  const cursor = document.createElement("div");
  cursor.id = "hd-cursor";
  cursor.className = "cursor";
  function moveCursor() {
    const fl = plotsDiv._fullLayout;
    if (!hasPlots || !fl || !fl.xaxis) return;
    const xa = fl.xaxis, px = xa._offset + xa.l2p(A.t[frame]);
    cursor.style.left = px + "px";
    cursor.style.top = fl.margin.t + "px";
    cursor.style.height = (fl.height - fl.margin.t - fl.margin.b) + "px";
    cursor.style.display = px >= xa._offset && px <= xa._offset + xa._length ? "block" : "none";
  }
  function setFrame(f, fromPlay) {
    frame = Math.max(0, Math.min(F - 1, Math.round(f)));
    if (!fromPlay) simTime = A.t[frame];
    slider.value = String(frame);
    timeLabel.textContent = "t = " + A.t[frame].toFixed(3) + " s";
    if (!pending) { pending = true; requestAnimationFrame(draw); }
  }
  function tick(now) {
    if (!playing) return;
    if (lastWall !== null) simTime += (now - lastWall) / 1000 * parseFloat(speedSel.value);
    lastWall = now;
    if (simTime >= A.t[F - 1]) { setFrame(F - 1, true); pause(); return; }
    setFrame(frameAt(simTime), true);
    requestAnimationFrame(tick);
  }
  function play() {
    if (playing || F < 2) return;
    if (frame >= F - 1) { frame = 0; simTime = A.t[0]; }
    playing = true; lastWall = null; playBtn.innerHTML = "&#10074;&#10074; Pause";
    requestAnimationFrame(tick);
  }
  function pause() { playing = false; playBtn.innerHTML = "&#9654; Play"; }
  playBtn.addEventListener("click", () => (playing ? pause() : play()));
  slider.addEventListener("input", () => { pause(); setFrame(parseInt(slider.value, 10)); });
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "SELECT" || e.target.tagName === "INPUT" && e.target.type !== "range") return;
    if (e.code === "Space") { e.preventDefault(); playing ? pause() : play(); }
  });

  // ---------------------------------------------------------------- page: meta, tables, plots
  function table(title, rows, header) {
    const h = "<h2>" + title + "</h2><table>" + (header ? "<tr>" + header.map((c) => "<th>" + c + "</th>").join("") + "</tr>" : "");
    return h + rows.map((r) => "<tr>" + r.map((c, n) => "<td" + (n && typeof c === "number" ? " class=num" : "") + ">" +
      (typeof c === "number" ? (Number.isInteger(c) ? c : c.toPrecision(4)) : String(c)) + "</td>").join("") + "</tr>").join("") + "</table>";
  }
  document.getElementById("hd-meta").innerHTML = D.meta_html || "";
  document.getElementById("hd-legend-note").textContent = G.note || "";
  document.getElementById("hd-tables").innerHTML = (D.tables || []).map((t) => table(t.title, t.rows, t.header)).join("");
  if (F < 2) document.body.classList.add("static");
  const ready = [Plotly.newPlot(sceneDiv, traces, layout, config)];
  if (hasPlots) {
    ready.push(Plotly.newPlot(plotsDiv, D.plots.data, D.plots.layout, config).then(() => {
      plotsDiv.appendChild(cursor);
      plotsDiv.on("plotly_click", (ev) => { if (ev.points && ev.points.length) { pause(); setFrame(frameAt(ev.points[0].x)); } });
      plotsDiv.on("plotly_relayout", moveCursor);
      window.addEventListener("resize", moveCursor);
    }));
  }
  window.handdyn = { setFrame, play, pause, frames: F, frame: () => frame, time: () => A.t[frame], playing: () => playing,
                     ready: Promise.all(ready).then(() => { setFrame(0); return true; }) };
})();
