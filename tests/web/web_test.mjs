// Browser client test: a test posecastd with --http, headless Chromium (Debian `chromium`)
// driven by playwright-core. Checks: static files and path rules; the page connects by itself,
// decodes frames and sets its title; the compact palettes it decodes match the server's exact
// (raw) palettes for the same ticks within the compact encoding's bound (PROTOCOL.md §7.6,
// measured on skinned vertices), and match the C++ client's decode of the same ticks
// (web_palette_probe) within that bound per matrix (palette_compare.mjs, whose detection of a
// perturbed palette is checked too); the picture shows the character where its CPU-skinned
// vertices project; with ?token= and a (faked) gamepad the page sets the daemon's parameter and
// fires its trigger, without a token it sends nothing; malformed WebSocket input closes that
// connection only.
// usage: node web_test.mjs POSECASTD WEB_PALETTE_PROBE [SCREENSHOT.png]
// Exit 0 pass, 1 fail, 77 skipped (chromium/node modules missing and CI is unset or empty).
import { spawn } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { comparePalettes, frameBound, perturb, rigGeometry } from './palette_compare.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const [posecastd, probe, screenshotPath] = process.argv.slice(2);
const chromiumPath = '/usr/bin/chromium';
const ci = Boolean(process.env.CI);  // any non-empty CI

function skipOrFail(why) {
  console.error(`web_test: ${why}`);
  process.exit(ci ? 1 : 77);
}

let chromium;
try {
  chromium = createRequire(path.join(here, '..', 'package.json'))('playwright-core').chromium;
} catch {
  skipOrFail('playwright-core is not installed (npm ci --prefix tests)');
}
if (!existsSync(chromiumPath)) skipOrFail(`${chromiumPath} is missing (apt-get install chromium)`);
for (const [name, file] of [['posecastd', posecastd], ['web_palette_probe', probe]]) {
  if (!file || !existsSync(file)) {
    console.error(`web_test: ${name} not found at '${file}'`);
    process.exit(1);
  }
}

let failures = 0;
let gamepadSpeed = null;  // set once the gamepad has set the speed: checked after shutdown
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures++;
}

// --- the daemon ---------------------------------------------------------------------------
// --state-dir: the entity's parameters are read back from it after shutdown (gamepad checks).
const stateDir = mkdtempSync(path.join(os.tmpdir(), 'posecast-web-test-'));
const daemon = spawn(posecastd, ['--listen', '127.0.0.1:0', '--http', '127.0.0.1:0', '--state-dir', stateDir],
                     { stdio: ['ignore', 'ignore', 'pipe'] });
let daemonLog = '';
let daemonExit = null;
daemon.on('exit', (code, signal) => { daemonExit = { code, signal }; });
const addresses = await new Promise((resolve, reject) => {
  const timer = setTimeout(() => reject(new Error('posecastd did not log its addresses in 10 s:\n' + daemonLog)), 10000);
  daemon.stderr.on('data', (chunk) => {
    daemonLog += chunk;
    const tcp = /listening on 127\.0\.0\.1:(\d+)/.exec(daemonLog);
    const http = /http on 127\.0\.0\.1:(\d+)/.exec(daemonLog);
    const token = /controller token: (\S+)/.exec(daemonLog);
    if (tcp && http && token) { clearTimeout(timer); resolve({ tcp: +tcp[1], http: +http[1], token: token[1] }); }
  });
  daemon.on('exit', () => reject(new Error('posecastd exited early:\n' + daemonLog)));
});
const base = `http://127.0.0.1:${addresses.http}`;
let browser;
try {
  await run();
} catch (e) {
  console.error(e);
  failures++;
} finally {
  await browser?.close();
  daemon.kill('SIGTERM');
  await new Promise((resolve) => (daemonExit ? resolve() : daemon.on('exit', resolve)));
  check(daemonExit.code === 0, `posecastd exits 0 on SIGTERM (got ${JSON.stringify(daemonExit)})`);
  if (gamepadSpeed !== null) checkSavedSpeed();
  rmSync(stateDir, { recursive: true, force: true });
  if (failures) console.error(daemonLog);
  console.log(failures ? `${failures} check(s) failed` : 'all checks passed');
  process.exit(failures ? 1 : 0);
}

async function run() {
  // --- static files ----------------------------------------------------------------------
  const index = await fetch(`${base}/`);
  check(index.status === 200 && (index.headers.get('content-type') ?? '').startsWith('text/html'), 'GET / serves the page');
  const module = await fetch(`${base}/codec.js`);
  check(module.status === 200 && (module.headers.get('content-type') ?? '').includes('javascript'), 'ES modules are served as JavaScript');
  for (const bad of ['/..%2f..%2fetc%2fpasswd', '/../CMakeLists.txt', '/missing.js', '/README.md']) {
    const r = await fetch(base + bad);
    check(r.status === 404, `GET ${bad} is 404 (got ${r.status})`);
  }

  browser = await chromium.launch({
    executablePath: chromiumPath,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader', '--disable-background-networking'],
  });
  const open = async (query, initScript) => {
    const page = await browser.newPage({ viewport: { width: 480, height: 360 } });
    page.on('pageerror', (e) => console.error('page error:', e.message));
    if (initScript) await page.addInitScript(initScript);
    await page.goto(`${base}/${query}`);
    try {
      await page.waitForFunction(() => document.title === 'posecast: live', null, { timeout: 30000 });
    } catch (e) {
      const state = await page.evaluate(() => ({ errors: window.posecast?.errors, closed: window.posecast?.closed }));
      throw new Error(`page ${query} never went live: ${JSON.stringify(state)}`);
    }
    return page;
  };

  // --- connect, decode, draw ---------------------------------------------------------------
  const compact = await open('');
  check(true, "compact page: title becomes 'posecast: live'");
  const raw = await open('?encoding=raw');
  check(true, "raw page: title becomes 'posecast: live'");
  await compact.waitForTimeout(1500);
  const errors = await compact.evaluate(() => ({ errors: posecast.errors, decode: posecast.decodeErrors, frames: posecast.frames }));
  check(errors.frames > 30 && errors.decode === 0 && errors.errors.length === 0,
        `compact page decoded ${errors.frames} frames, ${errors.decode} decode errors ${JSON.stringify(errors.errors.slice(0, 3))}`);

  // Rest geometry of every entity's rig: H and the vertices each joint moves (palette_compare.mjs).
  const geometries = new Map();
  for (const id of await compact.evaluate(() => [...posecast.entities.keys()])) {
    const geometry = await compact.evaluate((entityId) => {
      const e = posecast.entities.get(entityId);
      if (!e) return null;
      const glb = e.rig.mesh;
      return {
        joints: e.rig.joints, meshWorld: Array.from(glb.meshWorld),
        primitives: glb.primitives.map((p) => ({
          position: Array.from(p.position),
          sets: p.sets.map((s) => ({ joints: Array.from(s.joints), weights: Array.from(s.weights) })),
        })),
      };
    }, id);
    if (geometry) geometries.set(id, rigGeometry(geometry));
  }

  // --- compact palettes against the server's exact ones ----------------------------------
  // Both pages keep their last 600 frames (10 s); read them at the same moment.
  const [rawHistory] = await Promise.all([raw.evaluate(() => [...posecast.history.values()]),
                                          compact.evaluate(() => { posecast.holdHistory = true; })]);
  for (const f of rawHistory) for (const e of f.entities) e.bound = geometries.has(e.id) ? frameBound(geometries.get(e.id), e.model) : NaN;
  const comparison = await compact.evaluate(async (rawFrames) => {
    const { skinVertices } = await import('./render.js');
    // modelMoves: compared ticks whose model differs from the entity's previous one (root
    // motion: the compact stream codes a travelling model, PROTOCOL.md §7.4).
    const results = { ticks: 0, maxRatio: 0, modelsEqual: true, maxAbs: 0, modelMoves: 0 };
    const lastModel = new Map();
    for (const rf of rawFrames) {
      const cf = posecast.history.get(rf.tick);
      if (!cf) continue;
      for (const re of rf.entities) {
        const ce = cf.entities.find((e) => e.id === re.id);
        if (!ce) continue;
        const glb = posecast.entities.get(re.id).rig.mesh;
        if (re.model.some((v, k) => !Object.is(v, ce.model[k]))) results.modelsEqual = false;
        const last = lastModel.get(re.id);
        if (last && last.some((v, k) => !Object.is(v, re.model[k]))) results.modelMoves++;
        lastModel.set(re.id, re.model);
        const morph = [];
        for (const p of glb.primitives) {
          const a = skinVertices(p, new Float64Array(re.palette), re.model, morph);
          const b = skinVertices(p, new Float64Array(ce.palette), ce.model, morph);
          for (let v = 0; v < p.count; ++v) {
            const d = Math.hypot(a[3 * v] - b[3 * v], a[3 * v + 1] - b[3 * v + 1], a[3 * v + 2] - b[3 * v + 2]);
            results.maxRatio = Math.max(results.maxRatio, d / re.bound);
          }
        }
        for (let k = 0; k < re.palette.length; ++k) results.maxAbs = Math.max(results.maxAbs, Math.abs(re.palette[k] - ce.palette[k]));
        results.ticks++;
      }
    }
    return results;
  }, rawHistory);
  const compactTicks = await compact.evaluate(() => [...posecast.history.keys()]);
  const span = (t) => (t.length ? `${t.length} ticks ${Math.min(...t)}..${Math.max(...t)}` : 'none');
  console.log(`palette comparison: raw ${span(rawHistory.map((f) => f.tick))}, compact ${span(compactTicks)}: ${JSON.stringify(comparison)}`);
  check(comparison.ticks >= 10, `compact and raw pages share ${comparison.ticks} ticks`);
  check(comparison.modelsEqual, 'model matrices are exact in compact frames');
  check(comparison.modelMoves >= comparison.ticks / 2,
        `the model matrix travels in ${comparison.modelMoves} of ${comparison.ticks} compared ticks`);
  // 1.001: float32 rounding of the skinning itself on top of the bound.
  check(comparison.maxRatio <= 1.001, `skinned-vertex error / (1e-4 H) = ${comparison.maxRatio.toFixed(3)} <= 1`);
  check(comparison.maxAbs > 0, 'compact palettes are a different path than raw (not bitwise identical)');

  // --- compact palettes against the C++ client's decode of the same ticks ------------------
  await compact.evaluate(() => { posecast.holdHistory = false; });
  const probeFrames = await runProbe(5);
  const pageFrames = await compact.evaluate((wanted) => wanted.map(([id, tick]) => posecast.palette(id, tick)),
                                            probeFrames.map((f) => [f.entity, f.tick]));
  const cpp = { ticks: 0, maxRatio: 0, worstJoint: -1, modelsEqual: true, sizesEqual: true, modelMoves: 0 };
  const lastProbeModel = new Map();
  let sample = null;
  probeFrames.forEach((cf, i) => {
    const pf = pageFrames[i];
    const geo = geometries.get(cf.entity);
    if (!pf || !geo) return;
    if (pf.palette.length !== cf.palette.length || cf.palette.length !== 12 * geo.influenced.length) {
      cpp.sizesEqual = false;
      return;
    }
    const r = comparePalettes(geo, cf, pf);
    if (!r.modelEqual) cpp.modelsEqual = false;
    const last = lastProbeModel.get(cf.entity);
    if (last && last.some((v, k) => !Object.is(v, cf.model[k]))) cpp.modelMoves++;
    lastProbeModel.set(cf.entity, cf.model);
    if (r.ratio > cpp.maxRatio) { cpp.maxRatio = r.ratio; cpp.worstJoint = r.joint; }
    cpp.ticks++;
    sample ??= { geo, cf, pf };
  });
  const probeTicks = probeFrames.map((f) => f.tick);
  console.log(`C++ client comparison: probe ${span(probeTicks)}: ${JSON.stringify(cpp)}`);
  check(cpp.ticks >= 30, `the page and the C++ client decoded ${cpp.ticks} common compact ticks`);
  check(cpp.sizesEqual, 'palettes have one matrix per rig joint on both sides');
  check(cpp.modelsEqual, 'model matrices equal the C++ client\'s exactly');
  check(cpp.modelMoves >= cpp.ticks / 2, `the model matrix travels in ${cpp.modelMoves} of ${cpp.ticks} ticks compared with the C++ client`);
  check(cpp.maxRatio <= 1, `per-matrix world error page vs C++ / (1e-4 H) = ${cpp.maxRatio.toExponential(2)} <= 1`);
  // The comparator itself: a palette moved past the bound on one joint is caught, one moved
  // within it is not.
  if (sample) {
    const { geo, cf, pf } = sample;
    const j = geo.influenced.findIndex((v) => v.length > 0);
    for (const kind of ['translation', 'linear']) {
      const over = comparePalettes(geo, cf, perturb(geo, pf, j, 1.5, kind));
      const under = comparePalettes(geo, cf, perturb(geo, pf, j, 0.5, kind));
      check(over.ratio > 1 && over.joint === j && under.ratio <= 1,
            `comparator: joint ${j} ${kind} moved 1.5x the bound fails (${over.ratio.toFixed(3)}), 0.5x passes (${under.ratio.toFixed(3)})`);
    }
  }

  // --- the picture: the character where its CPU-skinned vertices project -----------------
  const picture = await compact.evaluate(async () => {
    const { skinVertices, kBackground } = await import('./render.js');
    const frozen = posecast.freeze();
    await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
    const canvas = document.getElementById('view');
    const vp = posecast.renderer.viewProj;
    const expected = { x0: Infinity, y0: Infinity, x1: -Infinity, y1: -Infinity };
    for (const e of frozen) {
      for (const p of e.rig.mesh.primitives) {
        const world = skinVertices(p, e.palette, e.model, e.morph);
        for (let v = 0; v < p.count; ++v) {
          const [x, y, z] = [world[3 * v], world[3 * v + 1], world[3 * v + 2]];
          const cx = vp[0] * x + vp[4] * y + vp[8] * z + vp[12];
          const cy = vp[1] * x + vp[5] * y + vp[9] * z + vp[13];
          const cw = vp[3] * x + vp[7] * y + vp[11] * z + vp[15];
          const px = ((cx / cw) * 0.5 + 0.5) * canvas.width;
          const py = (0.5 - (cy / cw) * 0.5) * canvas.height;
          expected.x0 = Math.min(expected.x0, px); expected.x1 = Math.max(expected.x1, px);
          expected.y0 = Math.min(expected.y0, py); expected.y1 = Math.max(expected.y1, py);
        }
      }
    }
    const c2 = document.createElement('canvas');
    c2.width = canvas.width; c2.height = canvas.height;
    const ctx = c2.getContext('2d');
    ctx.drawImage(canvas, 0, 0);
    const data = ctx.getImageData(0, 0, c2.width, c2.height).data;
    const got = { x0: Infinity, y0: Infinity, x1: -Infinity, y1: -Infinity, count: 0, inside: 0, corner: [...data.slice(0, 3)] };
    for (let y = 0; y < c2.height; ++y) for (let x = 0; x < c2.width; ++x) {
      const i = 4 * (y * c2.width + x);
      const diff = Math.abs(data[i] - kBackground[0]) + Math.abs(data[i + 1] - kBackground[1]) + Math.abs(data[i + 2] - kBackground[2]);
      if (diff <= 6) continue;
      got.count++;
      got.x0 = Math.min(got.x0, x); got.x1 = Math.max(got.x1, x + 1);
      got.y0 = Math.min(got.y0, y); got.y1 = Math.max(got.y1, y + 1);
      if (x >= expected.x0 - 2 && x <= expected.x1 + 2 && y >= expected.y0 - 2 && y <= expected.y1 + 2) got.inside++;
    }
    return { expected, got, width: c2.width, height: c2.height, background: kBackground };
  });
  console.log(`picture: ${JSON.stringify(picture)}`);
  const { expected, got } = picture;
  check(got.corner.every((v, k) => Math.abs(v - picture.background[k]) <= 2), 'uniform background in the corner');
  check(got.count > 500, `${got.count} non-background pixels`);
  check(got.inside === got.count, 'every non-background pixel lies in the projected skinned-vertex box');
  const near = (a, b) => Math.abs(a - b) <= 3;
  check(near(got.x0, expected.x0) && near(got.x1, expected.x1) && near(got.y0, expected.y0) && near(got.y1, expected.y1),
        'silhouette box matches the CPU-skinned projection within 3 px');
  check(expected.x1 - expected.x0 > 40 && expected.y1 - expected.y0 > 100, 'the character fills a good part of the view');
  if (screenshotPath) await compact.screenshot({ path: screenshotPath });
  await compact.evaluate(() => { posecast.frozen = null; });

  // --- gamepad: controller with the token, silent without ---------------------------------
  // A fake pad through the Gamepad API (navigator.getGamepads + gamepadconnected), and a record
  // of the message types the page sends.
  const fakePad = () => {
    const pad = {
      id: 'posecast test pad', index: 0, connected: true, mapping: 'standard', timestamp: 0,
      axes: [0, -0.55, 0, 0], buttons: Array.from({ length: 17 }, () => ({ pressed: false, touched: false, value: 0 })),
    };
    window.testPad = pad;
    Object.defineProperty(navigator, 'getGamepads', { configurable: true, value: () => [pad, null, null, null] });
    window.sentTypes = [];
    const send = WebSocket.prototype.send;
    WebSocket.prototype.send = function (data) {
      window.sentTypes.push(new Uint8Array(data.buffer ?? data, data.byteOffset ?? 0, 1)[0]);
      return send.call(this, data);
    };
    window.addEventListener('load', () => {
      const e = new Event('gamepadconnected');
      e.gamepad = pad;
      window.dispatchEvent(e);
    });
  };
  const kSetParameter = 30, kFireTrigger = 31;
  const viewerPad = await open('', fakePad);
  await viewerPad.waitForTimeout(1000);
  const silent = await viewerPad.evaluate(() => ({ role: posecast.hello.role, gamepad: posecast.gamepad, sent: [...new Set(sentTypes)], control: posecast.control }));
  check(silent.role === 1, 'a page without a token is a viewer');
  check(silent.gamepad === 'posecast test pad', `the page sees the gamepad (${silent.gamepad})`);
  check(!silent.sent.includes(kSetParameter) && !silent.sent.includes(kFireTrigger) && silent.control.sent === 0,
        `without a token the page sends no control messages (sent types ${JSON.stringify(silent.sent)})`);
  check(!/wander_stopped/.test(daemonLog), 'no controller has taken over the demo entity yet');
  await viewerPad.close();

  const controller = await open(`?token=${encodeURIComponent(addresses.token)}`, fakePad);
  check(await controller.evaluate(() => posecast.hello.role === 2), 'a page given ?token= is granted the controller role');
  gamepadSpeed = 4.4;
  // Stick at -0.55: speed 4.4 (the page's mapping), a value the demo's wander never holds exactly.
  await controller.waitForFunction(() => posecast.control.ok >= 1, null, { timeout: 10000 }).catch(() => {});
  const afterStick = await controller.evaluate(() => ({ control: { ...posecast.control }, sent: [...sentTypes], errors: posecast.errors }));
  check(afterStick.control.ok >= 1 && afterStick.sent.includes(kSetParameter) && afterStick.errors.length === 0,
        `stick: SetParameter sent and answered Ok ${JSON.stringify(afterStick.control)} ${JSON.stringify(afterStick.errors)}`);
  await waitFor(() => /wander_stopped id=\d+ reason=controller_set/.test(daemonLog), 5000);
  check(/wander_stopped id=\d+ reason=controller_set/.test(daemonLog), 'the daemon hands the entity to the controller (wander_stopped in its log)');
  await controller.evaluate(() => { testPad.buttons[0] = { pressed: true, touched: true, value: 1 }; });
  await controller.waitForFunction((n) => posecast.control.ok > n, afterStick.control.ok, { timeout: 10000 }).catch(() => {});
  const afterButton = await controller.evaluate(() => ({ control: { ...posecast.control }, sent: [...sentTypes], errors: posecast.errors }));
  check(afterButton.control.ok === afterStick.control.ok + 1 && afterButton.sent.includes(kFireTrigger) && afterButton.errors.length === 0,
        `button 0: FireTrigger sent once and answered Ok ${JSON.stringify(afterButton.control)}`);
  await controller.close();

  // --- malformed WebSocket input closes that connection only ------------------------------
  const tickBefore = await compact.evaluate(() => posecast.lastFrame.tick);
  const closes = await raw.evaluate(async () => {
    const hello = new Uint8Array([1, 1, 0, 1, 0, 1, 0, 0, 4, 0, 0x74, 0x65, 0x73, 0x74]);
    const attempt = (send) => new Promise((resolve) => {
      const ws = new WebSocket(`ws://${location.host}/ws`);
      ws.binaryType = 'arraybuffer';
      let answered = false;
      const timer = setTimeout(() => resolve({ closed: false }), 5000);
      ws.onmessage = () => { answered = true; };
      ws.onopen = () => send(ws);
      ws.onclose = (e) => { clearTimeout(timer); resolve({ closed: true, code: e.code, answered }); };
    });
    return {
      text: await attempt((ws) => { ws.send(hello); ws.send('not binary'); }),
      unknownType: await attempt((ws) => { ws.send(hello); ws.send(new Uint8Array([0xee, 1, 2])); }),
      beforeHello: await attempt((ws) => ws.send(new Uint8Array([40, 0, 0, 0, 0]))),
      empty: await attempt((ws) => { ws.send(hello); ws.send(new Uint8Array(0)); }),
      oversized: await attempt((ws) => { ws.send(hello); ws.send(new Uint8Array((1 << 20) + 1)); }),
    };
  });
  for (const [name, result] of Object.entries(closes)) check(result.closed, `malformed (${name}) closes its connection: ${JSON.stringify(result)}`);
  // Broken framing below the message layer: an unmasked client frame and a bad opcode.
  for (const [name, frame] of [['unmasked frame', Buffer.from([0x82, 0x03, 1, 2, 3])], ['reserved opcode', Buffer.from([0x83, 0x80, 0, 0, 0, 0])]]) {
    const closed = await rawSocketCloses(frame);
    check(closed, `WebSocket framing error (${name}) closes its connection`);
  }
  await compact.waitForTimeout(500);
  const after = await compact.evaluate(() => ({ tick: posecast.lastFrame.tick, closed: posecast.closed, rawClosed: null }));
  const rawAfter = await raw.evaluate(() => ({ tick: posecast.lastFrame.tick, closed: posecast.closed }));
  check(after.closed === null && after.tick > tickBefore, `the other page keeps streaming (tick ${tickBefore} -> ${after.tick})`);
  check(rawAfter.closed === null, 'the page that sent the bad messages on other sockets keeps its own stream');
  check(daemonExit === null, 'posecastd is still running');
}

// After shutdown: the state directory holds the speed the gamepad set, and the wander is off.
function checkSavedSpeed() {
  let state;
  try {
    state = JSON.parse(readFileSync(path.join(stateDir, 'state.json'), 'utf8'));
  } catch (e) {
    check(false, `state.json readable after shutdown: ${e.message}`);
    return;
  }
  const demo = state.entities?.[0];
  const speed = demo?.params?.speed;
  check(typeof speed === 'number' && Math.abs(speed - gamepadSpeed) < 1e-5 && demo.wander === false,
        `the daemon's entity parameter is the gamepad's: speed ${speed} (want ${gamepadSpeed}), wander ${demo?.wander}`);
}

async function waitFor(condition, ms) {
  for (const end = Date.now() + ms; !condition() && Date.now() < end;) await new Promise((r) => setTimeout(r, 50));
}

// The C++ client's decode: web_palette_probe on the daemon's TCP port for `seconds`; its JSON
// lines as objects.
function runProbe(seconds) {
  return new Promise((resolve, reject) => {
    const child = spawn(probe, [`127.0.0.1:${addresses.tcp}`, String(seconds)], { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '', err = '';
    child.stdout.on('data', (c) => { out += c; });
    child.stderr.on('data', (c) => { err += c; });
    child.on('exit', (code) => {
      if (code !== 0) { reject(new Error(`web_palette_probe exited ${code}: ${err}`)); return; }
      console.log(err.trim());
      resolve(out.split('\n').filter((l) => l).map((l) => JSON.parse(l)));
    });
  });
}

// Upgrades a plain TCP socket to WebSocket by hand, then sends `frame`; true when the server
// closes the connection within 5 s.
function rawSocketCloses(frame) {
  return new Promise((resolve) => {
    const socket = net.connect(addresses.http, '127.0.0.1');
    let upgraded = false;
    const timer = setTimeout(() => { socket.destroy(); resolve(false); }, 5000);
    socket.on('connect', () => socket.write('GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n' +
        'Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n'));
    socket.on('data', (data) => {
      if (!upgraded && data.toString('latin1').startsWith('HTTP/1.1 101')) {
        upgraded = true;
        socket.write(frame);
      }
    });
    socket.on('error', () => {});
    socket.on('close', () => { clearTimeout(timer); resolve(upgraded); });
  });
}
