// Wire protocol version 3 (protocol/PROTOCOL.md): little-endian readers/writers and the messages
// the browser client uses. Over WebSocket each binary message is one protocol message: the type
// byte then the payload (the TCP u32 length prefix is not sent).

export class WireError extends Error {}

export class Reader {
  constructor(bytes, offset = 0, end = bytes.length) {
    this.buf = bytes;
    this.view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    this.pos = offset;
    this.end = end;
  }
  need(n) {
    if (this.pos + n > this.end) throw new WireError('truncated');
  }
  u8() { this.need(1); return this.view.getUint8(this.pos++); }
  u16() { this.need(2); const v = this.view.getUint16(this.pos, true); this.pos += 2; return v; }
  i16() { this.need(2); const v = this.view.getInt16(this.pos, true); this.pos += 2; return v; }
  u32() { this.need(4); const v = this.view.getUint32(this.pos, true); this.pos += 4; return v; }
  i32() { this.need(4); const v = this.view.getInt32(this.pos, true); this.pos += 4; return v; }
  u64() { const lo = this.u32(); const hi = this.u32(); return hi * 4294967296 + lo; }
  f32() {
    this.need(4);
    const v = this.view.getFloat32(this.pos, true);
    this.pos += 4;
    if (!Number.isFinite(v)) throw new WireError('not_finite');
    return v;
  }
  bool() { const b = this.u8(); if (b > 1) throw new WireError('bad_bool'); return b === 1; }
  bytes(n) { this.need(n); const s = this.buf.subarray(this.pos, this.pos + n); this.pos += n; return s; }
  string(max) {
    const n = this.u16();
    if (n > max) throw new WireError('too_large');
    return new TextDecoder().decode(this.bytes(n));
  }
  varint(max) {
    let v = 0;
    for (let i = 0; i < 5; ++i) {
      const b = this.u8();
      v += (b & 0x7f) * 2 ** (7 * i);
      if ((b & 0x80) === 0) {
        if (i > 0 && b === 0) throw new WireError('out_of_range');
        if (v > max) throw new WireError('out_of_range');
        return v;
      }
    }
    throw new WireError('out_of_range');
  }
  finish() { if (this.pos !== this.end) throw new WireError('trailing_bytes'); }
}

export class Writer {
  constructor(type) { this.parts = [type]; }
  u8(v) { this.parts.push(v & 0xff); return this; }
  u16(v) { this.parts.push(v & 0xff, (v >> 8) & 0xff); return this; }
  u32(v) { for (let i = 0; i < 4; ++i) this.parts.push((v >>> (8 * i)) & 0xff); return this; }
  i32(v) { return this.u32(v >>> 0); }
  u64(v) { this.u32(v % 4294967296); return this.u32(Math.floor(v / 4294967296)); }
  f32(v) {
    const b = new Uint8Array(4);
    new DataView(b.buffer).setFloat32(0, v, true);
    this.parts.push(...b);
    return this;
  }
  bool(v) { return this.u8(v ? 1 : 0); }
  raw(bytes) { this.parts.push(...bytes); return this; }
  string(s) { const b = new TextEncoder().encode(s); this.u16(b.length); return this.raw(b); }
  done() { return new Uint8Array(this.parts); }
}

export const Type = {
  Hello: 1, HelloAnswer: 2, Error: 3, Ok: 4, Ping: 5, Pong: 6,
  RigInfoRequest: 12, RigInfo: 13, AssetFetch: 14, AssetChunk: 15,
  EntityListRequest: 20, EntityList: 21, SetParameter: 30, FireTrigger: 31,
  Subscribe: 40, PaletteFrame: 42, FrameAck: 43, Events: 44, Stats: 53,
};

export function hello(role, token, name) {
  return new Writer(Type.Hello).u16(3).u16(3).u8(role).string(token).string(name).done();
}
export function entityListRequest(id, afterId = 0) {
  return new Writer(Type.EntityListRequest).u32(id).u32(afterId).done();
}
export function rigInfoRequest(id, rig) { return new Writer(Type.RigInfoRequest).u32(id).string(rig).done(); }
export function assetFetch(id, hash, offset, maxBytes) {
  return new Writer(Type.AssetFetch).u32(id).raw(hash).u32(offset).u32(maxBytes).done();
}
export function subscribe(id, encoding) {
  // every entity, every tick, over this connection
  return new Writer(Type.Subscribe).u32(id).u8(encoding).u8(1).u8(0).u16(0).done();
}
export function frameAck(acks) {
  const w = new Writer(Type.FrameAck).u16(acks.length);
  for (const a of acks) w.u32(a.entity).u32(a.tick);
  return w.done();
}
export function setFloat(id, entity, name, value) {
  return new Writer(Type.SetParameter).u32(id).u32(entity).string(name).u8(1).f32(value).done();
}
export function fireTrigger(id, entity, name) {
  return new Writer(Type.FireTrigger).u32(id).u32(entity).string(name).done();
}

// Decodes one server-to-client message; frames are returned with a Reader over their body.
export function parse(bytes) {
  const r = new Reader(bytes);
  const type = r.u8();
  const m = { type };
  switch (type) {
    case Type.HelloAnswer:
      m.version = r.u16(); m.role = r.u8(); m.sessionId = r.u64(); m.tickRate = r.u16();
      m.currentTick = r.u32(); m.maxMessageBytes = r.u32();
      m.udpMode = r.u8(); m.udpHost = r.string(255); m.udpPort = r.u16(); r.bytes(16);
      break;
    case Type.Error:
      m.requestId = r.u32(); m.code = r.u16(); m.text = r.string(256);
      break;
    case Type.Ok:
      m.requestId = r.u32();
      break;
    case Type.EntityList: {
      m.requestId = r.u32();
      const n = r.u16();
      if (n > 4096) throw new WireError('too_large');
      m.entities = [];
      for (let i = 0; i < n; ++i) {
        const e = { id: r.u32(), name: r.string(64), rig: r.string(64), graph: r.string(64) };
        for (let k = 0; k < 8; ++k) r.f32();
        m.entities.push(e);
      }
      m.complete = r.u8() !== 0;  // false: ask again after the last id
      break;
    }
    case Type.RigInfo: m.rig = parseRigInfo(r); m.requestId = m.rig.requestId; break;
    case Type.AssetChunk: {
      m.requestId = r.u32(); m.hash = r.bytes(32); m.total = r.u32(); m.offset = r.u32();
      const n = r.u32();
      if (n > 65536 || m.offset + n > m.total) throw new WireError('out_of_range');
      m.data = r.bytes(n);
      break;
    }
    case Type.PaletteFrame:
      m.body = r;  // decoded by codec.js against the rigs
      return m;
    default:
      return m;  // Pong, Events, Stats …: not used by this client
  }
  r.finish();
  return m;
}

function parseRigInfo(r) {
  const rig = { requestId: r.u32(), name: r.string(64), hash: r.bytes(32).slice(), sizeH: r.f32() };
  const n = r.u16();
  const morphs = r.u16();
  if (n < 1 || n > 1024 || morphs > 256) throw new WireError('out_of_range');
  rig.joints = n;
  rig.morphs = morphs;
  rig.parents = new Int16Array(n);
  rig.order = new Uint16Array(n);
  rig.inverseBinds = new Float64Array(12 * n);
  rig.steps = new Float64Array(3 * n);
  rig.bindIndex = new Uint8Array(n);
  rig.bindRot = new Int32Array(3 * n);
  rig.bindTr = new Int32Array(3 * n);
  rig.bindSc = new Int32Array(3 * n);
  rig.jointNames = [];
  for (let i = 0; i < n; ++i) {
    rig.jointNames.push(r.string(64));
    rig.parents[i] = r.i16();
    rig.order[i] = r.u16();
    if (rig.parents[i] < -1 || rig.parents[i] >= n || rig.order[i] >= n) throw new WireError('out_of_range');
    for (let k = 0; k < 12; ++k) rig.inverseBinds[12 * i + k] = r.f32();
    for (let k = 0; k < 3; ++k) rig.steps[3 * i + k] = r.f32();
    rig.bindIndex[i] = r.u8();
    if (rig.bindIndex[i] > 3) throw new WireError('out_of_range');
    for (let k = 0; k < 3; ++k) rig.bindRot[3 * i + k] = r.i32();
    for (let k = 0; k < 3; ++k) rig.bindTr[3 * i + k] = r.i32();
    for (let k = 0; k < 3; ++k) rig.bindSc[3 * i + k] = r.i32();
  }
  // invalid_rig (§5.5): order is a permutation with parents first; steps in range.
  const position = new Int32Array(n).fill(-1);
  for (let i = 0; i < n; ++i) {
    if (position[rig.order[i]] !== -1) throw new WireError('invalid_rig');
    position[rig.order[i]] = i;
  }
  for (let j = 0; j < n; ++j) {
    const p = rig.parents[j];
    if (p >= 0 && position[p] >= position[j]) throw new WireError('invalid_rig');
    const [rs, ts, ss] = [rig.steps[3 * j], rig.steps[3 * j + 1], rig.steps[3 * j + 2]];
    if (!(rs > 0 && rs <= 0.5 && ts > 0 && ts <= 1e6 && ss > 0 && ss <= 1e6)) throw new WireError('invalid_rig');
  }
  return rig;
}
