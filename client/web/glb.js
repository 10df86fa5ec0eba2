// Minimal GLB reader for the skinned mesh the daemon serves: the first node with a mesh and a
// skin, its primitives' POSITION, NORMAL, JOINTS_n/WEIGHTS_n (every set), indices and morph
// target positions, in mesh-local space (what the palette maps, PROTOCOL.md §1).

const kComponents = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4, MAT4: 16 };
const kTypes = {
  5120: [Int8Array, 1], 5121: [Uint8Array, 1], 5122: [Int16Array, 2],
  5123: [Uint16Array, 2], 5125: [Uint32Array, 4], 5126: [Float32Array, 4],
};
const kNormalizeScale = { 5120: 127, 5121: 255, 5122: 32767, 5123: 65535 };

function fail(what) { throw new Error('GLB: ' + what); }

function readAccessor(gltf, bin, index, asFloat) {
  const acc = gltf.accessors?.[index] ?? fail(`accessor ${index} missing`);
  const comps = kComponents[acc.type] ?? fail(`accessor ${index} type ${acc.type}`);
  const [Ctor, size] = kTypes[acc.componentType] ?? fail(`accessor ${index} componentType`);
  const out = new (asFloat ? Float32Array : Uint32Array)(acc.count * comps);
  if (acc.bufferView === undefined) return out;  // all zeros (sparse not supported)
  if (acc.sparse) fail(`accessor ${index}: sparse accessors are not supported`);
  const bv = gltf.bufferViews?.[acc.bufferView] ?? fail(`bufferView ${acc.bufferView} missing`);
  const stride = bv.byteStride || comps * size;
  const base = (bv.byteOffset || 0) + (acc.byteOffset || 0);
  if (base + stride * (acc.count - 1) + comps * size > bin.byteLength) fail(`accessor ${index} out of bounds`);
  const dv = new DataView(bin.buffer, bin.byteOffset, bin.byteLength);
  const get = {
    5120: (o) => dv.getInt8(o), 5121: (o) => dv.getUint8(o), 5122: (o) => dv.getInt16(o, true),
    5123: (o) => dv.getUint16(o, true), 5125: (o) => dv.getUint32(o, true), 5126: (o) => dv.getFloat32(o, true),
  }[acc.componentType];
  const norm = acc.normalized && asFloat ? kNormalizeScale[acc.componentType] : 0;
  for (let i = 0; i < acc.count; ++i) {
    for (let c = 0; c < comps; ++c) {
      let v = get(base + i * stride + c * size);
      if (norm) v = Math.max(v / norm, -1);
      out[i * comps + c] = v;
    }
  }
  void Ctor;
  return out;
}

export function parseGlb(buffer) {
  const bytes = new Uint8Array(buffer);
  const dv = new DataView(buffer);
  if (bytes.length < 20 || dv.getUint32(0, true) !== 0x46546c67) fail('not a GLB file');
  let json = null, bin = new Uint8Array(0);
  for (let at = 12; at + 8 <= bytes.length;) {
    const length = dv.getUint32(at, true), type = dv.getUint32(at + 4, true);
    if (at + 8 + length > bytes.length) fail('chunk past the end');
    const data = bytes.subarray(at + 8, at + 8 + length);
    if (type === 0x4e4f534a) json = JSON.parse(new TextDecoder().decode(data));
    else if (type === 0x004e4942) bin = data;
    at += 8 + length;
  }
  if (!json) fail('no JSON chunk');
  const node = (json.nodes ?? []).find((n) => n.mesh !== undefined && n.skin !== undefined) ??
      fail('no skinned mesh node');
  const mesh = json.meshes[node.mesh];
  const primitives = [];
  for (const p of mesh.primitives) {
    if ((p.mode ?? 4) !== 4) continue;  // triangles only
    const a = p.attributes;
    const position = readAccessor(json, bin, a.POSITION, true);
    const count = position.length / 3;
    const normal = a.NORMAL !== undefined ? readAccessor(json, bin, a.NORMAL, true) : new Float32Array(3 * count);
    const sets = [];
    for (let s = 0; a[`JOINTS_${s}`] !== undefined && a[`WEIGHTS_${s}`] !== undefined; ++s) {
      sets.push({ joints: readAccessor(json, bin, a[`JOINTS_${s}`], false), weights: readAccessor(json, bin, a[`WEIGHTS_${s}`], true) });
    }
    let indices;
    if (p.indices !== undefined) indices = readAccessor(json, bin, p.indices, false);
    else indices = Uint32Array.from({ length: count }, (_, i) => i);
    for (const i of indices) if (i >= count) fail('index out of range');
    const targets = (p.targets ?? []).map((t) => (t.POSITION !== undefined ? readAccessor(json, bin, t.POSITION, true) : new Float32Array(3 * count)));
    primitives.push({ position, normal, sets, indices, targets, count });
  }
  if (!primitives.length) fail('no triangle primitives');
  // The mesh node's world matrix at rest (for H, the rig's size).
  const parents = new Map();
  (json.nodes ?? []).forEach((n, i) => (n.children ?? []).forEach((c) => parents.set(c, i)));
  const local = (n) => {
    if (n.matrix) return [...n.matrix];
    const [tx, ty, tz] = n.translation ?? [0, 0, 0];
    const [x, y, z, w] = n.rotation ?? [0, 0, 0, 1];
    const [sx, sy, sz] = n.scale ?? [1, 1, 1];
    return [
      (1 - 2 * (y * y + z * z)) * sx, 2 * (x * y + w * z) * sx, 2 * (x * z - w * y) * sx, 0,
      2 * (x * y - w * z) * sy, (1 - 2 * (x * x + z * z)) * sy, 2 * (y * z + w * x) * sy, 0,
      2 * (x * z + w * y) * sz, 2 * (y * z - w * x) * sz, (1 - 2 * (x * x + y * y)) * sz, 0,
      tx, ty, tz, 1,
    ];
  };
  const mul4 = (a, b) => {
    const o = new Array(16).fill(0);
    for (let c = 0; c < 4; ++c) for (let r = 0; r < 4; ++r) for (let k = 0; k < 4; ++k) o[4 * c + r] += a[4 * k + r] * b[4 * c + k];
    return o;
  };
  let world = local(node);
  for (let i = parents.get(json.nodes.indexOf(node)); i !== undefined; i = parents.get(i)) world = mul4(local(json.nodes[i]), world);
  return { primitives, meshWorld: world, maxInfluences: 4 * Math.max(...primitives.map((p) => p.sets.length)) };
}
