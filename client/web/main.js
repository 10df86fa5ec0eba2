// posecast browser viewer: connects to the daemon that served the page (WebSocket /ws on the
// same host:port), lists entities, fetches each rig's mesh by content hash, subscribes to
// compact frames (?encoding=raw for raw), decodes them, skins on the GPU (WebGL2, palette in a
// float texture) and frames every entity. ?token=… makes it a controller driven by a gamepad.
import * as P from './protocol.js';
import { readBlockHeader, decodeCompact, decodeRaw, reconstructPalette, newPose, kBaselines } from './codec.js';
import { parseGlb } from './glb.js';
import { Renderer } from './render.js';
import { sha256 } from './sha256.js';

const params = new URLSearchParams(location.search);
const token = params.get('token') ?? '';
const encoding = params.get('encoding') === 'raw' ? 0 : 1;
const statsBox = document.getElementById('stats');
const renderer = new Renderer(document.getElementById('view'));

// Test hook: the last decoded palette of every entity and a short history by tick.
const state = {
  lastFrame: null, history: new Map(), errors: [], decodeErrors: 0, frames: 0, bytes: 0,
  rigs: new Map(), meshes: new Map(), entities: new Map(), closed: null, renderer,
  gamepad: null, control: { sent: 0, ok: 0 },
};
window.posecast = state;
// The decoded palette (12 floats per joint, 3x4 column-major) and model matrix of one entity at
// one of the last 600 ticks, or null when that tick is not held.
state.palette = (entityId, tick) => {
  const e = state.history.get(tick >>> 0)?.entities.find((x) => x.id === entityId);
  return e ? { tick: tick >>> 0, palette: e.palette.slice(), model: e.model.slice() } : null;
};

const ws = new WebSocket(`${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`);
ws.binaryType = 'arraybuffer';
let nextRequest = 1;
const pending = new Map();
function request(build) {
  const id = nextRequest++;
  return new Promise((resolve, reject) => {
    pending.set(id, { resolve, reject });
    ws.send(build(id));
  });
}

ws.onopen = () => ws.send(P.hello(token ? 2 : 1, token, 'posecast-web'));
ws.onclose = (e) => { state.closed = { code: e.code, reason: e.reason }; statsBox.textContent = `disconnected (${e.code} ${e.reason})`; };
ws.onmessage = (event) => {
  const bytes = new Uint8Array(event.data);
  state.bytes += bytes.length;
  let m;
  try {
    m = P.parse(bytes);
  } catch (e) {
    state.errors.push(String(e));
    ws.close(4002, 'malformed message');
    return;
  }
  if (m.type === P.Type.HelloAnswer) { state.hello = m; start(); return; }
  if (m.type === P.Type.PaletteFrame) { onFrame(m.body); return; }
  if (m.requestId !== undefined && pending.has(m.requestId)) {
    const p = pending.get(m.requestId);
    pending.delete(m.requestId);
    if (m.type === P.Type.Error) p.reject(new Error(`error ${m.code}: ${m.text}`));
    else p.resolve(m);
    return;
  }
  if (m.type === P.Type.Error) state.errors.push(`error ${m.code}: ${m.text}`);
};

// Fetches an asset by content hash from offset 0 (§5.5) and checks its SHA-256.
async function fetchAsset(hash) {
  let out = null;
  for (let offset = 0; out === null || offset < out.length;) {
    const chunk = await request((id) => P.assetFetch(id, hash, offset, 65536));
    if (out === null) out = new Uint8Array(chunk.total);
    const total = out.length;
    if (chunk.offset !== offset || chunk.total !== total || chunk.data.length === 0) throw new Error('asset chunk out of sequence');
    out.set(chunk.data, offset);
    offset += chunk.data.length;
  }
  const digest = crypto.subtle ? new Uint8Array(await crypto.subtle.digest('SHA-256', out)) : sha256(out);
  if (!digest.every((b, i) => b === hash[i])) throw new Error('asset hash mismatch');
  return out.buffer;
}

async function loadRig(name) {
  if (state.rigs.has(name)) return state.rigs.get(name);
  const promise = (async () => {
    const info = (await request((id) => P.rigInfoRequest(id, name))).rig;
    const glb = parseGlb(await fetchAsset(info.hash));
    for (const p of glb.primitives) {
      for (const s of p.sets) for (const j of s.joints) if (j >= info.joints) throw new Error(`mesh joint ${j} outside the rig's ${info.joints}`);
    }
    info.mesh = glb;
    info.gpu = renderer.upload(glb, info.joints);
    return info;
  })();
  state.rigs.set(name, promise);
  return promise;
}

async function start() {
  try {
    // The entity list comes in pages (PROTOCOL.md §5.6): ask again after the last id.
    for (let after = 0; ;) {
      const list = await request((id) => P.entityListRequest(id, after));
      for (const e of list.entities) {
        const rig = await loadRig(e.rig);
        state.entities.set(e.id, makeEntity(e, rig));
      }
      if (list.complete || list.entities.length === 0) break;
      after = list.entities[list.entities.length - 1].id;
    }
    await request((id) => P.subscribe(id, encoding));
    if (token) startGamepad();
  } catch (e) {
    state.errors.push(String(e));
    statsBox.textContent = String(e);
  }
}

function makeEntity(e, rig) {
  return { id: e.id, name: e.name, rig, poses: [], palette: new Float32Array(12 * rig.joints), model: new Float64Array(12), morph: new Float64Array(rig.morphs), tick: -1 };
}

function onFrame(r) {
  const acks = [];
  try {
    const tick = r.u32();
    const count = r.u8();
    const blocks = [];
    for (let i = 0; i < count; ++i) blocks.push(readBlockHeader(r));
    r.finish();
    for (const h of blocks) {
      const e = state.entities.get(h.entity);
      if (!e) continue;  // an entity created after our list: picked up on reconnect
      if (h.piece) { state.decodeErrors++; continue; }  // pieces travel only over UDP (§8)
      try {
        if (h.compact) {
          const find = (t) => e.poses.find((p) => p.tick === t) ?? null;
          const a = h.baselines >= 1 ? find((tick - h.ageA) >>> 0) : null;
          const b = h.baselines >= 2 ? find((tick - h.ageA - h.gapB) >>> 0) : null;
          const pose = newPose(e.rig);
          decodeCompact(e.rig, h, tick, a, b, pose);
          const palette = new Float32Array(12 * e.rig.joints);
          if (!reconstructPalette(e.rig, pose, palette)) { state.decodeErrors++; continue; }
          e.poses.push(pose);
          if (e.poses.length > kBaselines) e.poses.shift();
          e.palette = palette;
          e.model.set(pose.model);
          e.morph.set(pose.morph);
        } else {
          decodeRaw(e.rig, h, e.palette, e.model, e.morph);
        }
        e.tick = tick;
        acks.push({ entity: h.entity, tick });
      } catch (err) {
        state.decodeErrors++;
        state.errors.push(`entity ${h.entity} tick ${tick}: ${err.message}`);
      }
    }
    if (acks.length) {
      ws.send(P.frameAck(acks));
      state.frames++;
      const frame = { tick, entities: [...state.entities.values()].filter((e) => e.tick === tick).map((e) => ({ id: e.id, name: e.name, palette: Array.from(e.palette), model: Array.from(e.model) })) };
      state.lastFrame = frame;
      if (!state.holdHistory) state.history.set(tick, frame);
      if (state.history.size > 600) state.history.delete(state.history.keys().next().value);
    }
  } catch (err) {
    state.errors.push(`frame: ${err.message}`);
    ws.close(4002, 'malformed frame');
  }
}

let lastStats = performance.now(), framesAt = 0, bytesAt = 0, fps = 0, kbps = 0;
// Test hook: keeps drawing a snapshot of the current poses (so a picture can be checked
// against the palettes it was drawn from); returns the snapshot.
state.freeze = () => {
  state.frozen = [...state.entities.values()].filter((e) => e.tick >= 0).map((e) => ({
    id: e.id, tick: e.tick, rig: e.rig, palette: e.palette.slice(), model: e.model.slice(), morph: e.morph.slice(),
  }));
  return state.frozen;
};
function draw(now) {
  const live = [...state.entities.values()].filter((e) => e.tick >= 0);
  if (live.length) {
    renderer.draw(state.frozen ?? live);
    if (document.title !== 'posecast: live') document.title = 'posecast: live';
  }
  if (now - lastStats > 1000) {
    fps = ((state.frames - framesAt) * 1000) / (now - lastStats);
    kbps = ((state.bytes - bytesAt) * 8) / (now - lastStats);
    framesAt = state.frames; bytesAt = state.bytes; lastStats = now;
  }
  if (!state.closed && state.hello) {
    const pad = state.gamepad ? `\ngamepad ${state.gamepad}${token ? '' : ' (add ?token=… to control)'}` : '';
    statsBox.textContent = `${live.length} entit${live.length === 1 ? 'y' : 'ies'} · tick ${state.lastFrame?.tick ?? '-'}\n` +
        `${fps.toFixed(1)} frames/s · ${kbps.toFixed(0)} kbit/s · ${encoding ? 'compact' : 'raw'}\n` +
        `decode errors ${state.decodeErrors}${token ? ' · controller' : ''}${pad}`;
  }
  requestAnimationFrame(draw);
}
requestAnimationFrame(draw);

// Gamepads are shown in the overlay; only a page given a token sends anything for them.
window.addEventListener('gamepadconnected', (e) => { state.gamepad = e.gamepad?.id ?? 'connected'; });
window.addEventListener('gamepaddisconnected', () => { state.gamepad = null; });

// Controller: left stick up = speed (0 … 8, the default graph's range), button 0 = wave. The
// Gamepad API has no change events for axes and buttons, so the pad is polled.
function startGamepad() {
  let lastSpeed = -1, lastButton = false;
  const control = (build) => {
    state.control.sent++;
    request(build).then(() => state.control.ok++, (e) => state.errors.push(String(e)));
  };
  setInterval(() => {
    const pad = [...(navigator.getGamepads?.() ?? [])].find((p) => p && p.connected !== false);
    const target = [...state.entities.values()][0];
    if (!pad || !target || ws.readyState !== WebSocket.OPEN) return;
    const speed = Math.round(Math.max(0, -(pad.axes[1] ?? 0)) * 8 * 10) / 10;
    if (speed !== lastSpeed) {
      lastSpeed = speed;
      control((id) => P.setFloat(id, target.id, 'speed', speed));
    }
    const pressed = !!pad.buttons[0]?.pressed;
    if (pressed && !lastButton) control((id) => P.fireTrigger(id, target.id, 'wave'));
    lastButton = pressed;
  }, 50);
}
