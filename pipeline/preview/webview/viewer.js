// furpipe's browser viewer: draws a fur asset with WebGL2 the way the moderngl delegate does
// (furpipe/preview/gl.py): the bald skin, then the fins (depth writes off), then every shell in
// one instanced draw (layer = gl_InstanceID, fur length a uniform; depth written), blended
// premultiplied into a half-float frame; then the preview's OCIO display view (a baked 3D LUT).
// The programs, vertex attribute table, options and lights all come from asset.js, written by
// furpipe from the same shader bodies and tables the desktop renderer uses.
"use strict";
(function () {
  const A = window.FURPIPE_ASSET;
  const viewer = window.furpipeViewer = { framesDrawn: 0, ready: false, error: null };
  const canvas = document.getElementById("view");
  const $ = (id) => document.getElementById(id);

  function fail(msg) {
    viewer.error = String(msg);
    const e = $("error");
    e.textContent = "furpipe viewer: " + msg;
    e.style.display = "block";
  }

  // -- small vector and matrix helpers (float64, column vectors, matrices row-major arrays) --
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
  const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => Math.sqrt(dot(a, a));
  const unit = (a) => { const n = norm(a); return n > 1e-300 ? mul(a, 1 / n) : a; };

  // The camera of furpipe/preview/camera.py: basis, view rotation, projection, orbit, dolly.
  function basis(c) {
    const f = unit(sub(c.target, c.eye));
    let r = unit(cross(f, c.up));
    if (norm(r) < 1e-12) r = unit(cross(f, [1, 0, 0]));
    return [r, cross(r, f), f];
  }
  function viewProj(c, aspect) {
    const [r, u, f] = basis(c);
    const t = 1 / Math.tan(c.fov_y * Math.PI / 360), n = c.near, fa = c.far;
    const P = [t / aspect, 0, 0, 0, 0, t, 0, 0, 0, 0, (fa + n) / (n - fa), 2 * fa * n / (n - fa), 0, 0, -1, 0];
    const V = [...r, 0, ...u, 0, -f[0], -f[1], -f[2], 0, 0, 0, 0, 1];
    return matmul(P, V);
  }
  function matmul(a, b) {
    const o = new Array(16).fill(0);
    for (let i = 0; i < 4; i++) for (let j = 0; j < 4; j++) for (let k = 0; k < 4; k++) o[4 * i + j] += a[4 * i + k] * b[4 * k + j];
    return o;
  }
  const transpose = (m) => [0, 4, 8, 12, 1, 5, 9, 13, 2, 6, 10, 14, 3, 7, 11, 15].map((i) => m[i]);
  function rotate(v, axis, a) {   // Rodrigues, axis unit
    return add(add(mul(v, Math.cos(a)), mul(cross(axis, v), Math.sin(a))), mul(axis, dot(axis, v) * (1 - Math.cos(a))));
  }
  function orbit(c, dAz, dEl) {
    let off = sub(c.eye, c.target);
    const up = unit(c.up);
    off = rotate(off, up, dAz * Math.PI / 180);
    const r = unit(cross(off, up));
    const moved = rotate(off, r, dEl * Math.PI / 180);
    if (Math.abs(dot(unit(moved), up)) < 0.995) off = moved;      // stop short of the poles
    return { ...c, eye: add(c.target, off) };
  }
  // The controls of furpipe/preview/controls.py, with its constants (A.controls)
  const C = A.controls;
  function dragCamera(c, dx, dy) { return orbit(c, -dx * C.orbit_deg_per_px, dy * C.orbit_deg_per_px); }
  // zoom by wheel notches away from the user, kept within C.min_zoom..C.max_zoom of the first view's distance
  function zoomCamera(c, notches) {
    const d = norm(sub(c.eye, c.target)), d0 = norm(sub(A.camera.eye, A.camera.target));
    const want = Math.min(Math.max(d * Math.pow(C.zoom_per_notch, notches), C.min_zoom * d0), C.max_zoom * d0);
    // the clipping planes follow, so nothing is cut when near or far
    return { ...c, eye: add(c.target, mul(unit(sub(c.eye, c.target)), want)),
             near: A.camera.near * want / d0, far: A.camera.far + (want - d0) };
  }
  // world size of a pixel of an image h tall, `dist` in front of the camera (Camera.pixel_size)
  function pixelSize(c, dist, h) { return 2 * dist * Math.tan(c.fov_y * Math.PI / 360) / h; }
  function pan(c, dx, dy, height) {
    const [r, u] = basis(c);
    const s = pixelSize(c, norm(sub(c.eye, c.target)), Math.max(height, 1));
    const d = add(mul(r, -dx * s), mul(u, dy * s));
    return { ...c, eye: add(c.eye, d), target: add(c.target, d) };
  }

  // -- data -----------------------------------------------------------------------------------
  async function inflate(b64) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
    return new Uint8Array(await new Response(stream).arrayBuffer());
  }
  const TYPES = { f4: Float32Array, u4: Uint32Array, u1: Uint8Array, f2: Uint16Array };
  function array(data, name) {
    const m = A.blob[name];
    return new TYPES[m.type](data.buffer, data.byteOffset + m.offset, m.bytes / TYPES[m.type].BYTES_PER_ELEMENT);
  }

  // -- GL -------------------------------------------------------------------------------------
  let gl, blob = null, progs = {}, prims = [], frame = null, lutTex = null, floatFrame = false;

  function compile(name, src) {
    const make = (type, text) => {
      const s = gl.createShader(type);
      gl.shaderSource(s, text);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(name + " shader: " + gl.getShaderInfoLog(s));
      return s;
    };
    const p = gl.createProgram();
    gl.attachShader(p, make(gl.VERTEX_SHADER, src.vertex));
    gl.attachShader(p, make(gl.FRAGMENT_SHADER, src.fragment));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(name + " program: " + gl.getProgramInfoLog(p));
    const uniforms = {};
    for (let i = 0; i < gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS); i++) {
      const u = gl.getActiveUniform(p, i);
      uniforms[u.name] = { loc: gl.getUniformLocation(p, u.name), type: u.type };
    }
    return { p, uniforms };
  }

  // Set the uniforms a program declares (others are skipped: the compiler drops unused ones).
  function setUniforms(prog, values) {
    for (const [name, v] of Object.entries(values)) {
      const u = prog.uniforms[name];
      if (!u) continue;
      switch (u.type) {
        case gl.FLOAT: gl.uniform1f(u.loc, v); break;
        case gl.FLOAT_VEC2: gl.uniform2fv(u.loc, v); break;
        case gl.FLOAT_VEC3: gl.uniform3fv(u.loc, v); break;
        case gl.FLOAT_VEC4: gl.uniform4fv(u.loc, v); break;
        case gl.FLOAT_MAT4: gl.uniformMatrix4fv(u.loc, false, v); break;   // v: column-major
        default: gl.uniform1i(u.loc, v);                                  // int, samplers
      }
    }
  }

  function texture(kind, pixels, shape, opts) {
    const t = gl.createTexture();
    gl.bindTexture(kind, t);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    if (kind === gl.TEXTURE_2D_ARRAY) {
      const [L, H, W] = shape;
      gl.texImage3D(kind, 0, opts.internal, W, H, L, 0, opts.format, opts.type, pixels);
    } else if (kind === gl.TEXTURE_3D) {
      const [D, H, W] = shape;
      gl.texImage3D(kind, 0, opts.internal, W, H, D, 0, opts.format, opts.type, pixels);
    } else {
      gl.texImage2D(kind, 0, opts.internal, shape[1], shape[0], 0, opts.format, opts.type, pixels);
    }
    const wrap = (r) => (r ? gl.REPEAT : gl.CLAMP_TO_EDGE);
    gl.texParameteri(kind, gl.TEXTURE_WRAP_S, wrap(opts.repeat[0]));
    gl.texParameteri(kind, gl.TEXTURE_WRAP_T, wrap(opts.repeat[1]));
    gl.texParameteri(kind, gl.TEXTURE_WRAP_R, gl.CLAMP_TO_EDGE);
    gl.texParameteri(kind, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    if (opts.mip) {
      gl.generateMipmap(kind);
      gl.texParameteri(kind, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
    } else {
      gl.texParameteri(kind, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    }
    return t;
  }

  // The program a prim draws `name` with: its own features' (programs.py's program_key), or the
  // general one where the options say not to specialize.
  function progKey(p, name) { return state.opts.specialize ? p.meta.programs[name] : name; }
  function progOf(p, name) { return progs[progKey(p, name)]; }
  // Its vertex array over that program's attributes (made on first use: attribute locations are
  // the program's); culled: the shells' own index list (the kept clusters', rewritten per frame).
  function vaoOf(p, name, culled) {
    const key = progKey(p, name) + (culled ? "#culled" : "");
    if (p.vao[key]) return p.vao[key];
    const prog = progs[progKey(p, name)], vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    for (const [bkey, fmt, attr] of A.attributes[name]) {
      const loc = gl.getAttribLocation(prog.p, attr);
      if (loc < 0 || !p.buf[bkey]) continue;          // unused by this program
      gl.bindBuffer(gl.ARRAY_BUFFER, p.buf[bkey]);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, parseInt(fmt, 10), gl.FLOAT, false, 0, 0);
    }
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, culled ? p.buf.shell_index : p.buf[A.index_buffer[name]]);
    gl.bindVertexArray(null);
    p.vao[key] = vao;
    return vao;
  }

  // The clusters whose shells a frame may show: preview/clusters.py's visible_clusters, in
  // double precision over the same float32 numbers. facing: the shells do not bend.
  function cullClusters(p, cam, vp, reach, facing) {
    const c = p.cl, k = c.count, T = p.meta.transform, keep = new Uint8Array(k);
    const col = (j) => Math.hypot(T[0][j], T[1][j], T[2][j]);
    const cols = [col(0), col(1), col(2)], scale = Math.max(...cols), lo = Math.min(...cols);
    const det = T[0][0] * (T[1][1] * T[2][2] - T[1][2] * T[2][1]) - T[0][1] * (T[1][0] * T[2][2] - T[1][2] * T[2][0])
      + T[0][2] * (T[1][0] * T[2][1] - T[1][1] * T[2][0]);
    const similar = lo > 0 && scale / lo < 1 + 1e-6 && det > 0;
    const useFacing = facing && similar && Math.abs(reach) <= c.length * scale * (1 + 1e-9);
    const planes = [];
    for (const [row, sgn] of [[0, 1], [0, -1], [1, 1], [1, -1], [2, 1], [2, -1]]) {
      const q = [0, 1, 2, 3].map((j) => vp[12 + j] + sgn * vp[4 * row + j]);
      const ln = Math.hypot(q[0], q[1], q[2]);
      planes.push(ln > 1e-300 ? q.map((x) => x / ln) : [0, 0, 0, 0]);
    }
    for (let i = 0; i < k; i++) {
      const x = c.centre[3 * i], y = c.centre[3 * i + 1], z = c.centre[3 * i + 2];
      const rel = [0, 1, 2].map((a) => T[a][0] * x + T[a][1] * y + T[a][2] * z + T[a][3] - cam.eye[a]);
      const r = c.radius[i] * scale + Math.abs(reach);
      if (!Number.isFinite(r)) { keep[i] = 1; continue; }
      let inside = true;
      for (const pl of planes) if (pl[0] * rel[0] + pl[1] * rel[1] + pl[2] * rel[2] + pl[3] < -r) inside = false;
      let away = false;
      if (useFacing) {
        const ax = c.axis[3 * i], ay = c.axis[3 * i + 1], az = c.axis[3 * i + 2];
        const aw = unit([0, 1, 2].map((a) => T[a][0] * ax + T[a][1] * ay + T[a][2] * az));
        const d = norm(rel);
        const cosPhi = d > 1e-300 ? dot(rel, aw) / d : 1;
        const phi = Math.acos(Math.min(Math.max(cosPhi, -1), 1));
        const subtend = Math.asin(Math.min(Math.max(d > 1e-300 ? r / d : 1, 0), 1));
        away = d > r && phi + subtend + c.half_angle[i] <= 0.5 * Math.PI;
      }
      keep[i] = inside && !away ? 1 : 0;
    }
    return keep;
  }

  // Write the kept clusters' triangles, in their own order, to the front of the shell index list.
  function selectClusters(p, keep) {
    const tc = p.cl.tri_cluster, src = p.index, out = p.shellScratch;
    let k = 0;
    for (let t = 0; t < tc.length; t++) {
      if (keep[tc[t]]) { out[k] = src[3 * t]; out[k + 1] = src[3 * t + 1]; out[k + 2] = src[3 * t + 2]; k += 3; }
    }
    p.clustersDrawn = keep.reduce((s, x) => s + x, 0);
    return k;
  }

  // GL buffers of a record's named arrays, into buf (index lists as element arrays).
  function uploadBuffers(data, buffers, buf) {
    for (const [k, name] of Object.entries(buffers)) {
      const isIndex = k === "index" || k === "fin_index";
      const target = isIndex ? gl.ELEMENT_ARRAY_BUFFER : gl.ARRAY_BUFFER;
      const b = gl.createBuffer();
      gl.bindBuffer(target, b);
      gl.bufferData(target, array(data, name), gl.DYNAMIC_DRAW);
      buf[k] = b;
    }
  }
  // The arrays the fin cull reads (fin_centre, fin_normal, fin_half), or undefined.
  const finSelect = (data, sel) => sel ? Object.fromEntries(Object.entries(sel).map(([k, n]) => [k, array(data, n)])) : undefined;

  function buildPrim(data, m) {
    const p = { meta: m, buf: {}, tex: {}, vao: {}, motion: m.motion };
    uploadBuffers(data, m.buffers, p.buf);
    const rgba8 = { internal: gl.RGBA8, format: gl.RGBA, type: gl.UNSIGNED_BYTE, mip: true };
    const shp = (k) => A.blob[m.textures[k]].shape;
    p.tex.albedo = texture(gl.TEXTURE_2D, array(data, m.textures.albedo), shp("albedo"),
      { ...rgba8, internal: gl.SRGB8_ALPHA8, repeat: [false, false] });
    for (const k of ["shell_a", "shell_b"])
      p.tex[k] = texture(gl.TEXTURE_2D_ARRAY, array(data, m.textures[k]), shp(k), { ...rgba8, repeat: [true, true] });
    for (const k of ["fin_a", "fin_b"])
      p.tex[k] = texture(gl.TEXTURE_2D, array(data, m.textures[k]), shp(k), { ...rgba8, repeat: [true, false] });
    p.hasFins = !!(p.buf.fin_index && m.counts.fin_index);
    p.index = array(data, m.buffers.index);
    p.shellScratch = new Uint32Array(p.index.length);
    p.buf.shell_index = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, p.buf.shell_index);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, p.index, gl.DYNAMIC_DRAW);
    p.cl = { ...m.clusters, ...Object.fromEntries(["tri_cluster", "centre", "radius", "axis", "half_angle"]
      .map((k) => [k, array(data, m.clusters[k])])) };
    p.clustersDrawn = m.clusters.count;
    // the levels of detail: the same vertex buffers and textures, their own index lists and fins
    p.levels = (A.animation ? [] : m.levels).map((L) => {
      const q = { meta: { ...m, counts: L.counts }, buf: { ...p.buf }, tex: p.tex, vao: {}, error: L.error };
      uploadBuffers(data, L.buffers, q.buf);
      q.hasFins = !!L.counts.fin_index;
      q.sel = finSelect(data, L.fin_select);
      return q;
    });
    p.levelDrawn = 0;
    p.sel = finSelect(data, m.fin_select);
    return p;
  }

  // The fins a frame can show, as gl.py's silhouette_fins picks them (the same picture as drawing
  // all, less work): near the silhouette, with a margin for how far the view turns across a fin.
  // Writes their index list to the front of the fin index buffer; returns the index count.
  function selectFins(p, cam, reach, fadeOut) {
    const T = p.meta.transform, c = p.sel.fin_centre, n = p.sel.fin_normal, hl = p.sel.fin_half;
    const col = (j) => Math.hypot(T[0][j], T[1][j], T[2][j]);
    const scale = Math.max(col(0), col(1), col(2)), e = hl.length, idx = new Uint32Array(6 * e);
    let k = 0;
    for (let i = 0; i < e; i++) {
      const x = c[3 * i], y = c[3 * i + 1], z = c[3 * i + 2], a = n[3 * i], b = n[3 * i + 1], g = n[3 * i + 2];
      const vx = cam.eye[0] - (T[0][0] * x + T[0][1] * y + T[0][2] * z + T[0][3]);
      const vy = cam.eye[1] - (T[1][0] * x + T[1][1] * y + T[1][2] * z + T[1][3]);
      const vz = cam.eye[2] - (T[2][0] * x + T[2][1] * y + T[2][2] * z + T[2][3]);
      const nx = T[0][0] * a + T[0][1] * b + T[0][2] * g, ny = T[1][0] * a + T[1][1] * b + T[1][2] * g,
            nz = T[2][0] * a + T[2][1] * b + T[2][2] * g;
      const d = Math.hypot(vx, vy, vz), ln = Math.max(Math.hypot(nx, ny, nz), 1e-300);
      const s = Math.abs(nx * vx + ny * vy + nz * vz) / ln / Math.max(d, 1e-300);
      if (s < fadeOut + 0.02 + (hl[i] * scale + reach) / Math.max(d, 1e-300) || !(d > 1e-12)) {
        const q = 4 * i;
        idx[k] = q; idx[k + 1] = q + 1; idx[k + 2] = q + 2; idx[k + 3] = q; idx[k + 4] = q + 2; idx[k + 5] = q + 3;
        k += 6;
      }
    }
    gl.bindVertexArray(vaoOf(p, "fin"));
    gl.bufferSubData(gl.ELEMENT_ARRAY_BUFFER, 0, idx.subarray(0, k));
    gl.bindVertexArray(null);
    p.finsDrawn = k / 6;
    return k;
  }

  function bind(prog, p, ...keys) {
    for (const k of keys) {
      const [name, unit] = A.samplers[k];
      gl.activeTexture(gl.TEXTURE0 + unit);
      gl.bindTexture(k.startsWith("shell") ? gl.TEXTURE_2D_ARRAY : gl.TEXTURE_2D, p.tex[k]);
      setUniforms(prog, { [name]: unit });
    }
  }

  function makeFrame(w, h) {
    if (frame && frame.w === w && frame.h === h) return frame;
    if (frame) { gl.deleteTexture(frame.color); gl.deleteRenderbuffer(frame.depth); gl.deleteFramebuffer(frame.fbo); }
    const color = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, color);
    // half-float where the browser can render to it; else 8-bit sRGB (blending stays linear)
    gl.texStorage2D(gl.TEXTURE_2D, 1, floatFrame ? gl.RGBA16F : gl.SRGB8_ALPHA8, w, h);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    const depth = gl.createRenderbuffer();
    gl.bindRenderbuffer(gl.RENDERBUFFER, depth);
    gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, w, h);
    const fbo = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, color, 0);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
    frame = { w, h, color, depth, fbo };
    return frame;
  }

  // -- what one frame draws: the passes of ModernGLRenderDelegate.render ------------------------
  const state = {
    camera: { ...A.camera }, opts: { ...A.options, shells: null, fur_length: null },
    lengthScale: 1, time: A.time, playing: false, frameIndex: -1, dirty: true,
  };
  viewer.state = state;

  function lights(cam) {
    const [r, u, f] = basis(cam), L = A.lighting;
    const world = (d) => unit(add(add(mul(r, d[0]), mul(u, d[1])), mul(f, -d[2])));
    return { u_key_dir: world(L.key_dir), u_key_color: L.key_color, u_fill_dir: world(L.fill_dir),
             u_fill_color: L.fill_color, u_ambient: L.ambient };
  }
  function modelMatrix(p, eye) {           // camera-relative, column-major (float64 here, like gl.py)
    const t = p.meta.transform.map((row) => row.slice());
    for (let i = 0; i < 3; i++) t[i][3] -= eye[i];
    return transpose(t.flat());
  }
  function furLength(p, opts) { return opts.fur_length !== null ? opts.fur_length : p.meta.fur.length * state.lengthScale; }
  // gl.py's centre_pixel_size: the world size of a pixel at the prim's centre (where LOD measures).
  function centrePixelSize(p, cam, size) {
    const T = p.meta.transform, c = p.meta.centre;
    const centre = [0, 1, 2].map((i) => T[i][0] * c[0] + T[i][1] * c[1] + T[i][2] * c[2] + T[i][3]);
    return pixelSize(cam, Math.max(norm(sub(centre, cam.eye)), 1e-9), size[1]);
  }
  function projectedFurPixels(p, cam, size, opts) {
    const px = Math.abs(furLength(p, opts)) / centrePixelSize(p, cam, size);
    return Number.isFinite(px) ? px : 0;
  }
  function shellsFor(p, cam, size, opts) {
    const full = Math.min(p.meta.fur.shell_count, p.meta.layers);
    const clip = (x, lo, hi) => Math.min(Math.max(x, lo), hi);
    if (opts.shells !== null) return clip(opts.shells, 1, full);
    if (!opts.lod) return full;
    const n = clip(Math.ceil(projectedFurPixels(p, cam, size, opts) / Math.max(opts.lod_pixels_per_shell, 1e-6)),
                   Math.min(Math.max(opts.lod_min_shells, 1), full), full);
    return opts.lod_even ? evenShells(n, p.meta.layers, full) : n;
  }
  // gl.py's even_shells: the fewest shells from `want` up to `full` that divide the layers.
  function evenShells(want, layers, full) {
    for (let n = Math.max(want, 1); n <= full; n++) if (layers % n === 0) return n;
    return full;
  }
  // The level of detail drawn (gl.py's level_for): with LOD, the coarsest whose error, projected
  // at the prim's centre, is under lod_error_pixels; 0 is the mesh's own faces.
  function levelFor(p, cam, size, opts) {
    if (!opts.lod || !p.levels.length) return 0;
    const T = p.meta.transform;
    const scale = Math.max(...[0, 1, 2].map((j) => Math.hypot(T[0][j], T[1][j], T[2][j])));
    const px = centrePixelSize(p, cam, size);
    let best = 0;
    p.levels.forEach((q, k) => { if (Number.isFinite(px) && px > 0 && q.error * scale / px <= opts.lod_error_pixels) best = k + 1; });
    return best;
  }
  // gl.py's skin_look: the skin, or (fur under a pixel with LOD) the fur's mean look.
  function skinLook(p, opts, sub) {
    const c = p.meta.fur.coverage;
    return sub ? { u_skin_darken: opts.skin_darken, u_fur_look: c, u_skin_lift: c * Math.abs(furLength(p, opts)),
                   u_spec_exp: p.meta.fur.specular_exponent }
               : { u_skin_darken: opts.skin_darken, u_fur_look: 0, u_skin_lift: 0, u_spec_exp: p.meta.fur.specular_exponent };
  }
  function slabRatio(p, n, opts) {
    const length = furLength(p, opts), r = p.meta.fur.hair_radius;
    if (!(r > 0 && Number.isFinite(length) && length > 0)) return 0;
    return Math.min(2 * length / Math.max(n, 1) / (Math.PI * r), 1e4);
  }

  // The uniforms of one frame, per program and prim (public: the tests compare them with gl.py's).
  function uniforms(size) {
    const cam = state.camera, opts = state.opts;
    const common = { u_view_proj: transpose(viewProj(cam, size[0] / size[1])), u_eye: [0, 0, 0], ...lights(cam) };
    return prims.map((p) => {
      const fur = { ...common, ...p.motion, u_time: state.time, u_albedo_value: p.meta.albedo_value,
                    u_model: modelMatrix(p, cam.eye), u_fur_length: furLength(p, opts),
                    u_density: p.meta.fur.density, u_spec_exp: p.meta.fur.specular_exponent,
                    u_src_range: p.meta.src_range };
      const n = shellsFor(p, cam, size, opts);
      const sub = !!(opts.lod && opts.fur && projectedFurPixels(p, cam, size, opts) < opts.lod_subpixel);
      return {
        skin: { ...common, u_model: fur.u_model, u_albedo_value: p.meta.albedo_value, ...skinLook(p, opts, sub) },
        subpixel: sub,
        shell: { ...fur, u_shells: n, u_layers: p.meta.layers, u_tiling: p.meta.fur.tiling,
                 u_slab: opts.oblique ? slabRatio(p, n, opts) : 0 },
        fin: { ...fur, u_fade: opts.fin_fade },
        level: levelFor(p, cam, size, opts),
        fins_drawn: opts.fins && p.hasFins && !(opts.lod && projectedFurPixels(p, cam, size, opts) < opts.lod_fin_pixels),
      };
    });
  }
  viewer.uniforms = () => uniforms([canvas.width, canvas.height]);
  viewer.finsDrawn = () => prims.map((p) => p.finsDrawn);      // per prim, in the last frame
  viewer.clustersDrawn = () => prims.map((p) => p.clustersDrawn);
  viewer.levelsDrawn = () => prims.map((p) => p.levelDrawn);

  function draw() {
    const w = canvas.width, h = canvas.height;
    const f = makeFrame(w, h);
    gl.bindFramebuffer(gl.FRAMEBUFFER, f.fbo);
    gl.viewport(0, 0, w, h);
    gl.clearColor(0, 0, 0, 0);
    gl.depthMask(true);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    const U = uniforms([w, h]);
    skinPass(U);
    if (state.opts.fur) {      // the order and depth writes of gl.py's render: fins hide nothing, shells do
      gl.enable(gl.BLEND); gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);   // premultiplied
      gl.depthMask(false);
      finPass(U);
      gl.depthMask(true);
      shellPass(U);
      gl.disable(gl.BLEND);
    }
    gl.bindVertexArray(null);
    displayPass(f);
    viewer.framesDrawn++;
  }

  // The opaque bald skin, depth written: the fur is tested against it.
  function skinPass(U) {
    gl.enable(gl.DEPTH_TEST); gl.enable(gl.CULL_FACE); gl.disable(gl.BLEND);
    prims.forEach((p, i) => {
      const prog = progOf(p, "skin");
      gl.useProgram(prog.p);
      setUniforms(prog, U[i].skin);
      bind(prog, p, "albedo");
      gl.bindVertexArray(vaoOf(p, "skin"));
      gl.drawElements(gl.TRIANGLES, p.meta.counts.index, gl.UNSIGNED_INT, 0);
    });
  }

  // All shells of each mesh in one instanced draw (gl_InstanceID = layer), back faces culled.
  function shellPass(U) {
    gl.enable(gl.CULL_FACE);
    prims.forEach((p, i) => {
      const prog = progOf(p, "shell");
      gl.useProgram(prog.p);
      setUniforms(prog, U[i].shell);
      bind(prog, p, "albedo", "shell_a", "shell_b");
      const opts = state.opts;
      if (U[i].subpixel) { p.levelDrawn = 0; p.clustersDrawn = 0; return; }    // the skin carries the fur's look
      const level = p.levelDrawn = U[i].level;
      if (level) {                 // a coarser level: its own faces, all of them
        const q = p.levels[level - 1];
        p.clustersDrawn = 0;
        gl.bindVertexArray(vaoOf(q, "shell"));
        gl.drawElementsInstanced(gl.TRIANGLES, q.meta.counts.index, gl.UNSIGNED_INT, 0, U[i].shell.u_shells);
        return;
      }
      // the cull reads the first frame's points: animated assets draw every cluster
      if (opts.cull && !A.animation) {
        const keep = cullClusters(p, state.camera, viewProj(state.camera, canvas.width / canvas.height),
                                  Math.abs(furLength(p, opts)), !p.meta.features.includes("FUR_BEND"));
        const count = selectClusters(p, keep);
        if (!count) return;
        gl.bindVertexArray(vaoOf(p, "shell", true));
        gl.bufferSubData(gl.ELEMENT_ARRAY_BUFFER, 0, p.shellScratch.subarray(0, count));
        gl.drawElementsInstanced(gl.TRIANGLES, count, gl.UNSIGNED_INT, 0, U[i].shell.u_shells);
        return;
      }
      p.clustersDrawn = p.cl.count;
      gl.bindVertexArray(vaoOf(p, "shell"));
      gl.drawElementsInstanced(gl.TRIANGLES, p.meta.counts.index, gl.UNSIGNED_INT, 0, U[i].shell.u_shells);
    });
  }

  // The fins near the silhouette, both sides (all of them where the points move: the cull reads
  // the first frame's edges).
  function finPass(U) {
    gl.disable(gl.CULL_FACE);
    const opts = state.opts;
    prims.forEach((p, i) => {
      const q = U[i].level ? p.levels[U[i].level - 1] : p;       // the level's own fins
      if (!U[i].fins_drawn || !q.hasFins || U[i].subpixel) { p.finsDrawn = 0; return; }
      const count = opts.fin_cull && q.sel && !A.animation
        ? selectFins(q, state.camera, Math.abs(furLength(p, opts)), opts.fin_fade[1]) : q.meta.counts.fin_index;
      p.finsDrawn = count / 6;
      if (!count) return;
      const prog = progOf(p, "fin");
      gl.useProgram(prog.p);
      setUniforms(prog, U[i].fin);
      bind(prog, p, "albedo", "fin_a", "fin_b");
      gl.bindVertexArray(vaoOf(q, "fin"));
      gl.drawElements(gl.TRIANGLES, count, gl.UNSIGNED_INT, 0);
    });
  }

  // The frame over the background, through OCIO's display view (the LUT), onto the canvas.
  function displayPass(f) {
    gl.disable(gl.DEPTH_TEST); gl.disable(gl.CULL_FACE);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.viewport(0, 0, f.w, f.h);
    gl.useProgram(progs.display.p);
    gl.activeTexture(gl.TEXTURE0); gl.bindTexture(gl.TEXTURE_2D, f.color);
    gl.activeTexture(gl.TEXTURE1); gl.bindTexture(gl.TEXTURE_3D, lutTex);
    setUniforms(progs.display, { u_frame: 0, u_lut: 1, u_background: A.background, u_shaper: A.lut.log2,
                                 u_lut_size: A.lut.size });
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }

  // Time: wind gusts follow u_time; animated time samples switch the buffers that move.
  function setFrame(seconds) {
    const an = A.animation;
    if (!an) return;
    const tc = an.start + ((seconds * an.tps - an.start) % (an.end - an.start) + (an.end - an.start)) % (an.end - an.start);
    let k = 0;
    for (let i = 0; i < an.frames.length; i++) if (Math.abs(an.frames[i].time_code - tc) < Math.abs(an.frames[k].time_code - tc)) k = i;
    if (k === state.frameIndex) return;
    state.frameIndex = k;
    an.frames[k].prims.forEach((fp, j) => {
      for (const [key, name] of Object.entries(fp.buffers)) {
        gl.bindBuffer(gl.ARRAY_BUFFER, prims[j].buf[key]);
        gl.bufferSubData(gl.ARRAY_BUFFER, 0, array(blob, name));
      }
      prims[j].motion = fp.motion;
    });
  }

  function resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * dpr)), h = Math.max(1, Math.round(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; state.dirty = true; }
  }

  // Reads the displayed frame back: (H, W) RGBA, rows top first, as base64 (tests, screenshots).
  viewer.capture = () => {
    const w = canvas.width, h = canvas.height, px = new Uint8Array(w * h * 4);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    const rows = new Uint8Array(px.length);
    for (let y = 0; y < h; y++) rows.set(px.subarray((h - 1 - y) * w * 4, (h - y) * w * 4), y * w * 4);
    let s = "";
    for (let i = 0; i < rows.length; i += 0x8000) s += String.fromCharCode.apply(null, rows.subarray(i, i + 0x8000));
    return { width: w, height: h, rgba: btoa(s) };
  };
  // Draws n frames and waits for each (a 1-pixel read): ms per frame, for the bench.
  viewer.benchmark = (n) => {
    const px = new Uint8Array(4), times = [];
    for (let i = 0; i < n; i++) {
      const t0 = performance.now();
      draw();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      times.push(performance.now() - t0);
    }
    times.sort((a, b) => a - b);
    return { median_ms: times[Math.floor(times.length / 2)], min_ms: times[0], frames: n,
             renderer: viewer.renderer, size: [canvas.width, canvas.height] };
  };
  // Changes what is drawn (the page's controls use it; tests too): the switches of RenderOptions
  // (fur, fins, lod, lod_even, oblique, specialize, cull), shells, fur_length, camera, time.
  viewer.set = (o) => {
    for (const k of ["fur", "fins", "lod", "lod_even", "oblique", "specialize", "cull"]) if (k in o) state.opts[k] = !!o[k];
    if ("shells" in o) state.opts.shells = o.shells;
    if ("fur_length" in o) state.opts.fur_length = o.fur_length;
    if ("camera" in o) state.camera = { ...state.camera, ...o.camera };
    if ("time" in o) { state.time = o.time; setFrame(o.time); }      // seconds
    state.dirty = true;
  };

  function controls() {
    const p0 = prims[0].meta, maxLayers = Math.max(...prims.map((p) => Math.min(p.meta.fur.shell_count, p.meta.layers)));
    const length = $("length"), shells = $("shells");
    shells.max = maxLayers; shells.value = maxLayers;
    const show = () => {
      $("length_v").textContent = (p0.fur.length * state.lengthScale).toPrecision(3);
      const n = state.opts.shells === null ? (state.opts.lod ? "LOD" : "all") : state.opts.shells;
      $("shells_v").textContent = n;
    };
    length.oninput = () => { state.lengthScale = parseFloat(length.value); state.dirty = true; show(); };
    shells.oninput = () => { state.opts.shells = parseInt(shells.value, 10); state.dirty = true; show(); };
    $("fins").onchange = (e) => { state.opts.fins = e.target.checked; state.dirty = true; };
    $("lod").onchange = (e) => { state.opts.lod = e.target.checked; if (e.target.checked) state.opts.shells = null; state.dirty = true; show(); };
    $("play").onchange = (e) => { state.playing = e.target.checked; last = performance.now(); };
    $("reset").onclick = () => { state.camera = { ...A.camera }; state.dirty = true; };
    $("toggle").onclick = () => $("panel").classList.toggle("hidden");
    if (window.innerWidth < 640) $("panel").classList.add("hidden");    // a small window: the view first
    show();
    let drag = null;
    canvas.addEventListener("contextmenu", (e) => e.preventDefault());
    canvas.addEventListener("pointerdown", (e) => { drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 }; canvas.setPointerCapture(e.pointerId); });
    canvas.addEventListener("pointerup", () => { drag = null; });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      state.camera = drag.pan ? pan(state.camera, dx, dy, canvas.clientHeight) : dragCamera(state.camera, dx, dy);
      state.dirty = true;
    });
    canvas.addEventListener("wheel", (e) => { e.preventDefault(); state.camera = zoomCamera(state.camera, -e.deltaY / C.page_pixels_per_notch); state.dirty = true; }, { passive: false });
    window.addEventListener("keydown", (e) => {
      const key = e.key.toLowerCase();
      if (key === "f") $("fins").click();
      else if (key === "l") $("lod").click();
      else if (key === " ") { e.preventDefault(); $("play").click(); }
      else if (key === "r") $("reset").click();
      else if (key === "h") $("toggle").click();
      else if (e.key === "ArrowUp" || e.key === "ArrowDown") {       // fur length, like furpipe view
        e.preventDefault();
        length.value = String(parseFloat(length.value) * Math.pow(C.length_step, e.key === "ArrowUp" ? 1 : -1));
        length.oninput();
      } else if (e.key === "+" || e.key === "=" || e.key === "-") {  // shells
        shells.value = String(parseInt(shells.value, 10) + (e.key === "-" ? -1 : 1));
        shells.oninput();
      }
    });
    window.addEventListener("resize", () => { state.dirty = true; });
  }

  let last = performance.now(), shown = 0;
  function loop() {
    const tick = (now) => {
      if (state.playing) {
        state.time += (now - last) / 1000;
        setFrame(state.time);
        state.dirty = true;
      }
      last = now;
      resize();
      if (state.dirty) {
        state.dirty = false;
        const t0 = performance.now();
        draw();
        if (now - shown > 500) {
          shown = now;
          $("status").textContent = `${canvas.width}x${canvas.height}, ${(performance.now() - t0).toFixed(1)} ms to submit`;
        }
      }
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  async function start() {
    if (!A || !window.FURPIPE_DATA) throw new Error("asset.js is missing or incomplete: write the viewer again with furpipe view ASSET --web DIR");
    gl = canvas.getContext("webgl2", { antialias: false, alpha: false, depth: false, preserveDrawingBuffer: true });
    if (!gl) throw new Error("this browser has no WebGL2");
    const dbg = gl.getExtension("WEBGL_debug_renderer_info");
    viewer.renderer = dbg ? gl.getParameter(dbg.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
    // ?frame=srgb8 draws into the 8-bit fallback even where half-float works (to check that path)
    floatFrame = new URLSearchParams(location.search).get("frame") !== "srgb8" && !!gl.getExtension("EXT_color_buffer_float");
    viewer.frameFormat = floatFrame ? "RGBA16F" : "SRGB8_ALPHA8";
    canvas.addEventListener("webglcontextlost", (e) => { e.preventDefault(); fail("the browser lost the WebGL context: reload the page"); });
    blob = await inflate(window.FURPIPE_DATA);
    for (const [name, src] of Object.entries(A.programs)) progs[name] = compile(name, src);
    prims = A.prims.map((m) => buildPrim(blob, m));
    lutTex = texture(gl.TEXTURE_3D, array(blob, A.lut.data), A.blob[A.lut.data].shape,
      { internal: gl.RGB16F, format: gl.RGB, type: gl.HALF_FLOAT, mip: false, repeat: [false, false] });
    controls();
    resize();
    draw();
    const err = gl.getError();
    if (err !== gl.NO_ERROR) throw new Error("WebGL error " + err);
    viewer.ready = true;
    loop();
  }
  start().catch((e) => { fail(e.message || e); console.error("furpipe viewer:", e); });
})();
