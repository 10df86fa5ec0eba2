// Frame bodies (PROTOCOL.md §6) and the compact palette decoder (§7), ported from
// protocol/palette_codec.cc and model_codec.cc. Integers stay exact: a prediction's product
// (A − B) · age_a is below 2^32 · 2^16 = 2^48 (the model's keys span int32, joints' integers
// less), and RoundDiv's 2x + d below 2^50, inside a double's 2^53; the floored quotient is exact
// because the distance 1 / (2d) to the next integer is many ulps of a quotient below 2^49 / d.
import { Reader, WireError } from './protocol.js';

const kMaxRotationInt = 2 ** 24;
const kMaxLinearInt = 2 ** 30;
const kEscape = 34;
export const kBaselines = 32;

class BitReader {
  constructor(bytes) { this.bytes = bytes; this.bit = 0; }
  bits(n) {
    let v = 0;
    for (let i = 0; i < n; ++i) {
      const at = this.bit >> 3;
      if (at >= this.bytes.length) throw new WireError('truncated');
      v += ((this.bytes[at] >> (this.bit & 7)) & 1) * 2 ** i;
      this.bit++;
    }
    return v;
  }
  gamma(maxLog2) {
    let zeros = 0;
    while (this.bits(1) === 0) {
      if (++zeros > maxLog2) throw new WireError('out_of_range');
    }
    let v = 1;
    for (let i = 0; i < zeros; ++i) v = v * 2 + this.bits(1);
    return v;
  }
  expGolomb(k) {
    const high = this.gamma(31);
    const top = (high - 1) * 2 ** k;
    if (top > 0xffffffff) throw new WireError('out_of_range');
    return top + this.bits(k);
  }
  float() {
    const u = this.bits(32);
    const dv = new DataView(new ArrayBuffer(4));
    dv.setUint32(0, u, true);
    const f = dv.getFloat32(0, true);
    if (!Number.isFinite(f)) throw new WireError('not_finite');
    return f;
  }
  finish() {
    const bytes = (this.bit + 7) >> 3;
    if (bytes !== this.bytes.length) throw new WireError('trailing_bytes');
    while (this.bit & 7) if (this.bits(1) !== 0) throw new WireError('bad_padding');
  }
}

const unZigZag = (z) => (z % 2 === 0 ? z / 2 : -(z + 1) / 2);
const bitWidth = (v) => (v === 0 ? 0 : Math.floor(Math.log2(v)) + 1);

function roundDiv(x, d) { return Math.floor((2 * x + d) / (2 * d)); }

// Ordered integer key of a float32's bits (§7.4): bits when the sign is 0, else
// −1 − (bits & 0x7fffffff). A bijection onto int32; −0 is −1.
const keyF32 = new Float32Array(1);
const keyU32 = new Uint32Array(keyF32.buffer);
function modelKey(f) {
  keyF32[0] = f;
  const bits = keyU32[0];
  return bits < 0x80000000 ? bits : -1 - (bits - 0x80000000);
}
function floatFromKey(key) {
  keyU32[0] = key >= 0 ? key : 0x80000000 + (-1 - key);
  return keyF32[0];
}
const sameBits = (x, y) => modelKey(x) === modelKey(y);

// The model field (§7.4 item 1) into out.model (12 numbers holding float32 values).
function readModel(r, h, a, b, out) {
  const changed = a ? r.bits(1) : 1;
  if (!changed) { for (let k = 0; k < 12; ++k) out.model[k] = a.model[k]; return; }
  const predicted = a ? r.bits(1) : 0;
  if (!predicted) {
    for (let k = 0; k < 12; ++k) out.model[k] = r.float();
  } else {
    for (let g = 0; g < 4; ++g) {
      const code = r.gamma(5);
      if (code > 33) throw new WireError('out_of_range');
      for (let c = 0; c < 3; ++c) {
        const k = 3 * g + c;
        const residual = code > 1 ? unZigZag(r.expGolomb(code - 2)) : 0;
        const A = modelKey(a.model[k]);
        const pred = b ? A + roundDiv((A - modelKey(b.model[k])) * h.ageA, h.gapB) : A;
        const key = pred + residual;
        if (key < -(2 ** 31) || key > 2 ** 31 - 1) throw new WireError('out_of_range');
        const f = floatFromKey(key);
        if (!Number.isFinite(f)) throw new WireError('not_finite');
        out.model[k] = f;
      }
    }
  }
  // "changed" means bitwise different from a's: an unchanged model has one encoding.
  if (a && out.model.every((v, k) => sameBits(v, a.model[k]))) throw new WireError('out_of_range');
}

function readGroup(r) {
  if (r.bits(1) === 0) return [0, 0, 0];
  const width = r.gamma(5);
  if (width > 32) throw new WireError('out_of_range');
  let any = 0;
  const out = [];
  for (let k = 0; k < 3; ++k) {
    const z = r.bits(width);
    any = Math.max(any, z);  // same bit width as the OR of the values
    out.push(unZigZag(z));
  }
  if (bitWidth(any) !== width) throw new WireError('out_of_range');
  return out;
}

export function newPose(rig) {
  return {
    tick: 0,
    index: new Uint8Array(rig.joints),
    rot: new Int32Array(3 * rig.joints),
    tr: new Int32Array(3 * rig.joints),
    sc: new Int32Array(3 * rig.joints),
    model: new Float64Array(12),
    morph: new Float64Array(rig.morphs),
  };
}

export function readBlockHeader(r) {
  const h = { entity: r.varint(0xffffffff) };
  const flags = r.u8();
  if (flags & 0xf0) throw new WireError('out_of_range');
  h.compact = (flags & 1) !== 0;
  h.piece = (flags & 2) !== 0;
  h.baselines = (flags >> 2) & 3;
  if (h.baselines === 3 || (!h.compact && h.baselines !== 0)) throw new WireError('out_of_range');
  if (h.piece) { h.first = r.u16(); h.count = r.u16(); }
  h.ageA = h.baselines >= 1 ? r.varint(65535) : 0;
  h.gapB = h.baselines >= 2 ? r.varint(65535) : 0;
  if ((h.baselines >= 1 && h.ageA === 0) || (h.baselines >= 2 && h.gapB === 0)) {
    throw new WireError('out_of_range');
  }
  const length = r.varint(1 << 20);
  h.payload = r.bytes(length);
  return h;
}

// Decodes a whole-entity compact block into `out` (§7.4). a, b: baseline poses or null.
export function decodeCompact(rig, h, tick, a, b, out) {
  const n = rig.joints;
  if (h.baselines >= 1 && (!a || a.tick !== ((tick - h.ageA) >>> 0))) throw new WireError('missing_baseline');
  if (h.baselines >= 2 && (!b || b.tick !== ((tick - h.ageA - h.gapB) >>> 0))) throw new WireError('missing_baseline');
  if (h.baselines < 1) a = null;
  if (h.baselines < 2) b = null;
  const r = new BitReader(h.payload);
  readModel(r, h, a, b, out);
  for (let k = 0; k < rig.morphs; ++k) {
    const c = a ? r.bits(1) : 1;
    out.morph[k] = c ? r.float() : a.morph[k];
  }
  const scalePresent = r.bits(1);
  for (let i = 0; i < n; ++i) {
    const j = rig.order[i];
    // prediction
    const src = a ?? { index: rig.bindIndex, rot: rig.bindRot, tr: rig.bindTr, sc: rig.bindSc };
    const predIndex = src.index[j];
    const bRot = b && b.index[j] === predIndex;
    const pred = (arr, barr, use) => {
      const p = [];
      for (let k = 0; k < 3; ++k) {
        const A = arr[3 * j + k];
        p.push(use ? A + roundDiv((A - barr[3 * j + k]) * h.ageA, h.gapB) : A);
      }
      return p;
    };
    const pRot = pred(src.rot, b?.rot, bRot);
    const pTr = pred(src.tr, b?.tr, !!b);
    const pSc = pred(src.sc, b?.sc, !!b);
    let rot = [0, 0, 0], tr = [0, 0, 0], sc = [0, 0, 0];
    let index = predIndex;
    let sameIndex = true;
    if (r.bits(1)) {
      let code = r.gamma(5);
      if (code === kEscape) {
        index = r.bits(2);
        if (index === predIndex) throw new WireError('out_of_range');
        sameIndex = false;
        code = r.gamma(5);
      }
      if (code > 33) throw new WireError('out_of_range');
      if (code > 1) for (let c = 0; c < 3; ++c) rot[c] = unZigZag(r.expGolomb(code - 2));
      tr = readGroup(r);
      if (scalePresent) sc = readGroup(r);
      if (sameIndex && [...rot, ...tr, ...sc].every((v) => v === 0)) throw new WireError('out_of_range');
    }
    out.index[j] = index;
    for (let k = 0; k < 3; ++k) {
      const vr = (sameIndex ? pRot[k] : 0) + rot[k];
      const vt = pTr[k] + tr[k];
      const vs = pSc[k] + sc[k];
      if (Math.abs(vr) > kMaxRotationInt || Math.abs(vt) > kMaxLinearInt || Math.abs(vs) > kMaxLinearInt) {
        throw new WireError('out_of_range');
      }
      out.rot[3 * j + k] = vr;
      out.tr[3 * j + k] = vt;
      out.sc[3 * j + k] = vs;
    }
  }
  r.finish();
  out.tick = tick;
}

// 3x4 column-major affine helpers (12 numbers).
function mul(a, b, out) {
  for (let c = 0; c < 4; ++c) {
    for (let row = 0; row < 3; ++row) {
      let v = a[row] * b[3 * c] + a[3 + row] * b[3 * c + 1] + a[6 + row] * b[3 * c + 2];
      if (c === 3) v += a[9 + row];
      out[3 * c + row] = v;
    }
  }
  return out;
}

// §7.3: rebuilds palette (Float32Array 12n) from a compact pose; false when non-finite.
export function reconstructPalette(rig, pose, palette) {
  const n = rig.joints;
  const mesh = new Float64Array(12 * n);
  const local = new Float64Array(12);
  const tmp = new Float64Array(12);
  for (let i = 0; i < n; ++i) {
    const j = rig.order[i];
    const [rs, ts, ss] = [rig.steps[3 * j], rig.steps[3 * j + 1], rig.steps[3 * j + 2]];
    const q = [0, 0, 0, 0];
    let m = 0, sum = 0;
    for (let c = 0; c < 4; ++c) {
      if (c === pose.index[j]) continue;
      q[c] = pose.rot[3 * j + m++] * rs;
      sum += q[c] * q[c];
    }
    q[pose.index[j]] = Math.sqrt(Math.max(0, 1 - sum));
    const len = Math.hypot(q[0], q[1], q[2], q[3]);
    const [x, y, z, w] = q.map((v) => v / len);
    const s = [0, 1, 2].map((k) => 1 + pose.sc[3 * j + k] * ss);
    const R = [
      1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y),
      2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x),
      2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y),
    ];
    for (let c = 0; c < 3; ++c) for (let row = 0; row < 3; ++row) local[3 * c + row] = R[3 * c + row] * s[c];
    for (let k = 0; k < 3; ++k) local[9 + k] = pose.tr[3 * j + k] * ts;
    const p = rig.parents[j];
    const xj = mesh.subarray(12 * j, 12 * j + 12);
    if (p >= 0) mul(mesh.subarray(12 * p, 12 * p + 12), local, xj);
    else xj.set(local);
    mul(xj, rig.inverseBinds.subarray(12 * j, 12 * j + 12), tmp);
    for (let k = 0; k < 12; ++k) {
      if (!Number.isFinite(tmp[k])) return false;
      palette[12 * j + k] = tmp[k];
    }
  }
  return true;
}

export function decodeRaw(rig, h, palette, model, morph) {
  const expected = 48 + 4 * rig.morphs + 48 * rig.joints;
  if (h.payload.length !== expected) throw new WireError(h.payload.length < expected ? 'truncated' : 'trailing_bytes');
  const r = new Reader(h.payload);
  for (let k = 0; k < 12; ++k) model[k] = r.f32();
  for (let k = 0; k < rig.morphs; ++k) morph[k] = r.f32();
  for (let k = 0; k < 12 * rig.joints; ++k) palette[k] = r.f32();
}

export { mul as mulAffine };
