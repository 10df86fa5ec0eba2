// WebGL2 skinning renderer: palette (3x4 per joint) in an RGBA32F texture, up to two
// JOINTS/WEIGHTS sets (8 influences) and four morph targets per vertex, simple lighting, a
// camera that frames every entity on a uniform background.

export const kBackground = [43, 47, 56];
const kMaxSets = 2;
const kMaxMorphs = 4;

const kVertex = `#version 300 es
precision highp float;
precision highp int;
layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in uvec4 aJoints0;
layout(location = 3) in vec4 aWeights0;
layout(location = 4) in uvec4 aJoints1;
layout(location = 5) in vec4 aWeights1;
layout(location = 6) in vec3 aMorph0;
layout(location = 7) in vec3 aMorph1;
layout(location = 8) in vec3 aMorph2;
layout(location = 9) in vec3 aMorph3;
uniform highp sampler2D uPalette;
uniform vec4 uMorphWeights;
uniform mat4 uModel;
uniform mat4 uViewProj;
uniform int uSkinned;
out vec3 vNormal;
mat4 Joint(uint j) {
  int row = int(j);
  return transpose(mat4(texelFetch(uPalette, ivec2(0, row), 0), texelFetch(uPalette, ivec2(1, row), 0),
                        texelFetch(uPalette, ivec2(2, row), 0), vec4(0.0, 0.0, 0.0, 1.0)));
}
void main() {
  vec3 p = aPos + uMorphWeights.x * aMorph0 + uMorphWeights.y * aMorph1 +
           uMorphWeights.z * aMorph2 + uMorphWeights.w * aMorph3;
  mat4 skin = mat4(1.0);
  if (uSkinned == 1) {
    skin = aWeights0.x * Joint(aJoints0.x) + aWeights0.y * Joint(aJoints0.y) +
           aWeights0.z * Joint(aJoints0.z) + aWeights0.w * Joint(aJoints0.w) +
           aWeights1.x * Joint(aJoints1.x) + aWeights1.y * Joint(aJoints1.y) +
           aWeights1.z * Joint(aJoints1.z) + aWeights1.w * Joint(aJoints1.w);
  }
  mat4 world = uModel * skin;
  vNormal = transpose(inverse(mat3(world))) * aNormal;
  gl_Position = uViewProj * world * vec4(p, 1.0);
}`;

const kFragment = `#version 300 es
precision highp float;
in vec3 vNormal;
out vec4 color;
void main() {
  vec3 n = normalize(vNormal);
  if (!gl_FrontFacing) n = -n;
  float light = 0.35 + 0.65 * max(dot(n, normalize(vec3(0.4, 0.8, 0.6))), 0.0);
  color = vec4(vec3(0.86, 0.72, 0.55) * light, 1.0);
}`;

function compile(gl, type, source) {
  const s = gl.createShader(type);
  gl.shaderSource(s, source);
  gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error('shader: ' + gl.getShaderInfoLog(s));
  return s;
}

// Column-major 4x4 from the wire's 3x4 affine.
export function affineToMat4(a) {
  return [a[0], a[1], a[2], 0, a[3], a[4], a[5], 0, a[6], a[7], a[8], 0, a[9], a[10], a[11], 1];
}

export function mat4Mul(a, b) {
  const o = new Array(16).fill(0);
  for (let c = 0; c < 4; ++c) for (let r = 0; r < 4; ++r) for (let k = 0; k < 4; ++k) o[4 * c + r] += a[4 * k + r] * b[4 * c + k];
  return o;
}

function lookAtPerspective(eye, target, fovY, aspect, near, far) {
  const sub = (a, b) => a.map((v, i) => v - b[i]);
  const norm = (v) => { const l = Math.hypot(...v); return v.map((x) => x / l); };
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const f = norm(sub(target, eye));
  const s = norm(cross(f, [0, 1, 0]));
  const u = cross(s, f);
  const view = [s[0], u[0], -f[0], 0, s[1], u[1], -f[1], 0, s[2], u[2], -f[2], 0, -dot(s, eye), -dot(u, eye), dot(f, eye), 1];
  const t = 1 / Math.tan(fovY / 2);
  const proj = [t / aspect, 0, 0, 0, 0, t, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, (2 * far * near) / (near - far), 0];
  return mat4Mul(proj, view);
}

// CPU linear blend skinning of one primitive's vertices (mesh-local, then the model matrix):
// the reference the tests compare the GPU picture and the palettes with.
export function skinVertices(prim, palette, model, morph) {
  const out = new Float64Array(prim.count * 3);
  for (let v = 0; v < prim.count; ++v) {
    let x = prim.position[3 * v], y = prim.position[3 * v + 1], z = prim.position[3 * v + 2];
    prim.targets.forEach((t, k) => {
      const w = morph[k] ?? 0;
      x += w * t[3 * v]; y += w * t[3 * v + 1]; z += w * t[3 * v + 2];
    });
    let px = 0, py = 0, pz = 0;
    if (prim.sets.length === 0) { px = x; py = y; pz = z; }
    for (const s of prim.sets) {
      for (let i = 0; i < 4; ++i) {
        const w = s.weights[4 * v + i];
        if (w === 0) continue;
        const m = palette.subarray ? palette.subarray(12 * s.joints[4 * v + i]) : palette.slice(12 * s.joints[4 * v + i]);
        px += w * (m[0] * x + m[3] * y + m[6] * z + m[9]);
        py += w * (m[1] * x + m[4] * y + m[7] * z + m[10]);
        pz += w * (m[2] * x + m[5] * y + m[8] * z + m[11]);
      }
    }
    out[3 * v] = model[0] * px + model[3] * py + model[6] * pz + model[9];
    out[3 * v + 1] = model[1] * px + model[4] * py + model[7] * pz + model[10];
    out[3 * v + 2] = model[2] * px + model[5] * py + model[8] * pz + model[11];
  }
  return out;
}

export class Renderer {
  constructor(canvas) {
    this.canvas = canvas;
    const gl = canvas.getContext('webgl2', { antialias: false, preserveDrawingBuffer: true });
    if (!gl) throw new Error('WebGL2 is not available');
    this.gl = gl;
    const program = gl.createProgram();
    gl.attachShader(program, compile(gl, gl.VERTEX_SHADER, kVertex));
    gl.attachShader(program, compile(gl, gl.FRAGMENT_SHADER, kFragment));
    gl.linkProgram(program);
    if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error('link: ' + gl.getProgramInfoLog(program));
    this.program = program;
    this.u = {};
    for (const name of ['uPalette', 'uMorphWeights', 'uModel', 'uViewProj', 'uSkinned']) this.u[name] = gl.getUniformLocation(program, name);
    this.viewProj = null;
  }

  // Uploads a parsed GLB (glb.js) for a rig of `joints` joints.
  upload(glb, joints) {
    const gl = this.gl;
    const prims = glb.primitives.map((p) => {
      const vao = gl.createVertexArray();
      gl.bindVertexArray(vao);
      const buffer = (loc, data, size, integer) => {
        const b = gl.createBuffer();
        gl.bindBuffer(gl.ARRAY_BUFFER, b);
        gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
        gl.enableVertexAttribArray(loc);
        if (integer) gl.vertexAttribIPointer(loc, size, gl.UNSIGNED_SHORT, 0, 0);
        else gl.vertexAttribPointer(loc, size, gl.FLOAT, false, 0, 0);
      };
      buffer(0, p.position, 3);
      buffer(1, p.normal, 3);
      for (let s = 0; s < kMaxSets; ++s) {
        const set = p.sets[s];
        buffer(2 + 2 * s, Uint16Array.from(set ? set.joints : new Uint32Array(4 * p.count)), 4, true);
        buffer(3 + 2 * s, set ? set.weights : new Float32Array(4 * p.count), 4);
      }
      for (let k = 0; k < kMaxMorphs; ++k) buffer(6 + k, p.targets[k] ?? new Float32Array(3 * p.count), 3);
      const ib = gl.createBuffer();
      gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ib);
      gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, p.indices, gl.STATIC_DRAW);
      gl.bindVertexArray(null);
      return { vao, count: p.indices.length, skinned: p.sets.length > 0 };
    });
    const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
    for (const p of glb.primitives) {
      for (let v = 0; v < p.count; ++v) for (let k = 0; k < 3; ++k) {
        min[k] = Math.min(min[k], p.position[3 * v + k]);
        max[k] = Math.max(max[k], p.position[3 * v + k]);
      }
    }
    const texture = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, texture);
    gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, 3, joints);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    return { prims, texture, joints, texels: new Float32Array(12 * joints), min, max };
  }

  // Frames entities [{rig: {gpu}, palette, model, morph}] from the corners of their rest boxes.
  camera(entities) {
    const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
    for (const e of entities) {
      const { min: a, max: b } = e.rig.gpu;
      for (let c = 0; c < 8; ++c) {
        const p = [c & 1 ? b[0] : a[0], c & 2 ? b[1] : a[1], c & 4 ? b[2] : a[2]];
        const m = e.model;
        for (let k = 0; k < 3; ++k) {
          const w = m[k] * p[0] + m[3 + k] * p[1] + m[6 + k] * p[2] + m[9 + k];
          min[k] = Math.min(min[k], w);
          max[k] = Math.max(max[k], w);
        }
      }
    }
    const center = min.map((v, k) => (v + max[k]) / 2);
    const radius = Math.max(1e-3, Math.hypot(...max.map((v, k) => v - min[k])) / 2) * 1.1;
    const fov = (40 * Math.PI) / 180;
    const aspect = this.canvas.width / this.canvas.height;
    const distance = radius / Math.sin(Math.min(fov, 2 * Math.atan(Math.tan(fov / 2) * aspect)) / 2);
    const dir = [0.35, 0.25, 1];
    const l = Math.hypot(...dir);
    const eye = center.map((v, k) => v + (dir[k] / l) * distance);
    return lookAtPerspective(eye, center, fov, aspect, distance / 100, distance * 3);
  }

  draw(entities) {
    const gl = this.gl;
    const w = Math.max(1, Math.floor(this.canvas.clientWidth * devicePixelRatio));
    const h = Math.max(1, Math.floor(this.canvas.clientHeight * devicePixelRatio));
    if (this.canvas.width !== w || this.canvas.height !== h) { this.canvas.width = w; this.canvas.height = h; }
    gl.viewport(0, 0, w, h);
    gl.clearColor(kBackground[0] / 255, kBackground[1] / 255, kBackground[2] / 255, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.useProgram(this.program);
    this.viewProj = this.camera(entities);
    gl.uniformMatrix4fv(this.u.uViewProj, false, this.viewProj);
    gl.activeTexture(gl.TEXTURE0);
    gl.uniform1i(this.u.uPalette, 0);
    for (const e of entities) {
      const gpu = e.rig.gpu;
      gl.bindTexture(gl.TEXTURE_2D, gpu.texture);
      const t = gpu.texels;
      for (let j = 0; j < gpu.joints; ++j) {
        for (let row = 0; row < 3; ++row) {
          for (let c = 0; c < 4; ++c) t[12 * j + 4 * row + c] = e.palette[12 * j + 3 * c + row];
        }
      }
      gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, 3, gpu.joints, gl.RGBA, gl.FLOAT, t);
      gl.uniformMatrix4fv(this.u.uModel, false, affineToMat4(e.model));
      gl.uniform4f(this.u.uMorphWeights, e.morph[0] ?? 0, e.morph[1] ?? 0, e.morph[2] ?? 0, e.morph[3] ?? 0);
      for (const p of gpu.prims) {
        gl.uniform1i(this.u.uSkinned, p.skinned ? 1 : 0);
        gl.bindVertexArray(p.vao);
        gl.drawElements(gl.TRIANGLES, p.count, gl.UNSIGNED_INT, 0);
      }
    }
    gl.bindVertexArray(null);
  }
}
