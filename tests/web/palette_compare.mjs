// Per-matrix comparison of two decodes of one entity's palette at one tick, within the compact
// encoding's bound (PROTOCOL.md §7.6): every skinned vertex is within 1e-4 · H (times the
// placement's scale) of where the exact palette puts it. The bound is proved per joint (every
// point a joint moves is within τ in mesh space), so the per-matrix form checked here is: for
// every joint j and every bind-pose vertex v skinned to j with a nonzero weight,
//   |A(model) · (M_j − M'_j) · [v; 1]| ≤ 1e-4 · H · placementScale
// (A(model): the model matrix's 3×3 part; the translation cancels). A vertex blended from
// several joints is a convex combination of such points, so this implies the vertex bound.
// Matrices are 12 numbers, 3×4 column-major (the wire's layout).

// geometry: { meshWorld: 16 numbers (column-major 4×4), primitives: [{ position: [3n],
// sets: [{ joints: [4n], weights: [4n] }] }], joints: number of palette joints }.
export function rigGeometry(geometry) {
  const w = geometry.meshWorld;
  const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
  const influenced = Array.from({ length: geometry.joints }, () => []);
  for (const p of geometry.primitives) {
    const n = p.position.length / 3;
    for (let v = 0; v < n; ++v) {
      const [x, y, z] = [p.position[3 * v], p.position[3 * v + 1], p.position[3 * v + 2]];
      for (let k = 0; k < 3; ++k) {
        const q = w[k] * x + w[4 + k] * y + w[8 + k] * z + w[12 + k];
        min[k] = Math.min(min[k], q);
        max[k] = Math.max(max[k], q);
      }
      for (const s of p.sets) {
        for (let i = 0; i < 4; ++i) {
          const j = s.joints[4 * v + i];
          if (s.weights[4 * v + i] === 0) continue;
          if (j >= geometry.joints) throw new Error(`vertex ${v} names joint ${j} of ${geometry.joints}`);
          influenced[j].push(x, y, z);
        }
      }
    }
  }
  let meshScale = 0;
  for (let c = 0; c < 3; ++c) meshScale = Math.max(meshScale, Math.hypot(w[4 * c], w[4 * c + 1], w[4 * c + 2]));
  // H: diagonal of the rest-pose world box (the mesh node's world matrix at rest).
  const H = Math.hypot(...max.map((v, k) => v - min[k]));
  return { H, meshScale, influenced: influenced.map((list) => Float64Array.from(list)) };
}

function columnScale(m) {
  let s = 0;
  for (let c = 0; c < 3; ++c) s = Math.max(s, Math.hypot(m[3 * c], m[3 * c + 1], m[3 * c + 2]));
  return s;
}

// The bound for a frame drawn with `model` (12 numbers): 1e-4 · H · placementScale, where
// placement = model · world(meshNode)⁻¹.
export function frameBound(geo, model) {
  return 1e-4 * geo.H * (columnScale(model) / geo.meshScale);
}

// a, b: { palette: [12 · joints], model: [12] }. Returns { ratio, joint, modelEqual }: the worst
// per-matrix world error divided by the bound, and the joint where it is.
export function comparePalettes(geo, a, b) {
  const m = a.model;
  const bound = frameBound(geo, m);
  let ratio = 0, joint = -1;
  const d = new Float64Array(12);
  for (let j = 0; j < geo.influenced.length; ++j) {
    for (let k = 0; k < 12; ++k) d[k] = a.palette[12 * j + k] - b.palette[12 * j + k];
    const verts = geo.influenced[j];
    for (let v = 0; v < verts.length; v += 3) {
      const [x, y, z] = [verts[v], verts[v + 1], verts[v + 2]];
      // mesh-space error of this point, then through the model's 3×3 part
      const ex = d[0] * x + d[3] * y + d[6] * z + d[9];
      const ey = d[1] * x + d[4] * y + d[7] * z + d[10];
      const ez = d[2] * x + d[5] * y + d[8] * z + d[11];
      const e = Math.hypot(m[0] * ex + m[3] * ey + m[6] * ez, m[1] * ex + m[4] * ey + m[7] * ez,
                           m[2] * ex + m[5] * ey + m[8] * ez);
      if (e / bound > ratio) { ratio = e / bound; joint = j; }
    }
  }
  return { ratio, joint, modelEqual: a.model.every((v, k) => Object.is(v, b.model[k])) };
}

// Copies `frame` with joint j's matrix moved so that its largest world error is `times` the
// bound: by a translation (kind 'translation') or by a change of its 3×3 part ('linear').
export function perturb(geo, frame, j, times, kind) {
  const out = { palette: Array.from(frame.palette), model: Array.from(frame.model) };
  const m = frame.model;
  const bound = frameBound(geo, m);
  const worldX = Math.hypot(m[0], m[1], m[2]);  // world length of a mesh-space unit x
  if (kind === 'translation') {
    out.palette[12 * j + 9] += (times * bound) / worldX;
  } else {
    // adds ε · x to the x coordinate of every point: largest at the largest |x| skinned to j
    const verts = geo.influenced[j];
    let maxAbsX = 0;
    for (let v = 0; v < verts.length; v += 3) maxAbsX = Math.max(maxAbsX, Math.abs(verts[v]));
    out.palette[12 * j] += (times * bound) / (worldX * maxAbsX);
  }
  return out;
}
