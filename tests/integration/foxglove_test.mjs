// The gateway's Foxglove WebSocket endpoint end to end (docs/gateway.md "Foxglove"),
// with the real client libraries Foxglove Studio is built on: the real system
// (`tessera fusion`, `tessera gateway` and one simulated laser on a DDS domain of
// this run), FoxgloveClient (@foxglove/ws-protocol) over the `ws` package, the
// schemas parsed by @foxglove/rosmsg and the CDR decoded by
// @foxglove/rosmsg2-serialization's MessageReader. Checks the subprotocol (and that
// a handshake without it is refused), the advertised channels, that /map_updates
// and /tessera/sensor_status decode while the laser runs, and, once the laser has
// stopped and the map is still, that /map holds exactly the cells of /map.pgm
// (and the geometry of /map.yaml).
//
// Usage: node foxglove_test.mjs --tessera BIN --web-dir DIR --out-dir DIR
//   DIR: <build>/gateway/web, where the build ran npm ci (node_modules).
// Exit: 0 all passed, 1 a check failed, 2 bad usage.
import { spawn } from "node:child_process";
import fs from "node:fs";
import path from "node:path";
import { createRequire } from "node:module";

const kDeadlineMs = 90000;  // everything, start to stop

function parseArgs(argv) {
  const a = {};
  for (let i = 0; i < argv.length; i += 2) {
    const k = argv[i].replace(/^--/, "").replace(/-(.)/g, (_, c) => c.toUpperCase());
    if (argv[i + 1] === undefined) throw new Error(`${argv[i]} needs a value`);
    a[k] = argv[i + 1];
  }
  for (const [k, flag] of [["tessera", "--tessera"], ["webDir", "--web-dir"], ["outDir", "--out-dir"]]) {
    if (!a[k]) throw new Error(`${flag} is required`);
  }
  return a;
}

let args;
try {
  args = parseArgs(process.argv.slice(2));
} catch (e) {
  console.error(`foxglove_test: ${e.message}\nusage: node foxglove_test.mjs --tessera BIN --web-dir DIR --out-dir DIR`);
  process.exit(2);
}
// The packages from gateway/web/package.json, as the build's npm ci installed them.
const require = createRequire(path.resolve(args.webDir, "package.json"));
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parse: parseMsgDef } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const WebSocket = require("ws");

const started = Date.now();
const remaining = () => Math.max(1000, kDeadlineMs - (Date.now() - started));
const log = (m) => console.log(`[${((Date.now() - started) / 1000).toFixed(1)} s] ${m}`);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const results = [];
function check(name, ok, detail = "") {
  results.push({ name, ok });
  console.log(`${ok ? "PASS" : "FAIL"} ${name}${detail ? `: ${detail}` : ""}`);
  return ok;
}

// One tessera process, its output kept for the report; stopped with SIGTERM, then
// SIGKILL after 15 s.
class Proc {
  constructor(name, bin, argv) {
    this.name = name;
    this.out = "";
    this.err = "";
    this.exited = null;
    this.exitPromise = new Promise((resolve) => { this.resolveExit = resolve; });
    this.proc = spawn(bin, argv, { stdio: ["ignore", "pipe", "pipe"] });
    this.proc.on("error", (e) => {
      this.err += `\ncannot run ${bin}: ${e.message}`;
      this.exited = 127;
      this.resolveExit(127);
    });
    this.proc.stdout.on("data", (d) => { this.out += d; });
    this.proc.stderr.on("data", (d) => { this.err += d; });
    this.proc.on("exit", (code, sig) => {
      this.exited = code ?? 128;
      if (sig) this.err += `\n(killed by ${sig})`;
      this.resolveExit(this.exited);
    });
  }
  async stop() {
    if (this.exited === null) {
      this.proc.kill("SIGTERM");
      const t = setTimeout(() => { if (this.exited === null) this.proc.kill("SIGKILL"); }, 15000);
      await this.exitPromise;
      clearTimeout(t);
    }
    fs.writeFileSync(path.join(args.outDir, `foxglove_${this.name}.out`), this.out);
    fs.writeFileSync(path.join(args.outDir, `foxglove_${this.name}.err`), this.err);
    return this.exited;
  }
}

async function until(cond, ms) {
  const end = Date.now() + Math.min(ms, remaining());
  for (;;) {
    if (await cond()) return true;
    if (Date.now() >= end) return false;
    await sleep(200);
  }
}

// Binary PGM (P5): width, height and the pixels, row 0 north.
function parsePgm(buf) {
  let pos = 0;
  const tokens = [];
  while (tokens.length < 4) {
    while (pos < buf.length && /\s/.test(String.fromCharCode(buf[pos]))) pos++;
    if (buf[pos] === 0x23) {  // '#': a comment to the end of the line
      while (pos < buf.length && buf[pos] !== 0x0a) pos++;
      continue;
    }
    let t = "";
    while (pos < buf.length && !/\s/.test(String.fromCharCode(buf[pos]))) t += String.fromCharCode(buf[pos++]);
    tokens.push(t);
  }
  pos++;  // the one whitespace byte after maxval
  if (tokens[0] !== "P5" || tokens[3] !== "255") throw new Error(`not a P5 pgm of maxval 255: ${tokens.join(" ")}`);
  const width = +tokens[1], height = +tokens[2];
  return { width, height, pixels: buf.subarray(pos, pos + width * height) };
}

// The pgm read as map_server reads the trinary pair, in ROS's row order (row 0 south).
function pgmAsOccupancy(pgm) {
  const out = new Int8Array(pgm.width * pgm.height);
  for (let row = 0; row < pgm.height; row++) {
    for (let x = 0; x < pgm.width; x++) {
      const px = pgm.pixels[(pgm.height - 1 - row) * pgm.width + x];
      out[row * pgm.width + x] = px === 0 ? 100 : px === 254 ? 0 : -1;
    }
  }
  return out;
}

async function fetchBytes(url) {
  const r = await fetch(url);
  if (r.status !== 200) throw new Error(`${url}: HTTP ${r.status}`);
  return { version: r.headers.get("x-map-version"), body: Buffer.from(await r.arrayBuffer()) };
}

async function mapVersion(base) {
  const r = await fetch(`${base}/api/status`);
  const j = await r.json();
  return j.map.version;
}

// A FoxgloveClient on `url`; resolves once it has the advertised channels.
function connect(url) {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  const state = { ws, client, serverInfo: null, channels: [], statuses: [], messages: [], errors: [] };
  client.on("serverInfo", (i) => { state.serverInfo = i; });
  client.on("status", (s) => state.statuses.push(s));
  client.on("error", (e) => state.errors.push(`${e}`));
  client.on("message", (m) => state.messages.push({ ...m, at: Date.now() }));
  return new Promise((resolve, reject) => {
    const t = setTimeout(() => reject(new Error(`no advertise from ${url} in 10 s`)), 10000);
    client.on("advertise", (ch) => {
      state.channels.push(...ch);
      clearTimeout(t);
      resolve(state);
    });
    client.on("close", () => reject(new Error(`${url} closed before advertise`)));
  });
}

// A plain WebSocket without the subprotocol: the HTTP status that refuses it.
function refusedStatus(url) {
  return new Promise((resolve) => {
    const ws = new WebSocket(url);
    ws.on("unexpected-response", (_req, res) => { resolve(res.statusCode); ws.terminate(); });
    ws.on("open", () => { resolve("open"); ws.close(); });
    ws.on("error", () => resolve("error"));
  });
}

async function waitMessage(state, subscriptionId, after, ms) {
  let found = null;
  await until(() => {
    found = state.messages.find((m) => m.subscriptionId === subscriptionId && m.at >= after) ?? null;
    return found !== null;
  }, ms);
  return found;
}

const bytesOf = (dv) => new Uint8Array(dv.buffer, dv.byteOffset, dv.byteLength);

async function main() {
  fs.mkdirSync(args.outDir, { recursive: true });
  // A DDS domain of this run in 215..232, which the C++ tests never claim
  // (tests/support/TestIds.h), apart from viewer_test.mjs's for the same pid.
  const domain = 215 + ((process.pid + 9) % 18);
  const dds = ["--domain", `${domain}`];
  log(`DDS domain ${domain}`);
  const procs = [];
  const fusion = new Proc("fusion", args.tessera, ["fusion", ...dds]);
  procs.push(fusion);
  const gateway = new Proc("gateway", args.tessera, ["gateway", "--port", "0", ...dds]);
  procs.push(gateway);
  let laser = null;
  const clients = [];
  try {
    let base = null;
    await until(() => {
      const m = /^http:\/\/127\.0\.0\.1:(\d+)\/$/m.exec(gateway.out);
      if (m) base = `http://127.0.0.1:${m[1]}`;
      return base !== null || gateway.exited !== null;
    }, 20000);
    if (!check("the gateway prints its URL", base !== null, base ?? `stderr:\n${gateway.err}`)) return;
    laser = new Proc("laser", args.tessera, ["laser", "--source", "sim", "--corner", "0", "--sensor-id", "sick-front-left", ...dds]);
    procs.push(laser);
    const fox = `${base.replace("http", "ws")}/foxglove`;

    check("a handshake without the subprotocol is refused with 400", (await refusedStatus(fox)) === 400);

    const a = await connect(fox);
    clients.push(a);
    check("the subprotocol is negotiated", a.ws.protocol === FoxgloveClient.SUPPORTED_SUBPROTOCOL, `"${a.ws.protocol}"`);
    check("serverInfo first", a.serverInfo !== null && Array.isArray(a.serverInfo.capabilities),
          JSON.stringify(a.serverInfo));
    const byTopic = Object.fromEntries(a.channels.map((c) => [c.topic, c]));
    const want = {
      "/map": ["cdr", "nav_msgs/msg/OccupancyGrid", "ros2msg"],
      "/map_updates": ["cdr", "map_msgs/msg/OccupancyGridUpdate", "ros2msg"],
      "/tessera/sensor_status": ["json", null, "jsonschema"],
      "/tf": ["cdr", "tf2_msgs/msg/TFMessage", "ros2msg"],
    };
    const chOk = Object.entries(want).every(([t, [enc, name, senc]]) =>
      byTopic[t] && byTopic[t].encoding === enc && (name === null || byTopic[t].schemaName === name) &&
      byTopic[t].schemaEncoding === senc);
    if (!check("the four channels are advertised", chOk && a.channels.length === 4,
               a.channels.map((c) => `${c.id} ${c.topic} ${c.encoding} ${c.schemaName} ${c.schemaEncoding}`).join("; "))) return;

    const mapReader = new MessageReader(parseMsgDef(byTopic["/map"].schema, { ros2: true }));
    const updateReader = new MessageReader(parseMsgDef(byTopic["/map_updates"].schema, { ros2: true }));
    const tfReader = new MessageReader(parseMsgDef(byTopic["/tf"].schema, { ros2: true }));

    const t0 = Date.now();
    const subMap = a.client.subscribe(byTopic["/map"].id);
    const subUpd = a.client.subscribe(byTopic["/map_updates"].id);
    const subSensors = a.client.subscribe(byTopic["/tessera/sensor_status"].id);
    const subTf = a.client.subscribe(byTopic["/tf"].id);

    const first = await waitMessage(a, subMap, t0, 10000);
    let firstGrid = null;
    if (first) firstGrid = mapReader.readMessage(bytesOf(first.data));
    check("a /map message arrives at once and decodes", firstGrid !== null && firstGrid.info.width >= 1,
          firstGrid ? `${firstGrid.info.width} x ${firstGrid.info.height}, frame "${firstGrid.header.frame_id}"` : "none");

    // Live: the laser fills the map, so updates flow.
    let update = null;
    await until(() => {
      for (const m of a.messages.filter((x) => x.subscriptionId === subUpd)) {
        const u = updateReader.readMessage(bytesOf(m.data));
        if (u.width > 0 && u.height > 0 && u.data.length === u.width * u.height) {
          update = u;
          return true;
        }
      }
      return false;
    }, 30000);
    check("a /map_updates message decodes (an OccupancyGridUpdate of width x height cells)", update !== null,
          update ? `x ${update.x} y ${update.y} ${update.width} x ${update.height}` : "none in 30 s");

    let sensors = null;
    await until(() => {
      for (const m of a.messages.filter((x) => x.subscriptionId === subSensors)) {
        const j = JSON.parse(new TextDecoder().decode(bytesOf(m.data)));
        if (Array.isArray(j.sensors) && j.sensors.some((s) => s.sensor_id === "sick-front-left")) {
          sensors = j;
          return true;
        }
      }
      return false;
    }, 20000);
    check("/tessera/sensor_status names the laser", sensors !== null,
          sensors ? sensors.sensors.map((s) => s.sensor_id).join(", ") : "not in 20 s");

    // /tf: map -> vehicle/<id> -> sensor/sick-front-left, a unit quaternion about z.
    let tf = null;
    await until(() => {
      for (const m of a.messages.filter((x) => x.subscriptionId === subTf)) {
        const t = tfReader.readMessage(bytesOf(m.data));
        const sensor = t.transforms.find((x) => x.child_frame_id === "sensor/sick-front-left");
        const vehicle = sensor && t.transforms.find((x) => x.child_frame_id === sensor.header.frame_id);
        if (vehicle && vehicle.header.frame_id === "map") {
          tf = { sensor, vehicle };
          return true;
        }
      }
      return false;
    }, 20000);
    const q = tf ? tf.vehicle.transform.rotation : null;
    check("/tf decodes: map -> vehicle -> the laser's frame", tf !== null &&
          Math.abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1) < 1e-9 && q.x === 0 && q.y === 0,
          tf ? `${tf.vehicle.child_frame_id} at (${tf.vehicle.transform.translation.x.toFixed(2)}, ` +
               `${tf.vehicle.transform.translation.y.toFixed(2)}), sensor at (${tf.sensor.transform.translation.x.toFixed(2)}, ` +
               `${tf.sensor.transform.translation.y.toFixed(2)}) in it` : "not in 20 s");

    // Still: stop the laser and wait for a map version that holds for 2 s.
    await laser.stop();
    let last = -1, since = Date.now();
    const still = await until(async () => {
      const v = await mapVersion(base);
      if (v !== last) { last = v; since = Date.now(); }
      return Date.now() - since >= 2000;
    }, 30000);
    check("the map stops changing once the laser has stopped", still, `version ${last}`);

    // A new subscriber gets the whole map at once; /map.pgm and /map.yaml of the
    // same version are what it must hold.
    const b = await connect(fox);
    clients.push(b);
    const t1 = Date.now();
    const bMap = b.client.subscribe(b.channels.find((c) => c.topic === "/map").id);
    const msg = await waitMessage(b, bMap, t1, 10000);
    const pgmRes = await fetchBytes(`${base}/map.pgm`);
    const yaml = (await fetchBytes(`${base}/map.yaml`)).body.toString();
    if (!check("a new subscriber gets /map at once", msg !== null)) return;
    const grid = mapReader.readMessage(bytesOf(msg.data));
    const pgm = parsePgm(pgmRes.body);
    const expected = pgmAsOccupancy(pgm);
    const origin = /origin: \[([-\d.e+]+), ([-\d.e+]+),/.exec(yaml);
    const resolution = +/resolution: ([-\d.e+]+)/.exec(yaml)[1];
    check("the payload starts with the CDR little-endian encapsulation 00 01 00 00",
          [...bytesOf(msg.data).subarray(0, 4)].join(",") === "0,1,0,0");
    check("/map has /map.yaml's geometry",
          grid.info.width === pgm.width && grid.info.height === pgm.height &&
          Math.abs(grid.info.resolution - resolution) < 1e-6 &&
          Math.abs(grid.info.origin.position.x - +origin[1]) < 1e-6 &&
          Math.abs(grid.info.origin.position.y - +origin[2]) < 1e-6 && grid.info.origin.orientation.w === 1,
          `map ${grid.info.width} x ${grid.info.height} @ ${grid.info.resolution} origin ` +
          `(${grid.info.origin.position.x}, ${grid.info.origin.position.y}); pgm ${pgm.width} x ${pgm.height}, yaml ` +
          `${resolution} (${origin && origin[1]}, ${origin && origin[2]}); pgm version ${pgmRes.version}`);
    let differ = 0, known = 0;
    for (let i = 0; i < expected.length; i++) {
      if (grid.data[i] !== expected[i]) differ++;
      if (expected[i] !== -1) known++;
    }
    check("/map holds exactly /map.pgm's cells (-1 unknown, 0 free, 100 occupied)",
          grid.data.length === expected.length && differ === 0 && known > 0,
          `${grid.data.length} cells, ${known} known in the pgm, ${differ} differ`);
    check("no protocol errors on the client", a.errors.length === 0 && b.errors.length === 0 &&
          [...a.statuses, ...b.statuses].every((s) => s.level !== 2),
          [...a.errors, ...b.errors, ...a.statuses.map((s) => s.message)].join(" | "));
  } finally {
    for (const c of clients) c.client.close();
    const codes = [];
    // The laser first, then fusion, the gateway last, as `tessera demo` stops them.
    for (const p of [laser, fusion, gateway]) if (p) codes.push(`${p.name} ${await p.stop()}`);
    check("the processes stop cleanly", codes.every((c) => c.endsWith(" 0")),
          `${codes.join(", ")}; logs in ${args.outDir}/foxglove_*.{out,err}`);
  }
}

main().catch((e) => check("no exception in the test", false, e.stack || `${e}`)).finally(() => {
  const failed = results.filter((r) => !r.ok).length;
  console.log(`${results.length - failed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
});
