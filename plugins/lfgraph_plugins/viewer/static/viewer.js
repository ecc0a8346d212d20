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
  const state = { level: 0, pan: 0, scale: 1, dpr: 1, object: null, alpha: null, source: "", ready: false, xr: false, selects: 0 };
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

  // ---- 2-D view: the scene scaled to the stage's height (CSS px), drawn at the device pixel
  // ratio; the canvas is the whole scaled scene inside #stage, which clips it and pans by its
  // scrollLeft, so the canvas's on-screen box is the scene's (clicks map through it alone).
  const stage = document.getElementById("stage");
  const MAX_SIDE = 16384, MAX_AREA = 64e6;  // backing-store bounds Chromium and Firefox accept

  function layout() {
    const keep = state.ready ? (stage.scrollLeft + stage.clientWidth / 2) / state.scale : null;  // scene x at mid
    const avail = Math.max(1, stage.clientHeight);
    const scale = avail / S.height;                       // CSS px per scene pixel
    const cssW = S.width * scale, cssH = S.height * scale;
    let dpr = window.devicePixelRatio || 1;
    dpr = Math.min(dpr, MAX_SIDE / cssW, MAX_SIDE / cssH, Math.sqrt(MAX_AREA / (cssW * cssH)));
    canvas.style.width = `${cssW}px`; canvas.style.height = `${cssH}px`;
    canvas.width = Math.max(1, Math.round(cssW * dpr)); canvas.height = Math.max(1, Math.round(cssH * dpr));
    Object.assign(state, { scale, dpr, cssWidth: cssW, cssHeight: cssH, stageHeight: stage.clientHeight });
    draw();
    if (keep != null) panTo(keep * scale - stage.clientWidth / 2);
    else panTo(stage.scrollLeft);
  }

  function draw() {
    const img = images[state.level];
    ctx2d.setTransform(1, 0, 0, 1, 0, 0);
    ctx2d.imageSmoothingEnabled = canvas.width < S.width;  // smooth when shrinking, crisp pixels when enlarging
    ctx2d.imageSmoothingQuality = "high";
    ctx2d.fillStyle = "#000"; ctx2d.fillRect(0, 0, canvas.width, canvas.height);
    ctx2d.drawImage(img, 0, 0, S.width, S.height, 0, 0, canvas.width, canvas.height);
  }

  // scroll the stage to `left` CSS px (clamped by the browser); state.pan is the scene column at the left edge
  function panTo(left) {
    stage.scrollLeft = left;
    state.pan = stage.scrollLeft / state.scale;
  }

  // the scene pixel under a client (CSS) position, through the canvas's on-screen box only
  function scenePixel(clientX, clientY) {
    const r = canvas.getBoundingClientRect();
    return [(clientX - r.left) * S.width / r.width, (clientY - r.top) * S.height / r.height];
  }

  // the object whose ROI holds (x, y); of nested ROIs (an object before a backdrop) the smallest
  function objectAt(x, y) {
    const area = (o) => (o.roi[1] - o.roi[0]) * (o.roi[3] - o.roi[2]);
    return S.objects.filter(o => y >= o.roi[0] && y < o.roi[1] && x >= o.roi[2] && x < o.roi[3])
      .sort((a, b) => area(a) - area(b))[0] || null;
  }

  // Refocus on what is at scene pixel (x, y): the object there by its ROI, else the α map.
  function refocusAt(x, y, how) {
    state.lastClick = [x, y];
    const obj = objectAt(x, y);
    if (obj) return show(obj.level, { object: obj.name, alpha: obj.alpha, source: `${how} on the object` });
    if (alphaMap) {
      const a = alphaMap.at(x, y);
      if (Number.isFinite(a)) return show(nearestLevel(a), { object: null, alpha: a, source: `${how}, \u03b1 map at (${Math.floor(x)}, ${Math.floor(y)})` });
    }
    status.textContent = `nothing to refocus on at (${Math.floor(x)}, ${Math.floor(y)})`;
  }

  // drag pans; a press that moves less than 4 CSS px is a click
  let drag = null;
  canvas.addEventListener("pointerdown", (ev) => {
    drag = { x: ev.clientX, left: stage.scrollLeft, moved: false, id: ev.pointerId };
    canvas.setPointerCapture(ev.pointerId);
  });
  canvas.addEventListener("pointermove", (ev) => {
    if (!drag || ev.pointerId !== drag.id) return;
    const dx = ev.clientX - drag.x;
    if (!drag.moved && Math.abs(dx) < 4) return;
    drag.moved = true; canvas.classList.add("dragging");
    panTo(drag.left - dx);
  });
  function endDrag(ev) {
    if (!drag || ev.pointerId !== drag.id) return;
    const click = !drag.moved && ev.type === "pointerup";
    drag = null; canvas.classList.remove("dragging");
    if (click) { const [x, y] = scenePixel(ev.clientX, ev.clientY); refocusAt(x, y, "click"); }
  }
  canvas.addEventListener("pointerup", endDrag);
  canvas.addEventListener("pointercancel", endDrag);
  stage.addEventListener("wheel", (ev) => {
    const d = Math.abs(ev.deltaX) > Math.abs(ev.deltaY) ? ev.deltaX : ev.deltaY;
    if (stage.scrollWidth <= stage.clientWidth || !d) return;
    panTo(stage.scrollLeft + d); ev.preventDefault();
  }, { passive: false });
  window.addEventListener("keydown", (ev) => {
    const step = Math.max(16, Math.round(stage.clientWidth / 8));
    if (ev.key === "ArrowLeft") panTo(stage.scrollLeft - step);
    else if (ev.key === "ArrowRight") panTo(stage.scrollLeft + step);
    else if (ev.key === "Home") panTo(0);
    else if (ev.key === "End") panTo(stage.scrollWidth);
    else if (ev.key === "+" || ev.key === "=") show(state.level + 1);
    else if (ev.key === "-" || ev.key === "_") show(state.level - 1);
    else return;
    ev.preventDefault();
  });
  // a new window size (or anything else resizing the stage) re-scales the scene, keeping its middle in view
  new ResizeObserver(() => { if (state.ready && stage.clientHeight !== state.stageHeight) layout(); }).observe(stage);

  // ---- WebXR: the scene on a cylinder around the user, select = click ----
  let gl = null, xrSession = null, xrRef = null, prog = null, tex = null, mesh = null;
  const R = 2.0; // cylinder radius, metres

  // Scene coordinates here are continuous: pixel i spans [i, i + 1) (as clicks give them, and
  // texture coordinates x / width); S.cx, S.cy are pixel-centre indices, i.e. at cx + 0.5.
  // scene point → (azimuth θ, height Y) on the cylinder and back; θ > 0 to the right
  function pixelToCyl(x, y) {
    const f = S.focal_px, dx = x - S.cx - 0.5, dy = y - S.cy - 0.5;
    if (S.projection === "pinhole") { const th = Math.atan(dx / f); return [th, -dy * R * Math.cos(th) / f]; }
    return [dx / f, -dy * R / f];
  }
  function cylToPixel(th, Y) {
    const f = S.focal_px;
    if (S.projection === "pinhole") return [S.cx + 0.5 + f * Math.tan(th), S.cy + 0.5 - Y * f / (R * Math.cos(th))];
    return [S.cx + 0.5 + f * th, S.cy + 0.5 - Y * f / R];
  }

  // the scene's columns on the cylinder (nTh facets), each column's height from its projection
  function buildMesh() {
    const nTh = 192, nY = 16, v = [], idx = [];
    const [th0] = pixelToCyl(0, 0), [th1] = pixelToCyl(S.width, 0);
    for (let i = 0; i <= nTh; i++) {
      const th = th0 + (th1 - th0) * i / nTh;
      const [xPix] = cylToPixel(th, 0);
      for (let j = 0; j <= nY; j++) {
        const yPix = S.height * j / nY;
        const [, Y] = pixelToCyl(xPix, yPix);
        // position: forward is −z, right is +x
        v.push(R * Math.sin(th), Y, -R * Math.cos(th), xPix / S.width, yPix / S.height);
      }
    }
    const rows = nY + 1;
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

  // the current depth image at its full resolution as the cylinder's texture (mipmapped, so
  // the headset minifies it without aliasing); a GPU whose textures are smaller gets it
  // scaled to its limit, and the status says so
  function xrUpload() {
    if (!gl) return;
    const img = images[state.level], max = gl.getParameter(gl.MAX_TEXTURE_SIZE);
    let src = img;
    if (S.width > max || S.height > max) {
      const k = max / Math.max(S.width, S.height), c = document.createElement("canvas");
      c.width = Math.floor(S.width * k); c.height = Math.floor(S.height * k);
      c.getContext("2d").drawImage(img, 0, 0, c.width, c.height);
      src = c;
      console.warn(`VR texture scaled to ${c.width}\u00d7${c.height}: this GPU's textures are at most ${max} px`);
    }
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, gl.RGBA, gl.UNSIGNED_BYTE, src);
    gl.generateMipmap(gl.TEXTURE_2D);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    state.xrTexture = [src.width, src.height];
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
    if (S.alpha_map) alphaMap = decodeAlphaMap(S.alpha_map);
    objectButtons();
    layout();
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
  window.lfgraphViewer = { state, refocusAt, show, scene: S, scenePixel, pixelToCyl, cylToPixel, radius: R };
})();
