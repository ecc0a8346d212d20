// lfgraph VR viewer: click-to-refocus on a (wide) light-field scene, with WebXR.
// Plain browser APIs only (Canvas 2D, WebGL 2, WebXR); no third-party code. The scene
// (levels = images refocused at α, objects with ROIs, an optional per-pixel α map) comes
// from scene.js as window.LFGRAPH_SCENE, images as data: URIs so file:// pages may use them
// as WebGL textures.
(function () {
  "use strict";
  const S = window.LFGRAPH_SCENE;
  const canvas = document.getElementById("view");
  const ctx2d = canvas.getContext("2d");
  const status = document.getElementById("status");
  const state = { level: 0, pan: 0, object: null, alpha: null, source: "", ready: false, xr: false, selects: 0 };
  const images = [];
  let alphaMap = null;

  function decodeAlphaMap(d) {
    const bin = atob(d.data);
    const q = new Uint16Array(bin.length / 2);
    for (let i = 0; i < q.length; i++) q[i] = bin.charCodeAt(2 * i) | (bin.charCodeAt(2 * i + 1) << 8);
    return { width: d.width, height: d.height, at(x, y) {
      const xi = Math.min(d.width - 1, Math.max(0, Math.floor(x * d.width / S.width)));
      const yi = Math.min(d.height - 1, Math.max(0, Math.floor(y * d.height / S.height)));
      const v = q[yi * d.width + xi];
      return v === 65535 ? NaN : d.offset + d.scale * v;  // 65535: a gap no capture saw
    } };
  }

  function nearestLevel(alpha) {
    let best = 0;
    S.levels.forEach((l, i) => { if (Math.abs(l.alpha - alpha) < Math.abs(S.levels[best].alpha - alpha)) best = i; });
    return best;
  }

  function fmt(a) { return (a >= 0 ? "+" : "\u2212") + Math.abs(a).toFixed(3); }

  function show(level, info) {
    state.level = Math.max(0, Math.min(S.levels.length - 1, level));
    const l = S.levels[state.level];
    if (info) Object.assign(state, info); else Object.assign(state, { object: l.object || null, alpha: l.alpha, source: "level" });
    let text = state.object ? `${state.object}: \u03b1 ${fmt(state.alpha)}` : `\u03b1 ${fmt(state.alpha)}`;
    const obj = S.objects.find(o => o.name === state.object);
    let dist = obj && obj.distance_mm != null ? obj.distance_mm : null;
    if (dist == null && S.distance_model) {  // the depth calibration's α(z) = a − b/(z − z0), inverted
      const m = S.distance_model, d = m.a - state.alpha;
      if (d * Math.sign(m.b) > 0) dist = m.z0_mm + m.b / d;
    }
    state.distance_mm = dist;
    if (dist != null) text += ` \u00b7 ${obj && obj.distance_mm != null ? "" : "\u2248 "}${(dist / 10).toFixed(1)} cm`;
    text += ` \u2014 showing ${l.label} (${state.level + 1}/${S.levels.length}; ${state.source})`;
    status.textContent = text;
    draw();
    if (state.xr) xrUpload();
  }

  function draw() {
    const w = canvas.width, img = images[state.level];
    const maxPan = Math.max(0, S.width - w);
    state.pan = Math.max(0, Math.min(maxPan, state.pan));
    ctx2d.imageSmoothingEnabled = false;
    ctx2d.fillStyle = "#000"; ctx2d.fillRect(0, 0, w, canvas.height);
    ctx2d.drawImage(img, state.pan, 0, w, S.height, 0, 0, w, S.height);
  }

  function objectAt(x, y) {
    return S.objects.find(o => y >= o.roi[0] && y < o.roi[1] && x >= o.roi[2] && x < o.roi[3]) || null;
  }

  // Refocus on what is at scene pixel (x, y): the object there by its ROI, else the α map.
  function refocusAt(x, y, how) {
    const obj = objectAt(x, y);
    if (obj) return show(obj.level, { object: obj.name, alpha: obj.alpha, source: `${how} on the object` });
    if (alphaMap) {
      const a = alphaMap.at(x, y);
      if (Number.isFinite(a)) return show(nearestLevel(a), { object: null, alpha: a, source: `${how}, \u03b1 map at (${Math.round(x)}, ${Math.round(y)})` });
    }
    status.textContent = `nothing to refocus on at (${Math.round(x)}, ${Math.round(y)})`;
  }

  canvas.addEventListener("click", (ev) => {
    const r = canvas.getBoundingClientRect();
    const x = (ev.clientX - r.left) * canvas.width / r.width + state.pan;
    const y = (ev.clientY - r.top) * canvas.height / r.height;
    refocusAt(x, y, "click");
  });
  window.addEventListener("keydown", (ev) => {
    const step = Math.max(16, Math.round(canvas.width / 8));
    if (ev.key === "ArrowLeft") { state.pan -= step; draw(); }
    else if (ev.key === "ArrowRight") { state.pan += step; draw(); }
    else if (ev.key === "+" || ev.key === "=") show(state.level + 1);
    else if (ev.key === "-" || ev.key === "_") show(state.level - 1);
    else return;
    ev.preventDefault();
  });

  // ---- WebXR: the scene on a cylinder around the user, select = click ----
  let gl = null, xrSession = null, xrRef = null, prog = null, tex = null, mesh = null;
  const R = 2.0; // cylinder radius, metres

  // scene pixel → (azimuth θ, height Y) on the cylinder and back; θ > 0 to the right
  function pixelToCyl(x, y) {
    const f = S.focal_px, dx = x - S.cx, dy = y - S.cy;
    if (S.projection === "pinhole") { const th = Math.atan(dx / f); return [th, -dy * R * Math.cos(th) / f]; }
    return [dx / f, -dy * R / f];
  }
  function cylToPixel(th, Y) {
    const f = S.focal_px;
    if (S.projection === "pinhole") return [S.cx + f * Math.tan(th), S.cy - Y * f / (R * Math.cos(th))];
    return [S.cx + f * th, S.cy - Y * f / R];
  }

  function buildMesh() {
    const nTh = 96, nY = 2, v = [], idx = [];
    const [th0] = pixelToCyl(0, S.cy), [th1] = pixelToCyl(S.width, S.cy);
    for (let i = 0; i <= nTh; i++) {
      const th = th0 + (th1 - th0) * i / nTh;
      for (let j = 0; j <= nY * 8; j++) {
        const yPix = S.height * j / (nY * 8);
        const [, Y] = pixelToCyl(S.cx + S.focal_px * (S.projection === "pinhole" ? Math.tan(th) : th), yPix);
        // position: forward is −z, right is +x
        v.push(R * Math.sin(th), Y, -R * Math.cos(th), (S.cx + S.focal_px * (S.projection === "pinhole" ? Math.tan(th) : th)) / S.width, yPix / S.height);
      }
    }
    const rows = nY * 8 + 1;
    for (let i = 0; i < nTh; i++) for (let j = 0; j < rows - 1; j++) {
      const a = i * rows + j, b = a + rows;
      idx.push(a, b, a + 1, b, b + 1, a + 1);
    }
    return { v: new Float32Array(v), idx: new Uint16Array(idx) };
  }

  function compile() {
    const vs = `#version 300 es
      in vec3 pos; in vec2 uv; uniform mat4 proj, view; uniform vec3 centre; out vec2 vuv;
      void main() { vuv = uv; gl_Position = proj * view * vec4(pos + centre, 1.0); }`;
    const fs = `#version 300 es
      precision mediump float; in vec2 vuv; uniform sampler2D img; out vec4 col;
      void main() { col = texture(img, vuv); }`;
    const p = gl.createProgram();
    for (const [type, src] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
      const s = gl.createShader(type); gl.shaderSource(s, src); gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      gl.attachShader(p, s);
    }
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    return p;
  }

  function xrUpload() {
    if (!gl) return;
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, gl.RGBA, gl.UNSIGNED_BYTE, images[state.level]);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
  }

  function onSelect(ev) {
    const pose = ev.frame.getPose(ev.inputSource.targetRaySpace, xrRef);
    if (!pose) return;
    const m = pose.transform.matrix;            // column-major; ray along −z of the pose
    const c0 = state.centre || [0, 0, 0];
    const o = [m[12] - c0[0], m[13] - c0[1], m[14] - c0[2]], d = [-m[8], -m[9], -m[10]];
    // intersect with the cylinder x² + z² = R² (user at its axis)
    const a = d[0] * d[0] + d[2] * d[2], b = 2 * (o[0] * d[0] + o[2] * d[2]), c = o[0] * o[0] + o[2] * o[2] - R * R;
    const disc = b * b - 4 * a * c;
    if (a < 1e-9 || disc < 0) return;
    const t = (-b + Math.sqrt(disc)) / (2 * a);
    const p = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
    const [x, y] = cylToPixel(Math.atan2(p[0], -p[2]), p[1]);
    state.selects += 1;
    state.lastSelect = [x, y];
    if (x >= 0 && x < S.width && y >= 0 && y < S.height) refocusAt(x, y, "select");
  }

  function onXRFrame(t, frame) {
    const session = frame.session;
    session.requestAnimationFrame(onXRFrame);
    const pose = frame.getViewerPose(xrRef);
    if (!pose) return;
    if (!state.centre) { const p = pose.transform.position; state.centre = [p.x, p.y, p.z]; }
    const layer = session.renderState.baseLayer;
    gl.bindFramebuffer(gl.FRAMEBUFFER, layer.framebuffer);
    gl.clearColor(0, 0, 0, 1); gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.useProgram(prog);
    for (const view of pose.views) {
      const vp = layer.getViewport(view);
      gl.viewport(vp.x, vp.y, vp.width, vp.height);
      gl.uniformMatrix4fv(gl.getUniformLocation(prog, "proj"), false, view.projectionMatrix);
      gl.uniformMatrix4fv(gl.getUniformLocation(prog, "view"), false, view.transform.inverse.matrix);
      gl.uniform3fv(gl.getUniformLocation(prog, "centre"), state.centre);
      gl.bindVertexArray(mesh);
      gl.drawElements(gl.TRIANGLES, mesh.count, gl.UNSIGNED_SHORT, 0);
    }
    state.xrFrames = (state.xrFrames || 0) + 1;
  }

  async function enterVR() {
    const glCanvas = document.createElement("canvas");
    gl = glCanvas.getContext("webgl2", { xrCompatible: true });
    if (!gl) throw new Error("WebGL 2 is not available for VR");
    xrSession = await navigator.xr.requestSession("immersive-vr");
    xrSession.updateRenderState({ baseLayer: new XRWebGLLayer(xrSession, gl) });
    xrRef = await xrSession.requestReferenceSpace("local");
    prog = compile();
    const m = buildMesh();
    mesh = gl.createVertexArray(); gl.bindVertexArray(mesh); mesh.count = m.idx.length;
    const vb = gl.createBuffer(); gl.bindBuffer(gl.ARRAY_BUFFER, vb); gl.bufferData(gl.ARRAY_BUFFER, m.v, gl.STATIC_DRAW);
    const ib = gl.createBuffer(); gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ib); gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, m.idx, gl.STATIC_DRAW);
    const lp = gl.getAttribLocation(prog, "pos"), lu = gl.getAttribLocation(prog, "uv");
    gl.enableVertexAttribArray(lp); gl.vertexAttribPointer(lp, 3, gl.FLOAT, false, 20, 0);
    gl.enableVertexAttribArray(lu); gl.vertexAttribPointer(lu, 2, gl.FLOAT, false, 20, 12);
    tex = gl.createTexture();
    state.xr = true;
    xrUpload();
    xrSession.addEventListener("select", onSelect);
    xrSession.addEventListener("end", () => { state.xr = false; state.centre = null; gl = null; xrSession = null; });
    xrSession.requestAnimationFrame(onXRFrame);
  }

  async function offerVR() {
    const button = document.getElementById("enter-vr");
    if (!navigator.xr) return;
    let ok = false;
    try { ok = await navigator.xr.isSessionSupported("immersive-vr"); } catch (e) { ok = false; }
    if (!ok) return;
    button.hidden = false;
    button.addEventListener("click", () => enterVR().catch((e) => { status.textContent = `VR failed: ${e.message}`; console.warn(e); }));
  }

  function objectButtons() {
    const list = document.getElementById("objects");
    for (const o of S.objects) {
      const b = document.createElement("button");
      b.textContent = o.name; b.dataset.object = o.name;
      b.addEventListener("click", () => show(o.level, { object: o.name, alpha: o.alpha, source: "label" }));
      list.appendChild(b);
    }
  }

  function start() {
    canvas.width = Math.min(S.width, Math.max(64, Math.floor(document.documentElement.clientWidth - 32)));
    canvas.height = S.height;
    if (S.alpha_map) alphaMap = decodeAlphaMap(S.alpha_map);
    objectButtons();
    show(S.start_level || 0);
    state.ready = true;
    document.body.dataset.ready = "1";
    offerVR();
  }

  let pending = S.levels.length;
  S.levels.forEach((l, i) => {
    const im = new Image();
    im.onload = () => { if (--pending === 0) start(); };
    im.onerror = () => { status.textContent = `image ${l.label} did not load`; console.error(`image ${l.label} did not load`); };
    im.src = l.src;
    images[i] = im;
  });
  window.lfgraphViewer = { state, refocusAt, show, scene: S, pixelToCyl, cylToPixel, radius: R };
})();
