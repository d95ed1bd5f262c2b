// The viewer end to end (docs/viewer.md): the real system (`tessera demo`: fusion,
// gateway and four simulated lasers on a DDS domain of its own) and the page in
// headless Chromium (Debian's /usr/bin/chromium driven by playwright-core from the
// viewer's package.json). Checks that the page loads without console errors, tiles
// with observed cells appear, a live "tiles" update arrives over /ws and is refetched,
// the sensor list shows the four lasers (each "last seen N s ago"), the page opens
// framed on the observed area, the car is drawn (one vehicle marker, four mounts and
// fields of view, a trail) and moves between two reads seconds apart, the view is in
// the URL's hash and a page opened on that URL shows the same view, the exports are
// offered, zooming reaches single cells (no tile request past the pyramid's max
// zoom) and the cursor read-out is in world metres, and the Fusion panel lists the one
// fusion live. Then a second demo with `--shards 2`: the Fusion panel lists both
// shards live, their fused counts grow, and the map's tiles appear. Saves screenshots
// (the overview, the vehicle, single cells, the sharded demo) and prints their paths.
//
// Usage: node viewer_test.mjs --tessera BIN --web-dir DIR --out PNG [--chromium PATH]
//   DIR: <build>/gateway/web, where the build ran npm ci (node_modules).
// Exit: 0 all passed, 1 a check failed, 77 skipped (no chromium), 2 bad usage.
import { spawn } from "node:child_process";
import fs from "node:fs";
import net from "node:net";
import path from "node:path";
import { createRequire } from "node:module";

const kSkip = 77;
const kUnknownRgb = [196, 214, 236];  // docs/tiles.md: never observed
// Under a sanitizer (tests/sanitizers/sanitizer_tests.sh sets TESSERA_SANITIZER) every
// process runs several times slower, and a loaded CI machine slower again: the waits
// for what the demo does (not for what the page does) stretch by this factor.
const kSlow = process.env.TESSERA_SANITIZER ? 2 : 1;
const kDeadlineMs = 60000 * kSlow;    // the first demo, its start to its screenshots
const kShardsDeadlineMs = 30000;      // the sharded demo, the same

function parseArgs(argv) {
  const a = { chromium: "/usr/bin/chromium" };
  for (let i = 0; i < argv.length; i += 2) {
    const k = argv[i].replace(/^--/, "").replace(/-(.)/g, (_, c) => c.toUpperCase());
    if (argv[i + 1] === undefined) throw new Error(`${argv[i]} needs a value`);
    a[k] = argv[i + 1];
  }
  for (const [k, flag] of [["tessera", "--tessera"], ["webDir", "--web-dir"], ["out", "--out"]]) {
    if (!a[k]) throw new Error(`${flag} is required`);
  }
  return a;
}

let args;
try {
  args = parseArgs(process.argv.slice(2));
} catch (e) {
  console.error(`viewer_test: ${e.message}\nusage: node viewer_test.mjs --tessera BIN --web-dir DIR --out PNG [--chromium PATH]`);
  process.exit(2);
}
if (!fs.existsSync(args.chromium)) {
  console.log(`SKIP: ${args.chromium} not found: install Debian's chromium package (bash deploy/install-deps.sh)`);
  process.exit(kSkip);
}
const require = createRequire(path.resolve(args.webDir, "package.json"));
const { chromium } = require("playwright-core");

const started = Date.now();
let deadline = started + kDeadlineMs;  // of the scenario running
const remaining = () => Math.max(1000, deadline - Date.now());
const log = (m) => console.log(`[${((Date.now() - started) / 1000).toFixed(1)} s] ${m}`);

const results = [];
function check(name, ok, detail = "") {
  results.push({ name, ok });
  console.log(`${ok ? "PASS" : "FAIL"} ${name}${detail ? `: ${detail}` : ""}`);
  return ok;
}

function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.once("error", reject);
    s.listen(0, "127.0.0.1", () => { const { port } = s.address(); s.close(() => resolve(port)); });
  });
}

// The demo: a child with its output kept for the report; stopped with SIGTERM (it
// stops its own children) and SIGKILL after 15 s. --duration bounds its life even
// if this script is killed. Its logs: LOGDIR/NAME.{out,err}.
class Demo {
  constructor(bin, port, domain, logDir, extraArgs = [], name = "viewer_demo") {
    this.out = "";
    this.err = "";
    this.exited = null;
    this.exitPromise = new Promise((resolve) => { this.resolveExit = resolve; });
    this.name = name;
    this.proc = spawn(bin, ["demo", "--port", `${port}`, "--domain", `${domain}`, "--duration", "120", ...extraArgs],
                      { stdio: ["ignore", "pipe", "pipe"] });
    this.proc.on("error", (e) => {  // could not start: no exit event follows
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
    this.logDir = logDir;
  }
  async waitFor(text, ms) {
    const end = Date.now() + ms;
    while (Date.now() < end && this.exited === null) {
      if (this.out.includes(text)) return true;
      await new Promise((r) => setTimeout(r, 100));
    }
    return this.out.includes(text);
  }
  async stop() {
    if (this.exited === null) {
      this.proc.kill("SIGTERM");
      const t = setTimeout(() => { if (this.exited === null) this.proc.kill("SIGKILL"); }, 15000);
      await this.exitPromise;
      clearTimeout(t);
    }
    fs.writeFileSync(path.join(this.logDir, `${this.name}.out`), this.out);
    fs.writeFileSync(path.join(this.logDir, `${this.name}.err`), this.err);
    return this.exited;
  }
}

// Polls cond() every 250 ms until it holds or ms (or the test's deadline) passed.
async function until(cond, ms) {
  const end = Date.now() + Math.min(ms, remaining());
  for (;;) {
    if (await cond()) return true;
    if (Date.now() >= end) return false;
    await new Promise((r) => setTimeout(r, 250));
  }
}

// Counts the pixels of each loaded tile image that are not "unknown" (read back
// through a canvas: same origin, so not tainted). Runs in the page.
function knownPixelsOfTiles(unknown) {
  const out = [];
  for (const img of document.querySelectorAll("img.leaflet-tile-loaded")) {
    if (!img.naturalWidth) continue;
    const c = document.createElement("canvas");
    c.width = img.naturalWidth;
    c.height = img.naturalHeight;
    const g = c.getContext("2d");
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let known = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] !== unknown[0] || d[i + 1] !== unknown[1] || d[i + 2] !== unknown[2]) known++;
    }
    out.push({ src: img.getAttribute("src"), known, size: c.width });
  }
  return out;
}

// The Fusion panel as the page shows it: each entry's label, state and counters.
function fusionPanel() {
  return [...document.querySelectorAll("#fusion .fusion-proc")].map((li, i) => ({
    label: li.querySelector(".label").textContent,
    state: li.dataset.state,
    stale: li.classList.contains("stale"),
    fusionId: li.dataset.fusionId,
    fused: (window.tesseraStats.fusion || [])[i]?.fused,
    text: li.textContent,
  }));
}

const launchBrowser = () => chromium.launch({
  executablePath: args.chromium,
  headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
});

async function main() {
  await singleFusion();
  // Under a sanitizer (tests/sanitizers/sanitizer_tests.sh sets TESSERA_SANITIZER) the
  // sharded scenario is left out: eight instrumented processes beside Chromium are
  // more than two cores carry, and what it adds is the page's panel, which no
  // sanitizer checks; sharded fusion itself runs under both (FusionShards.*).
  if (process.env.TESSERA_SANITIZER) {
    console.log(`SKIP the sharded scenario under the ${process.env.TESSERA_SANITIZER} sanitizer (the plain suite runs it)`);
    return;
  }
  await shardedFusion();
}

async function singleFusion() {
  const outPng = path.resolve(args.out);
  const outDir = path.dirname(outPng);
  fs.mkdirSync(outDir, { recursive: true });
  const cellsPng = outPng.replace(/\.png$/, "") + "_cells.png";
  const vehiclePng = outPng.replace(/\.png$/, "") + "_vehicle.png";
  for (const f of [outPng, cellsPng, vehiclePng]) fs.rmSync(f, { force: true });  // none from an earlier run
  const port = await freePort();
  // A DDS domain of this run in 215..232, which the C++ tests never claim
  // (tests/support/TestIds.h): apart from demos (0) and every other test, and with its
  // discovery port above the kernel's ephemeral range (tests/support/TestDomains.h).
  const domain = 215 + (process.pid % 18);
  log(`tessera demo on port ${port}, DDS domain ${domain}`);
  const demo = new Demo(args.tessera, port, domain, outDir);
  let browser = null;
  try {
    const url = `http://127.0.0.1:${port}/`;
    const printed = await demo.waitFor(`${url}\n`, 20000 * kSlow);
    if (!check("demo prints the viewer URL", printed, printed ? url : `stderr:\n${demo.err}`)) return;

    browser = await launchBrowser();
    const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    const consoleErrors = [];
    page.on("console", (m) => { if (m.type() === "error") consoleErrors.push(m.text()); });
    page.on("pageerror", (e) => consoleErrors.push(`page error: ${e.message}`));
    const tileResponses = [];  // {z, x, y, v, status}
    page.on("response", (r) => {
      const m = /\/tiles\/(\d+)\/(\d+)\/(\d+)\.png(?:\?v=([^&]*))?/.exec(r.url());
      if (m) tileResponses.push({ z: +m[1], x: +m[2], y: +m[3], v: m[4], status: r.status() });
    });
    const foreign = [];  // requests and sockets to anything but the gateway
    const gateway = `127.0.0.1:${port}`;
    page.on("request", (r) => { if (new URL(r.url()).host !== gateway) foreign.push(r.url()); });
    page.on("websocket", (w) => { if (new URL(w.url()).host !== gateway) foreign.push(w.url()); });
    const failed = [];
    page.on("requestfailed", (r) => {
      // Leaflet cancels tiles that leave the screen while zooming: not an error.
      if (!/ERR_ABORTED/.test(r.failure()?.errorText ?? "")) failed.push(`${r.url()}: ${r.failure()?.errorText}`);
    });

    const resp = await page.goto(url, { waitUntil: "load", timeout: 20000 });
    check("page loads", resp && resp.status() === 200 && (await page.title()) === "Tessera map",
          `HTTP ${resp && resp.status()}, title "${await page.title()}"`);
    // The pinned Leaflet, inlined: the page asks nothing of any other server.
    const pinned = JSON.parse(fs.readFileSync(path.resolve(args.webDir, "package.json"), "utf8")).dependencies.leaflet;
    const leaflet = await page.evaluate(() => (typeof L === "object" && L.CRS.Simple ? L.version : null));
    check(`Leaflet ${pinned} (package.json) is inlined`, leaflet === pinned, `the page has Leaflet ${leaflet}`);

    const waitFn = async (fn, arg, ms) => {
      try {
        await page.waitForFunction(fn, arg, { timeout: Math.min(ms, remaining()), polling: 250 });
        return true;
      } catch {
        return false;
      }
    };

    const sensorsOk = await waitFn(() => document.querySelectorAll("#sensors .sensor").length === 4, null, 25000 * kSlow);
    check("the sensor list shows the 4 lasers", sensorsOk,
          `${await page.evaluate(() => document.querySelectorAll("#sensors .sensor").length)} shown`);

    // Tiles with observed cells: the simulated lasers fill the car park in seconds.
    let tiles = [];
    const tilesOk = await until(async () => {
      tiles = await page.evaluate(knownPixelsOfTiles, kUnknownRgb);
      return tiles.some((t) => t.known > 0);
    }, 25000 * kSlow);
    check("tiles appear with observed cells (HTTP 200, pixels not unknown)",
          tilesOk && tileResponses.some((t) => t.status === 200),
          tiles.map((t) => `${t.src}: ${t.known} known px`).join(", "));

    // A live update: a "tiles" message from /ws, and a changed tile refetched with
    // its version as the cache-buster.
    const liveOk = await waitFn(() => {
      const s = window.tesseraStats;
      return s.ws === "open" && s.messages.hello >= 1 && s.messages.tiles >= 1 && s.liveRefetches >= 1;
    }, null, 20000 * kSlow);
    const stats = await page.evaluate(() => window.tesseraStats);
    const liveVersions = new Set(stats.tilesVersions.map(String));
    const refetched = tileResponses.filter((t) => t.status === 200 && liveVersions.has(t.v ?? ""));
    check("a live update arrives over /ws and its tiles are refetched", liveOk && refetched.length > 0,
          `ws ${stats.ws}, messages ${JSON.stringify(stats.messages)}, refetched after a change ` +
          `${stats.liveRefetches} (${refetched.length} answered 200 with a "tiles" version)`);

    // One unsharded fusion: one entry, "fusion", live.
    const oneOk = await waitFn(() => {
      const li = document.querySelectorAll("#fusion .fusion-proc");
      return li.length === 1 && li[0].dataset.state === "live";
    }, null, 10000 * kSlow);
    const one = await page.evaluate(fusionPanel);
    const oneGood = oneOk && one.length === 1 && one[0].label === "fusion" && one[0].fusionId === "fusion" &&
                    !one[0].stale && one[0].fused > 0;
    // On a failure, what the gateway itself says of fusion: whether the page or the
    // processes are behind.
    const gatewaySays = oneGood ? "" : ` (the gateway's /api/status: ${JSON.stringify(await page.evaluate(async () =>
      (await (await fetch("/api/status")).json()).fusion_shards).catch((e) => `${e}`))})`;
    check("the Fusion panel lists the one fusion, live", oneGood, JSON.stringify(one) + gatewaySays);

    // Every sensor says when it was last heard of.
    const details = await page.evaluate(() =>
      [...document.querySelectorAll("#sensors .sensor .detail")].map((d) => d.textContent));
    check("every sensor shows when it was last seen", details.length === 4 &&
          details.every((d) => /last seen \d+(\.\d)? s ago/.test(d)), details.join(" | "));

    // Opened framed on the observed area: the view's centre is inside the map's
    // bounds, and the view is no wider than the pyramid's square.
    const framing = await page.evaluate(async () => {
      const st = await (await fetch("/api/status")).json();
      const v = window.tesseraViewer, m = v.map, b = m.getBounds();
      const c = v.toWorld(m.getCenter()), sw = v.toWorld(b.getSouthWest()), ne = v.toWorld(b.getNorthEast());
      return { bounds: st.map.bounds_m, centre: c, width: ne[0] - sw[0], size: v.pyramid().size_m };
    });
    const fb = framing.bounds;
    check("the page opens framed on the observed area",
          Array.isArray(fb) && framing.centre[0] >= fb[0] && framing.centre[0] <= fb[2] &&
          framing.centre[1] >= fb[1] && framing.centre[1] <= fb[3] && framing.width <= framing.size * 1.01,
          `centre ${framing.centre.map((x) => x.toFixed(1))}, observed ${JSON.stringify(fb)}, ` +
          `view ${framing.width.toFixed(1)} m wide, pyramid ${framing.size} m`);

    // The car: one vehicle of the four lasers, its marker, the lasers' mounts and
    // fields of view, and it moves (2 m/s on the demo's path) between two reads.
    const fleetOk = await waitFn(() => {
      const s = window.tesseraStats;
      return s.vehicles.length === 1 && s.vehicles[0].sensors.length === 4 &&
        document.querySelectorAll(".tessera-vehicle[data-vehicle-id]").length === 1 &&
        document.querySelectorAll("path.tessera-fov").length === 4;
    }, null, 15000);
    const readFleet = () => page.evaluate(() => {
      const el = document.querySelector(".tessera-vehicle[data-vehicle-id]");
      const r = el ? el.getBoundingClientRect() : null;
      return { vehicles: window.tesseraStats.vehicles, poses: window.tesseraStats.messages.poses,
               screen: r ? [r.left + r.width / 2, r.top + r.height / 2] : null,
               mounts: document.querySelectorAll("path.tessera-mount").length };
    });
    const f0 = await readFleet();
    check("the car is drawn: one vehicle marker, four mounts and fields of view", fleetOk && f0.mounts === 4,
          JSON.stringify(f0));
    // The view stays put between the two reads (nothing reframes it after the first
    // data): the marker moves on screen only if the car does.
    const fa = await readFleet();
    // Until a new pose has moved the car by more than half a metre, at most 15 s: the
    // car drives 2 m/s, but under a sanitizer fusion falls behind the four lasers and
    // the poses it sends lag (no new pose in 4 s, seen under TSan); any such step is a
    // move, not jitter.
    const t0 = Date.now();
    const va0 = fa.vehicles[0];
    if (va0) {
      await waitFn(([x0, y0, p0]) => {
        const s = window.tesseraStats, v = s.vehicles[0];
        return v && s.messages.poses > p0 && Math.hypot(v.x_m - x0, v.y_m - y0) > 0.5;
      }, [va0.x_m, va0.y_m, fa.poses], 15000);
    }
    const waitedS = (Date.now() - t0) / 1000;
    const fbb = await readFleet();
    const va = fa.vehicles[0], vb = fbb.vehicles[0];
    const moved = va && vb ? Math.hypot(vb.x_m - va.x_m, vb.y_m - va.y_m) : 0;
    const movedPx = fa.screen && fbb.screen ? Math.hypot(fbb.screen[0] - fa.screen[0], fbb.screen[1] - fa.screen[1]) : 0;
    const moveDetail = `moved ${moved.toFixed(2)} m, ${movedPx.toFixed(1)} px on screen in ${waitedS.toFixed(1)} s; ` +
          `poses messages ${fa.poses} -> ${fbb.poses}; trail ${vb ? vb.trail : 0} points`;
    if (process.env.TESSERA_SANITIZER && fbb.poses === fa.poses) {
      // Instrumented, fusion can fall so far behind the four lasers that no new fusion
      // status (which carries the poses) comes in 15 s (seen under ASan): there is no
      // move to check then; the plain suite checks it.
      console.log(`SKIP the vehicle marker moves: no new pose in ${waitedS.toFixed(1)} s under the ` +
                  `${process.env.TESSERA_SANITIZER} sanitizer (${moveDetail})`);
    } else {
      check("the vehicle marker moves (poses over /ws)", moved > 0.5 && movedPx > 1 && fbb.poses > fa.poses &&
            vb.trail >= 2, moveDetail);
    }
    await page.screenshot({ path: vehiclePng });
    log(`screenshot: ${vehiclePng}`);

    // Permalink: the view is in the hash, and a page opened on it shows that view.
    const here = await page.evaluate(() => ({ href: location.href, zoom: window.tesseraViewer.map.getZoom(),
                                             centre: window.tesseraViewer.toWorld(window.tesseraViewer.map.getCenter()) }));
    const hashOk = /#x=-?[\d.]+&y=-?[\d.]+&z=-?\d+$/.test(here.href);
    const page2 = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    page2.on("pageerror", (e) => consoleErrors.push(`page error (permalink): ${e.message}`));
    await page2.goto(here.href, { waitUntil: "load", timeout: Math.min(20000, remaining()) });
    let there = null;
    try {
      await page2.waitForFunction(() => window.tesseraViewer && window.tesseraViewer.pyramid(), null,
                                  { timeout: Math.min(10000, remaining()), polling: 100 });
      there = await page2.evaluate(() => ({ zoom: window.tesseraViewer.map.getZoom(),
                                            centre: window.tesseraViewer.toWorld(window.tesseraViewer.map.getCenter()) }));
    } catch { /* reported below */ }
    await page2.close();
    check("the view is in the URL, and the URL opens that view",
          hashOk && there && there.zoom === here.zoom && Math.abs(there.centre[0] - here.centre[0]) < 0.5 &&
          Math.abs(there.centre[1] - here.centre[1]) < 0.5,
          `${here.href}: zoom ${here.zoom} at ${here.centre.map((x) => x.toFixed(2))}; reopened: ` +
          (there ? `zoom ${there.zoom} at ${there.centre.map((x) => x.toFixed(2))}` : "no view"));

    // The exports, offered as links the browser saves.
    const exportsOk = await page.evaluate(async () => {
      const out = [];
      for (const id of ["export-tar", "export-yaml", "export-pgm", "export-png"]) {
        const a = document.getElementById(id);
        const r = a && a.href ? await fetch(a.href) : null;
        out.push({ id, href: a && a.getAttribute("href"), download: a && a.download, status: r && r.status });
      }
      return out;
    });
    check("the exports (map.tar, map.yaml, map.pgm, map.png) are offered", exportsOk.every((e) => e.status === 200 && e.download),
          JSON.stringify(exportsOk));

    await page.waitForTimeout(Math.min(3000, remaining()));  // let the map fill in for the picture
    await page.mouse.move(640, 400);
    await page.screenshot({ path: outPng });
    log(`screenshot: ${outPng}`);

    // Zoom to single cells: the deepest zoom, tiles at most at max_zoom, one cell
    // several screen pixels wide.
    const pyr = await page.evaluate(() => window.tesseraViewer.pyramid());
    const before = tileResponses.length;
    await page.evaluate(() => {
      // Centred on an occupied cell if the overview shows one: walls make the picture.
      const m = window.tesseraViewer.map;
      const box = document.getElementById("map").getBoundingClientRect();
      let target = m.getCenter();
      search: for (const img of document.querySelectorAll("img.leaflet-tile-loaded")) {
        const r = img.getBoundingClientRect();
        const c = document.createElement("canvas");
        c.width = img.naturalWidth; c.height = img.naturalHeight;
        const g = c.getContext("2d");
        g.drawImage(img, 0, 0);
        const d = g.getImageData(0, 0, c.width, c.height).data;
        for (let i = 0; i < d.length; i += 4) {
          if (d[i] < 40 && d[i] === d[i + 1] && d[i] === d[i + 2]) {
            const u = (i / 4) % c.width + 0.5, v = Math.floor(i / 4 / c.width) + 0.5;
            target = m.containerPointToLatLng([r.left - box.left + (u * r.width) / c.width,
                                               r.top - box.top + (v * r.height) / c.height]);
            break search;
          }
        }
      }
      m.setView(target, m.getMaxZoom(), { animate: false });
    });
    const deepOk = await waitFn((Z) => {
      const imgs = [...document.querySelectorAll("img.leaflet-tile")];
      return imgs.length > 0 && imgs.every((i) => i.classList.contains("leaflet-tile-loaded") &&
                                                  i.getAttribute("src").includes(`/tiles/${Z}/`));
    }, pyr.max_zoom, 15000);
    const deep = tileResponses.slice(before);
    const zoom = await page.evaluate(() => window.tesseraViewer.map.getZoom());
    const shownZooms = await page.evaluate(() =>
      [...new Set([...document.querySelectorAll("img.leaflet-tile")].map((i) => i.getAttribute("src").split("/")[2]))]);
    check(`zoom ${zoom} (past the finest tiles) shows zoom-${pyr.max_zoom} tiles scaled up`,
          deepOk && zoom > pyr.max_zoom && deep.every((t) => t.z === pyr.max_zoom),
          `zooms shown: ${shownZooms.join(",")}; requested since: ${[...new Set(deep.map((t) => t.z))].join(",") || "none"}`);

    // Cursor read-out against the server's own placement (docs/tiles.md): pixel
    // (u, v) of tile (Z, x, y) is the cell at world (origin_x + (256 x + u) cell,
    // origin_y - (256 y + v) cell). The point: the middle of the map pane.
    const mapBox = await page.evaluate(() => {
      const r = document.getElementById("map").getBoundingClientRect();
      return { x: Math.round(r.left + r.width / 2), y: Math.round(r.top + r.height / 2) };
    });
    const under = await page.evaluate(({ x, y }) => {
      for (const img of document.querySelectorAll("img.leaflet-tile-loaded")) {
        const r = img.getBoundingClientRect();
        const m = /\/tiles\/(\d+)\/(\d+)\/(\d+)\.png/.exec(img.getAttribute("src"));
        if (m && x >= r.left && x < r.right && y >= r.top && y < r.bottom) {
          return { z: +m[1], x: +m[2], y: +m[3], u: (256 * (x - r.left)) / r.width, v: (256 * (y - r.top)) / r.height,
                   pxPerTilePx: r.width / 256 };
        }
      }
      return null;
    }, mapBox);
    if (check("a loaded tile is under the middle of the map", under !== null && under.z === pyr.max_zoom)) {
      await page.mouse.move(mapBox.x + 1, mapBox.y);
      await page.mouse.move(mapBox.x, mapBox.y);
      const text = await page.textContent("#readout");
      const m = /x (-?[\d.]+) m, y (-?[\d.]+) m/.exec(text || "");
      const ex = pyr.origin_m[0] + (256 * under.x + under.u) * pyr.cell_m;
      const ey = pyr.origin_m[1] - (256 * under.y + under.v) * pyr.cell_m;
      // One screen pixel in metres, plus the read-out's rounding to 0.01 m.
      const tol = pyr.cell_m / under.pxPerTilePx + 0.006;
      check("the cursor read-out is in world metres", m && Math.abs(+m[1] - ex) <= tol && Math.abs(+m[2] - ey) <= tol,
            `read "${text}", expected x ${ex.toFixed(3)} m, y ${ey.toFixed(3)} m (± ${tol.toFixed(3)} m)`);
    }
    await page.screenshot({ path: cellsPng });
    log(`screenshot: ${cellsPng}`);

    const bad = tileResponses.filter((t) => t.status !== 200 && t.status !== 304);
    check("every tile request answered 200 or 304", bad.length === 0 && failed.length === 0,
          [...bad.map((t) => `${t.z}/${t.x}/${t.y}: ${t.status}`), ...failed].join(", "));
    check("no console errors", consoleErrors.length === 0, consoleErrors.join(" | "));
    check("no request to another server", foreign.length === 0, foreign.join(", "));
  } finally {
    if (browser) await browser.close().catch(() => {});
    const code = await demo.stop();
    check("the demo stops cleanly", code === 0, `exit ${code}; logs in ${outDir}/viewer_demo.{out,err}`);
    // CI keeps only this output: the processes' own account of a failed run goes with it.
    if (results.some((r) => !r.ok)) console.log(`the demo's stderr, last 40 lines:\n${demo.err.split("\n").slice(-40).join("\n")}`);
  }
}

// `tessera demo --shards 2`: two fusion processes, each its own entry of the panel.
async function shardedFusion() {
  deadline = Date.now() + kShardsDeadlineMs;
  const outDir = path.dirname(path.resolve(args.out));
  const shot = path.resolve(args.out).replace(/\.png$/, "") + "_shards.png";
  fs.rmSync(shot, { force: true });
  const port = await freePort();
  const domain = 215 + ((process.pid + 9) % 18);  // not the first demo's
  log(`tessera demo --shards 2 on port ${port}, DDS domain ${domain}`);
  const demo = new Demo(args.tessera, port, domain, outDir, ["--shards", "2"], "viewer_demo_shards");
  let browser = null;
  try {
    const url = `http://127.0.0.1:${port}/`;
    const printed = await demo.waitFor(`${url}\n`, 20000);
    if (!check("the sharded demo prints the viewer URL", printed, printed ? url : `stderr:\n${demo.err}`)) return;
    browser = await launchBrowser();
    const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    const consoleErrors = [];
    page.on("console", (m) => { if (m.type() === "error") consoleErrors.push(m.text()); });
    page.on("pageerror", (e) => consoleErrors.push(`page error: ${e.message}`));
    await page.goto(url, { waitUntil: "load", timeout: Math.min(20000, remaining()) });

    const bothLive = (want) => {
      const p = [...document.querySelectorAll("#fusion .fusion-proc")];
      const f = window.tesseraStats.fusion || [];
      return p.length === 2 && p.every((li) => li.dataset.state === "live") &&
        f.length === 2 && f.every((x, i) => x.fused > (want ? want[i] : 0));
    };
    let ok = false;
    try {
      await page.waitForFunction(bothLive, null, { timeout: Math.min(20000, remaining()), polling: 250 });
      ok = true;
    } catch { /* reported below */ }
    const first = await page.evaluate(fusionPanel);
    check("the Fusion panel lists shard 0 of 2 and shard 1 of 2, both live and fusing",
          ok && first.map((p) => p.label).join(",") === "shard 0 of 2,shard 1 of 2" &&
          first.map((p) => p.fusionId).join(",") === "fusion-0-of-2,fusion-1-of-2" && first.every((p) => !p.stale),
          JSON.stringify(first));
    let grew = false;
    try {
      await page.waitForFunction(bothLive, first.map((p) => p.fused ?? Infinity),
                                 { timeout: Math.min(8000, remaining()), polling: 250 });
      grew = true;
    } catch { /* reported below */ }
    const later = await page.evaluate(fusionPanel);
    check("both shards' fused counts grow", grew,
          `${first.map((p) => p.fused).join(", ")} -> ${later.map((p) => p.fused).join(", ")}`);

    let tiles = [];
    const tilesOk = await until(async () => {
      tiles = await page.evaluate(knownPixelsOfTiles, kUnknownRgb);
      return tiles.some((t) => t.known > 0);
    }, 15000);
    check("the sharded map's tiles appear with observed cells", tilesOk,
          tiles.map((t) => `${t.src}: ${t.known} known px`).join(", "));
    await page.screenshot({ path: shot });
    log(`screenshot: ${shot}`);

    // What the page makes of other answers, the status rewritten on its way in: a
    // shard gone stale (marked by class and badge, not colour alone), then a gateway
    // older than fusion_shards (the panel says so, the page goes on).
    let rewrite = (st) => {
      st.fusion_shards[1].live = false;
      st.fusion_shards[1].last_status_age_s = 12;
      return st;
    };
    await page.route("**/api/status*", async (route) => {
      // A poll in flight when the page closes has no context left to answer in.
      try {
        const r = await route.fetch();
        const st = await r.json();
        await route.fulfill({ response: r, json: rewrite(st) });
      } catch { /* the page is closing */ }
    });
    let staleOk = false;
    try {
      await page.waitForFunction(() => document.querySelector("#fusion .fusion-proc.stale") !== null, null,
                                 { timeout: Math.min(5000, remaining()), polling: 100 });
      staleOk = true;
    } catch { /* reported below */ }
    const stale = await page.evaluate(fusionPanel);
    check("a stale shard is marked (class stale, a STALE badge, its age)",
          staleOk && stale.length === 2 && !stale[0].stale && stale[1].stale && stale[1].state === "stale" &&
          /STALE/.test(stale[1].text) && /stale, 12 s ago/.test(stale[1].text), JSON.stringify(stale));
    rewrite = (st) => {
      delete st.fusion_shards;
      return st;
    };
    let olderOk = false;
    try {
      await page.waitForFunction(() => /older version/.test(document.getElementById("fusion").textContent), null,
                                 { timeout: Math.min(5000, remaining()), polling: 100 });
      olderOk = true;
    } catch { /* reported below */ }
    const sensorsStill = await page.evaluate(() => document.querySelectorAll("#sensors .sensor").length);
    check("without fusion_shards (an older gateway) the panel says so and the page goes on",
          olderOk && sensorsStill === 4, await page.textContent("#fusion"));
    await page.unrouteAll({ behavior: "ignoreErrors" });
    check("no console errors (sharded)", consoleErrors.length === 0, consoleErrors.join(" | "));
  } finally {
    if (browser) await browser.close().catch(() => {});
    const code = await demo.stop();
    check("the sharded demo stops cleanly, every process", code === 0 && demo.err.includes("all processes exited cleanly"),
          `exit ${code}; logs in ${outDir}/viewer_demo_shards.{out,err}`);
  }
}

main().catch((e) => check("no exception in the test", false, e.stack || `${e}`)).finally(() => {
  const failed = results.filter((r) => !r.ok).length;
  const shot = path.resolve(args.out);
  console.log(fs.existsSync(shot) ? `screenshot: ${shot}` : "no screenshot saved");
  const vehicleShot = shot.replace(/\.png$/, "") + "_vehicle.png";
  if (fs.existsSync(vehicleShot)) console.log(`screenshot: ${vehicleShot}`);
  const shardsShot = shot.replace(/\.png$/, "") + "_shards.png";
  if (fs.existsSync(shardsShot)) console.log(`screenshot: ${shardsShot}`);
  console.log(`${results.length - failed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
});
