// hollowface viewer: walk past a relief in the browser (WebGL 2, no library, no network).
//
// The page holds the scene as JSON in <script id="scene"> and its pictures as <img> elements (PNG data
// URIs): the decimated relief (vertices as (column, row, quantised height) u16 triples, triangles as u32,
// both little-endian and base64), its albedo and normal maps and the heat maps of w and λ. The camera
// orbits the relief's centre at the viewing distance, as hollowface's software renderer does (yaw about
// the vertical axis, pitch from the eye height), with a pinhole of the given vertical field of view; the
// light is Lambert's with the renderer's ambient share, fixed in the room, moving with the viewer, or
// from below. The URL fragment sets the view (#yaw=10&pitch=0&dist=1.2&light=room&colour=albedo&ui=0),
// and <div id="status"> says "ready" once the first frame is drawn, or the error.
"use strict";

(function () {
  const status = document.getElementById("status");
  const fail = (message) => {
    status.textContent = "error: " + message;
    status.className = "error";
  };
  window.addEventListener("error", (e) => fail(e.message));

  function main() {
    const scene = JSON.parse(document.getElementById("scene").textContent);
    const view = readFragment(scene);
    const canvas = document.getElementById("view");
    const gl = canvas.getContext("webgl2", { antialias: true, preserveDrawingBuffer: true });
    if (!gl) {
      throw new Error("this browser has no WebGL 2");
    }
    const mesh = makeMesh(gl, scene);
    const program = makeProgram(gl);
    const textures = {};
    for (const name of ["albedo", "normal", "w", "lambda"]) {
      textures[name] = makeTexture(gl, document.getElementById("tex-" + name));
    }
    const draw = () => {
      resize(canvas, gl);
      render(gl, program, mesh, textures, scene, view);
      document.getElementById("readout").textContent = readout(scene, view);
    };
    setupControls(scene, view, canvas, draw);
    window.addEventListener("resize", draw);
    window.addEventListener("hashchange", () => {
      Object.assign(view, readFragment(scene));
      syncControls(view);
      draw();
    });
    draw();
    const error = gl.getError();
    if (error !== gl.NO_ERROR) {
      throw new Error("WebGL error " + error);
    }
    status.textContent = "ready";
    status.className = "ready";
  }

  // The view: yaw and pitch in degrees, distance in metres, light and colouring, panel shown or not.
  function readFragment(scene) {
    const guide = scene.guide;
    const view = {
      yaw: 0,
      pitch: 0,
      dist: guide.recommended_m,
      light: "room",
      colour: "albedo",
      ui: true,
    };
    for (const part of window.location.hash.replace(/^#/, "").split("&")) {
      const [key, value] = part.split("=");
      if (value === undefined) continue;
      if (key === "yaw" || key === "pitch" || key === "dist") {
        const v = parseFloat(value);
        if (Number.isFinite(v)) view[key] = v;
      } else if (key === "light" && ["room", "viewer", "below"].includes(value)) {
        view.light = value;
      } else if (key === "colour" && ["albedo", "w", "lambda"].includes(value)) {
        view.colour = value;
      } else if (key === "ui") {
        view.ui = value !== "0";
      }
    }
    view.yaw = clamp(view.yaw, -80, 80);
    view.pitch = clamp(view.pitch, -80, 80);
    view.dist = clamp(view.dist, 0.05, 50);
    document.body.classList.toggle("bare", !view.ui);
    return view;
  }

  function clamp(v, lo, hi) {
    return Math.min(hi, Math.max(lo, v));
  }

  function decode(base64) {
    const text = atob(base64);
    const bytes = new Uint8Array(text.length);
    for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
    return bytes.buffer;
  }

  // Vertices in millimetres, centred on the scene's target; texture coordinates of the cell centres.
  function makeMesh(gl, scene) {
    const m = scene.mesh;
    const q = new Uint16Array(decode(m.vertices));
    const indices = new Uint32Array(decode(m.triangles));
    const n = q.length / 3;
    const position = new Float32Array(3 * n);
    const uv = new Float32Array(2 * n);
    const s = m.cell_mm;
    const dz = (m.z_max_mm - m.z_min_mm) / 65535;
    for (let k = 0; k < n; k++) {
      const c = q[3 * k], r = q[3 * k + 1], z = q[3 * k + 2];
      position[3 * k] = m.origin_mm[0] + (c + 0.5) * s - scene.target_mm[0];
      position[3 * k + 1] = m.origin_mm[1] - (r + 0.5) * s - scene.target_mm[1];
      position[3 * k + 2] = m.z_min_mm + z * dz - scene.target_mm[2];
      uv[2 * k] = (c + 0.5) / m.width;
      uv[2 * k + 1] = (r + 0.5) / m.height;
    }
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    const buffer = (target, data) => {
      const b = gl.createBuffer();
      gl.bindBuffer(target, b);
      gl.bufferData(target, data, gl.STATIC_DRAW);
    };
    buffer(gl.ARRAY_BUFFER, position);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 0, 0);
    buffer(gl.ARRAY_BUFFER, uv);
    gl.enableVertexAttribArray(1);
    gl.vertexAttribPointer(1, 2, gl.FLOAT, false, 0, 0);
    buffer(gl.ELEMENT_ARRAY_BUFFER, indices);
    gl.bindVertexArray(null);
    return { vao, count: indices.length };
  }

  const VERTEX = `#version 300 es
layout(location = 0) in vec3 position;
layout(location = 1) in vec2 uv;
uniform mat4 viewProjection;
out vec3 world;
out vec2 texel;
void main() {
  world = position;
  texel = uv;
  gl_Position = viewProjection * vec4(position, 1.0);
}`;

  // Lambert, two-sided, as the software renderer: shade = albedo (ambient + (1 - ambient) max(0, n.l)),
  // the normal turned towards the eye.
  const FRAGMENT = `#version 300 es
precision highp float;
in vec3 world;
in vec2 texel;
uniform sampler2D albedoMap;
uniform sampler2D normalMap;
uniform vec3 light;
uniform vec3 eye;
uniform float ambient;
out vec4 colour;
void main() {
  vec3 n = texture(normalMap, texel).rgb * 2.0 - 1.0;
  n = normalize(n);
  if (dot(n, eye - world) < 0.0) n = -n;
  float lambert = max(dot(n, light), 0.0);
  vec3 albedo = texture(albedoMap, texel).rgb;
  colour = vec4(albedo * (ambient + (1.0 - ambient) * lambert), 1.0);
}`;

  function makeProgram(gl) {
    const shader = (type, source) => {
      const s = gl.createShader(type);
      gl.shaderSource(s, source);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) {
        throw new Error("shader: " + gl.getShaderInfoLog(s));
      }
      return s;
    };
    const p = gl.createProgram();
    gl.attachShader(p, shader(gl.VERTEX_SHADER, VERTEX));
    gl.attachShader(p, shader(gl.FRAGMENT_SHADER, FRAGMENT));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) {
      throw new Error("program: " + gl.getProgramInfoLog(p));
    }
    const at = (name) => gl.getUniformLocation(p, name);
    return {
      p,
      viewProjection: at("viewProjection"),
      albedoMap: at("albedoMap"),
      normalMap: at("normalMap"),
      light: at("light"),
      eye: at("eye"),
      ambient: at("ambient"),
    };
  }

  function makeTexture(gl, image) {
    if (!image || !image.complete || image.naturalWidth === 0) {
      throw new Error("a texture of the page did not load");
    }
    const t = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, t);
    gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
    gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGB8, gl.RGB, gl.UNSIGNED_BYTE, image);
    gl.generateMipmap(gl.TEXTURE_2D);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    return t;
  }

  function resize(canvas, gl) {
    const ratio = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * ratio));
    const h = Math.max(1, Math.round(canvas.clientHeight * ratio));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
    }
    gl.viewport(0, 0, w, h);
  }

  // 3-vectors and column-major 4x4 matrices.
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const unit = (a) => {
    const l = Math.hypot(a[0], a[1], a[2]) || 1;
    return [a[0] / l, a[1] / l, a[2] / l];
  };

  // The camera's axes (right, up, towards the viewer) in world axes: R_y(yaw) R_x(-pitch), as
  // hollowface's Camera::frame.
  function frame(yaw, pitch) {
    const y = (yaw * Math.PI) / 180, p = (-pitch * Math.PI) / 180;
    const cy = Math.cos(y), sy = Math.sin(y), cp = Math.cos(p), sp = Math.sin(p);
    // Columns of R_y · R_x.
    const right = [cy, 0, -sy];
    const up = [sy * sp, cp, cy * sp];
    const back = [sy * cp, -sp, cy * cp];
    return { right, up, back };
  }

  function multiply(a, b) {
    const out = new Float32Array(16);
    for (let c = 0; c < 4; c++) {
      for (let r = 0; r < 4; r++) {
        let s = 0;
        for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
        out[c * 4 + r] = s;
      }
    }
    return out;
  }

  function render(gl, program, mesh, textures, scene, view) {
    const f = frame(view.yaw, view.pitch);
    const dist = view.dist * 1000; // mm
    const eye = f.back.map((v) => v * dist);
    const viewMatrix = new Float32Array([
      f.right[0], f.up[0], f.back[0], 0,
      f.right[1], f.up[1], f.back[1], 0,
      f.right[2], f.up[2], f.back[2], 0,
      -dot(f.right, eye), -dot(f.up, eye), -dot(f.back, eye), 1,
    ]);
    const aspect = gl.drawingBufferWidth / gl.drawingBufferHeight;
    const t = 1 / Math.tan((scene.fov_degrees * Math.PI) / 360);
    const near = Math.max(dist - 2 * scene.radius_mm, dist * 1e-3), far = dist + 2 * scene.radius_mm;
    const projection = new Float32Array([
      t / aspect, 0, 0, 0,
      0, t, 0, 0,
      0, 0, (far + near) / (near - far), -1,
      0, 0, (2 * far * near) / (near - far), 0,
    ]);
    let l = scene.light.direction;
    if (view.light === "viewer") {
      l = [0, 1, 2].map((i) => f.right[i] * l[0] + f.up[i] * l[1] + f.back[i] * l[2]);
    } else if (view.light === "below") {
      l = [l[0], -l[1], l[2]];
    }
    const bg = scene.background;
    gl.clearColor(bg[0], bg[1], bg[2], 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.useProgram(program.p);
    gl.uniformMatrix4fv(program.viewProjection, false, multiply(projection, viewMatrix));
    gl.uniform3fv(program.light, unit(l));
    gl.uniform3fv(program.eye, eye);
    gl.uniform1f(program.ambient, scene.light.ambient);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, textures[view.colour]);
    gl.uniform1i(program.albedoMap, 0);
    gl.activeTexture(gl.TEXTURE1);
    gl.bindTexture(gl.TEXTURE_2D, textures.normal);
    gl.uniform1i(program.normalMap, 1);
    gl.bindVertexArray(mesh.vao);
    gl.drawElements(gl.TRIANGLES, mesh.count, gl.UNSIGNED_INT, 0);
    gl.bindVertexArray(null);
  }

  // Where the viewer stands: sideways offset and eye height against the piece's centre, in metres.
  function readout(scene, view) {
    const y = (view.yaw * Math.PI) / 180, p = (view.pitch * Math.PI) / 180;
    const across = view.dist * Math.cos(p) * Math.sin(y);
    const up = view.dist * Math.sin(p);
    const g = scene.guide;
    const inside =
      view.dist >= g.nearest_m && view.dist <= g.farthest_m &&
      Math.abs(view.yaw) <= g.yaw_range_degrees && Math.abs(view.pitch) <= g.pitch_range_degrees;
    return (
      `${view.dist.toFixed(2)} m away, ${across >= 0 ? "right" : "left"} ${Math.abs(across).toFixed(2)} m, ` +
      `eye ${up >= 0 ? "above" : "below"} centre ${Math.abs(up).toFixed(2)} m` +
      (inside ? "" : "  (outside the guide's range)")
    );
  }

  function setupControls(scene, view, canvas, draw) {
    const g = scene.guide;
    const distance = document.getElementById("distance");
    distance.min = String(Math.max(0.05, g.nearest_m / 2));
    distance.max = String(Math.max(g.farthest_m * 1.5, g.nearest_m * 2));
    distance.step = "0.01";
    distance.addEventListener("input", () => {
      view.dist = parseFloat(distance.value);
      draw();
    });
    const height = document.getElementById("height");
    height.addEventListener("input", () => {
      view.pitch = parseFloat(height.value);
      draw();
    });
    for (const name of ["light", "colour"]) {
      for (const input of document.querySelectorAll(`input[name=${name}]`)) {
        input.addEventListener("change", () => {
          view[name] = input.value;
          draw();
        });
      }
    }
    // Moving the pointer across the picture walks past the relief; dragging up or down changes the eye
    // height.
    let drag = null;
    canvas.addEventListener("pointermove", (e) => {
      const rect = canvas.getBoundingClientRect();
      const x = (e.clientX - rect.left) / rect.width - 0.5;
      view.yaw = clamp(2 * x * scene.walk_degrees, -80, 80);
      if (drag !== null) {
        view.pitch = clamp(drag.pitch - ((e.clientY - drag.y) / rect.height) * 60, -60, 60);
      }
      syncControls(view);
      draw();
    });
    canvas.addEventListener("pointerdown", (e) => {
      drag = { y: e.clientY, pitch: view.pitch };
      canvas.setPointerCapture(e.pointerId);
    });
    canvas.addEventListener("pointerup", () => {
      drag = null;
    });
    syncControls(view);
  }

  function syncControls(view) {
    document.getElementById("distance").value = String(view.dist);
    document.getElementById("height").value = String(view.pitch);
    for (const name of ["light", "colour"]) {
      for (const input of document.querySelectorAll(`input[name=${name}]`)) {
        input.checked = input.value === view[name];
      }
    }
  }
  // Last, once every function and constant above is defined.
  try {
    main();
  } catch (e) {
    fail(e.message);
  }
})();
