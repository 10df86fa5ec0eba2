// Browser client test: a test posecastd with --http, headless Chromium (Debian `chromium`)
// driven by playwright-core. Checks: static files and path rules; the page connects by itself,
// decodes frames and sets its title; the compact palettes it decodes match the server's exact
// (raw) palettes for the same ticks within the compact encoding's bound (PROTOCOL.md §7.6,
// measured on skinned vertices); the picture shows the character where its CPU-skinned vertices
// project; malformed WebSocket input closes that connection only.
// usage: node web_test.mjs POSECASTD [SCREENSHOT.png]
// Exit 0 pass, 1 fail, 77 skipped (chromium/node modules missing and CI is not "true").
import { spawn } from 'node:child_process';
import { existsSync } from 'node:fs';
import { createRequire } from 'node:module';
import net from 'node:net';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const [posecastd, screenshotPath] = process.argv.slice(2);
const chromiumPath = '/usr/bin/chromium';
const ci = process.env.CI === 'true';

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
if (!posecastd || !existsSync(posecastd)) {
  console.error(`web_test: posecastd not found at '${posecastd}'`);
  process.exit(1);
}

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures++;
}

// --- the daemon ---------------------------------------------------------------------------
const daemon = spawn(posecastd, ['--listen', '127.0.0.1:0', '--http', '127.0.0.1:0'], { stdio: ['ignore', 'ignore', 'pipe'] });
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
  const open = async (query) => {
    const page = await browser.newPage({ viewport: { width: 480, height: 360 } });
    page.on('pageerror', (e) => console.error('page error:', e.message));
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

  // --- compact palettes against the server's exact ones ----------------------------------
  // Both pages keep their last 600 frames (10 s); read them at the same moment.
  const [rawHistory] = await Promise.all([raw.evaluate(() => [...posecast.history.values()]),
                                          compact.evaluate(() => { posecast.holdHistory = true; })]);
  const comparison = await compact.evaluate(async (rawFrames) => {
    const { skinVertices } = await import('./render.js');
    const results = { ticks: 0, maxRatio: 0, modelsEqual: true, maxAbs: 0 };
    for (const rf of rawFrames) {
      const cf = posecast.history.get(rf.tick);
      if (!cf) continue;
      for (const re of rf.entities) {
        const ce = cf.entities.find((e) => e.id === re.id);
        if (!ce) continue;
        const rig = [...posecast.entities.values()].find((e) => e.id === re.id).rig;
        const glb = rig.mesh;
        // H: diagonal of the rest-pose world box (mesh node's world matrix at rest).
        const w = glb.meshWorld;
        const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
        let meshScale = 0;
        for (let c = 0; c < 3; ++c) meshScale = Math.max(meshScale, Math.hypot(w[4 * c], w[4 * c + 1], w[4 * c + 2]));
        for (const p of glb.primitives) for (let v = 0; v < p.count; ++v) {
          const [x, y, z] = [p.position[3 * v], p.position[3 * v + 1], p.position[3 * v + 2]];
          for (let k = 0; k < 3; ++k) {
            const q = w[k] * x + w[4 + k] * y + w[8 + k] * z + w[12 + k];
            min[k] = Math.min(min[k], q); max[k] = Math.max(max[k], q);
          }
        }
        const H = Math.hypot(...max.map((v, k) => v - min[k]));
        let modelScale = 0;
        for (let c = 0; c < 3; ++c) modelScale = Math.max(modelScale, Math.hypot(re.model[3 * c], re.model[3 * c + 1], re.model[3 * c + 2]));
        const placementScale = modelScale / meshScale;
        if (re.model.some((v, k) => v !== ce.model[k])) results.modelsEqual = false;
        const morph = [];
        for (const p of glb.primitives) {
          const a = skinVertices(p, new Float64Array(re.palette), re.model, morph);
          const b = skinVertices(p, new Float64Array(ce.palette), ce.model, morph);
          for (let v = 0; v < p.count; ++v) {
            const d = Math.hypot(a[3 * v] - b[3 * v], a[3 * v + 1] - b[3 * v + 1], a[3 * v + 2] - b[3 * v + 2]);
            results.maxRatio = Math.max(results.maxRatio, d / (1e-4 * H * placementScale));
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
  // 1.001: float32 rounding of the skinning itself on top of the bound.
  check(comparison.maxRatio <= 1.001, `skinned-vertex error / (1e-4 H) = ${comparison.maxRatio.toFixed(3)} <= 1`);
  check(comparison.maxAbs > 0, 'compact palettes are a different path than raw (not bitwise identical)');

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

  // --- controller role with the token ------------------------------------------------------
  const controller = await open(`?token=${encodeURIComponent(addresses.token)}`);
  check(await controller.evaluate(() => posecast.hello.role === 2), 'a page given ?token= is granted the controller role');
  const viewerRole = await compact.evaluate(() => posecast.hello.role);
  check(viewerRole === 1, 'a page without a token is a viewer');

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
