// Tessera viewer (docs/viewer.md): Leaflet with L.CRS.Simple over the gateway's XYZ
// tiles (docs/tiles.md), live refreshes from the /ws WebSocket, the sensor list, the
// fusion processes (shards) and map counters from /api/status, and over the map each vehicle (heading and trail)
// with its sensors' mounts and fields of view ("poses" from /ws, or the status).
// The view is kept in the URL's hash (#x=..&y=..&z=..: world metres and zoom).
//
// Coordinates. The pyramid P = {max_zoom Z, tile_px 256, cell_m, origin_m [x, y] =
// top-left corner, size_m = side of the square}. With L.CRS.Simple the whole map
// spans 256 units at Leaflet zoom 0, y down, so world (X, Y) in metres is
//   L.latLng(256 (Y - origin_y) / size_m, 256 (X - origin_x) / size_m)
// (latitude negative below the top edge). When the pyramid changes (the map grew)
// the tile layer is rebuilt and the view moved to the same world point and scale.
"use strict";
(() => {
  const kTilePx = 256;
  const kOverZoom = 4;         // zoom levels past Z: a cell becomes 2^4 = 16 px
  const kStatusPeriodMs = 1000;
  const kFallbackRefreshMs = 2000;  // without /ws: refetch visible tiles this often
  const kBackoffMs = [500, 1000, 2000, 4000, 8000];
  const kMaxVersions = 200000;  // per-tile versions remembered before starting afresh
  const kTrailS = 300;          // each vehicle's trail: its last five minutes
  const kMaxTrailPoints = 2000; // per vehicle, whatever the pose rate

  // The token is read raw and percent-decoded only: URLSearchParams form-decodes, which
  // would turn a "+" of the token into a space (the gateway decodes ?token= the same way).
  const rawToken = location.search.slice(1).split("&").find((kv) => kv.startsWith("token="));
  const token = rawToken === undefined ? null : decodeURIComponent(rawToken.slice("token=".length));
  // A bearer token given as ?token= goes to every request; img and WebSocket cannot
  // send headers, so it travels as a query there (and as a header to fetch).
  const withToken = (url) =>
    token ? `${url}${url.includes("?") ? "&" : "?"}token=${encodeURIComponent(token)}` : url;

  // What the page saw, for people (devtools) and for tests/integration/viewer_test.mjs.
  const stats = {
    ws: "connecting",  // connecting | open | closed
    wsOpened: 0,
    messages: { hello: 0, tiles: 0, pyramid: 0, poses: 0, unknown: 0 },
    badMessages: 0,    // messages or fields that were not what the protocol says
    version: null,     // last version from /ws
    lastTiles: null,   // the last "tiles" message
    tilesRequested: 0, // <img> tiles started by Leaflet
    tilesLoaded: 0,
    tileErrors: 0,
    tilesRefreshed: 0, // tiles refetched: after a change, a reconnect or by the fallback timer
    liveRefetches: 0,  // of those, refetched because a "tiles" message named them
    tilesVersions: [], // versions of the last few "tiles" messages
    pyramidRebuilds: 0,
    pyramid: null,
    statusPolls: 0,
    statusErrors: 0,
    sensors: 0,
    sensorStates: {},  // sensor id -> live | stale | dead | finished (what the list shows)
    fusion: null,      // the Fusion panel as shown: [{label, fusion_id, live, fused, ...}], or null
                       // while /api/status has no fusion_shards (none heard, or an older gateway)
    posesStamp: null,  // fusion stamp of the poses shown
    posesUpdates: 0,   // pose sets drawn (from /ws or from a status poll)
    vehicles: [],      // [{id, x_m, y_m, yaw_rad, sensors, trail}] as drawn
  };
  window.tesseraStats = stats;

  const $ = (id) => document.getElementById(id);
  const errors = new Map();  // source -> message, shown in #err
  const setError = (source, message) => {
    if (message) errors.set(source, message); else errors.delete(source);
    $("err").textContent = [...errors.values()].join("\n");
  };

  const map = L.map("map", {
    crs: L.CRS.Simple,
    minZoom: -2,
    maxZoom: kOverZoom,
    zoomSnap: 1,
    attributionControl: false,
    fadeAnimation: false,
  });
  map.setView([-128, 128], 0);

  // ---- Permalink: #x=<m>&y=<m>&z=<zoom>, the view's centre in world metres. ----
  const parseHash = () => {
    const h = new URLSearchParams(location.hash.slice(1));
    const v = { x: Number(h.get("x")), y: Number(h.get("y")), z: Number(h.get("z")) };
    return h.has("x") && h.has("y") && h.has("z") && [v.x, v.y, v.z].every(Number.isFinite) ? v : null;
  };
  let hashView = parseHash();  // applied once a pyramid is known; then the view is the user's
  let userView = hashView !== null;

  let pyr = null;       // the pyramid the layer shows
  let layer = null;
  let mapBounds = null; // status.map.bounds_m [min_x, min_y, max_x, max_y] in metres
  let baseVersion = 0;  // cache-buster for tiles not changed since the pyramid was set
  const versions = new Map();  // "z/x/y" -> version of its last change
  const liveTiles = new Map(); // "z/x/y" -> <img> Leaflet shows

  // A pyramid as /api/status and /ws describe it; anything else is ignored (counted).
  const isPyramid = (p) =>
    !!p && Number.isInteger(p.max_zoom) && p.max_zoom >= 0 && p.max_zoom <= 30 &&
    p.cell_m > 0 && p.size_m > 0 && Array.isArray(p.origin_m) && p.origin_m.length === 2 &&
    p.origin_m.every(Number.isFinite);
  const samePyramid = (a, b) =>
    a && b && a.max_zoom === b.max_zoom && a.cell_m === b.cell_m && a.size_m === b.size_m &&
    a.origin_m[0] === b.origin_m[0] && a.origin_m[1] === b.origin_m[1];
  const toLatLng = (p, x, y) =>
    L.latLng((kTilePx * (y - p.origin_m[1])) / p.size_m, (kTilePx * (x - p.origin_m[0])) / p.size_m);
  const toWorld = (p, ll) => [p.origin_m[0] + (ll.lng * p.size_m) / kTilePx,
                              p.origin_m[1] + (ll.lat * p.size_m) / kTilePx];
  const tileKey = (z, x, y) => `${z}/${x}/${y}`;

  const TesseraTiles = L.TileLayer.extend({
    getTileUrl(c) {
      const v = versions.get(tileKey(c.z, c.x, c.y)) ?? baseVersion;
      return withToken(`/tiles/${c.z}/${c.x}/${c.y}.png?v=${v}`);
    },
  });

  function makeLayer(p) {
    const l = new TesseraTiles("", {
      tileSize: kTilePx,
      minNativeZoom: 0,
      maxNativeZoom: p.max_zoom,
      minZoom: -2,
      maxZoom: p.max_zoom + kOverZoom,
      noWrap: true,
      // The pyramid's square: no request outside it (those would be 404s).
      bounds: L.latLngBounds([-kTilePx, 0], [0, kTilePx]),
      keepBuffer: 1,
      updateWhenZooming: false,
    });
    l.on("tileloadstart", (e) => {
      stats.tilesRequested++;
      liveTiles.set(tileKey(e.coords.z, e.coords.x, e.coords.y), e.tile);
    });
    l.on("tileunload", (e) => {
      const k = tileKey(e.coords.z, e.coords.x, e.coords.y);
      if (liveTiles.get(k) === e.tile) liveTiles.delete(k);
    });
    l.on("tileload", () => { stats.tilesLoaded++; });
    l.on("tileerror", () => { stats.tileErrors++; });
    return l;
  }

  function applyHashView() {
    if (!pyr || !hashView) return false;
    const z = Math.max(map.getMinZoom(), Math.min(map.getMaxZoom(), Math.round(hashView.z)));
    map.setView(toLatLng(pyr, hashView.x, hashView.y), z, { animate: false });
    hashView = null;
    return true;
  }
  function writeHash() {
    if (!pyr) return;
    const [x, y] = toWorld(pyr, map.getCenter());
    const h = `#x=${x.toFixed(2)}&y=${y.toFixed(2)}&z=${map.getZoom()}`;
    if (location.hash !== h) history.replaceState(null, "", `${location.pathname}${location.search}${h}`);
  }
  addEventListener("hashchange", () => {
    hashView = parseHash();
    if (hashView) { userView = true; applyHashView(); }
  });

  // The observed area (status.map.bounds_m), else the vehicles, else the pyramid.
  function fitMap() {
    if (!pyr) return;
    const b = mapBounds || vehicleBounds() || [pyr.origin_m[0], pyr.origin_m[1] - pyr.size_m,
                                               pyr.origin_m[0] + pyr.size_m, pyr.origin_m[1]];
    map.fitBounds(L.latLngBounds(toLatLng(pyr, b[0], b[1]), toLatLng(pyr, b[2], b[3])),
                  { padding: [20, 20], animate: false });
  }

  // Shows pyramid p (a new one or a grown one), keeping the view on the same world
  // point at the same metres per screen pixel.
  function setPyramid(p, version) {
    if (!isPyramid(p)) { stats.badMessages++; return; }
    if (samePyramid(p, pyr)) return;
    const old = pyr;
    let centre = null, metresPerPx = null;
    if (old) {
      centre = toWorld(old, map.getCenter());
      metresPerPx = old.size_m / (kTilePx * 2 ** map.getZoom());
    }
    if (layer) map.removeLayer(layer);
    liveTiles.clear();
    versions.clear();
    baseVersion = version ?? Date.now();
    pyr = p;
    stats.pyramid = p;
    stats.pyramidRebuilds++;
    map.setMaxZoom(p.max_zoom + kOverZoom);
    layer = makeLayer(p).addTo(map);
    if (old) {
      const zoom = Math.round(Math.log2(p.size_m / (kTilePx * metresPerPx)));
      map.setView(toLatLng(p, centre[0], centre[1]), zoom, { animate: false });
    } else if (!applyHashView()) {
      fitMap();
    }
    redrawFleet();  // world metres to new Leaflet coordinates
    showZoom();
    showScale();
  }

  // Swaps in a fresh copy of the tile only once it has loaded, so a refresh never
  // blanks it. reason: "change" (a "tiles" message), "reconnect" or "poll" (no /ws).
  function refreshTile(key, version, reason) {
    const img = liveTiles.get(key);
    if (!img || !pyr) return;
    const [z, x, y] = key.split("/");  // from liveTiles: numbers Leaflet made
    const url = withToken(`/tiles/${z}/${x}/${y}.png?v=${version}`);
    const pre = new Image();
    pre.onload = () => {
      if (liveTiles.get(key) !== img) return;  // left the screen meanwhile
      img.src = url;
      stats.tilesRefreshed++;
      if (reason === "change") stats.liveRefetches++;
    };
    pre.onerror = () => { stats.tileErrors++; };
    pre.src = url;
  }

  // Every tile may have changed: forget the per-tile versions, refetch those shown.
  function reloadAll(version, reason) {
    versions.clear();
    baseVersion = version ?? Date.now();
    for (const k of liveTiles.keys()) refreshTile(k, baseVersion, reason);
  }

  // A "tiles" message names changed tiles at the finest zoom Z. Every coarser tile
  // containing one is stale too: remember that for tiles fetched later, refetch the
  // ones on screen now (at Leaflet's tile zoom, clamped to [0, Z]).
  function onTiles(msg) {
    // Numbered for another pyramid: its "pyramid" message brings the new one, which
    // refetches everything anyway.
    if (!pyr || msg.max_zoom !== pyr.max_zoom) return;
    const Z = msg.max_zoom, v = msg.version;
    // Bounded memory on huge maps: forgetting every tile's version and busting all
    // with this one only costs refetches of tiles that had not changed.
    if (versions.size > kMaxVersions) { versions.clear(); baseVersion = v; }
    const shown = new Set();
    const tz = Math.max(0, Math.min(Z, Math.round(map.getZoom())));
    const n = 2 ** Z;
    for (const t of msg.tiles) {
      if (!Array.isArray(t) || t.length !== 2 || !t.every((i) => Number.isInteger(i) && i >= 0 && i < n)) {
        stats.badMessages++;
        continue;
      }
      for (let z = 0; z <= Z; z++) {
        const k = tileKey(z, t[0] >> (Z - z), t[1] >> (Z - z));
        versions.set(k, v);
        if (z === tz) shown.add(k);
      }
    }
    for (const k of shown) refreshTile(k, v, "change");
  }

  // ---- Vehicles and sensors: markers with heading, trails, mounts, fields of view. ----
  const fleetLayer = L.layerGroup().addTo(map);
  const trails = new Map();  // vehicle id -> [{t, x, y}], t in seconds (its samples' clock)
  let fleet = { vehicles: [], sensors: [] };  // the last pose set, validated
  const isPose = (p) => !!p && typeof p === "object" && [p.x_m, p.y_m, p.yaw_rad].every(Number.isFinite);
  const isFov = (f) => !!f && [f.first_angle_rad, f.span_rad, f.max_range_m].every(Number.isFinite) &&
    f.span_rad > 0 && f.max_range_m > 0;

  // Where the vehicles are (and were), padded: what to frame before any cell is observed.
  function vehicleBounds() {
    const pts = [];
    for (const tr of trails.values()) for (const p of tr) pts.push([p.x, p.y]);
    if (!pts.length) return null;
    const pad = 10;
    return [Math.min(...pts.map((p) => p[0])) - pad, Math.min(...pts.map((p) => p[1])) - pad,
            Math.max(...pts.map((p) => p[0])) + pad, Math.max(...pts.map((p) => p[1])) + pad];
  }

  // A pose set: from a "poses" message, or from a status poll without /ws. Each set
  // is drawn once (fusion's stamp names it).
  function onPoses(stamp, vehicles, sensors) {
    if (!Number.isFinite(stamp) || stamp === stats.posesStamp) return;
    const vs = (Array.isArray(vehicles) ? vehicles : []).filter((v) => v && typeof v.vehicle_id === "string" &&
                                                                          isPose(v.T_world_vehicle));
    const ss = (Array.isArray(sensors) ? sensors : []).filter((x) => x && isPose(x.T_world_sensor));
    if (vs.length !== (Array.isArray(vehicles) ? vehicles.length : 0)) stats.badMessages++;
    const first = stats.posesStamp === null;
    stats.posesStamp = stamp;
    stats.posesUpdates++;
    fleet = { vehicles: vs, sensors: ss };
    for (const v of vs) {
      const t = (Number.isFinite(v.last_sample_ns) && v.last_sample_ns > 0 ? v.last_sample_ns : stamp) / 1e9;
      const tr = trails.get(v.vehicle_id) ?? [];
      const last = tr[tr.length - 1];
      const p = v.T_world_vehicle;
      if (!last || last.x !== p.x_m || last.y !== p.y_m) tr.push({ t, x: p.x_m, y: p.y_m });
      trails.set(v.vehicle_id, tr);
    }
    // Older than kTrailS behind the newest sample: gone (a vehicle no longer seen too).
    const newest = Math.max(...[...trails.values()].flatMap((tr) => tr.map((q) => q.t)), -Infinity);
    for (const [id, tr] of trails) {
      while (tr.length && (tr[0].t < newest - kTrailS || tr.length > kMaxTrailPoints)) tr.shift();
      if (!tr.length) trails.delete(id);
    }
    redrawFleet();
    if (first && !userView && !mapBounds) fitMap();
  }

  // A sector from the sensor's mount: its field of view in world coordinates, drawn out
  // to at most kFovDrawM (a laser's 80 m would cover the map it shows; the full range
  // is in the mount's tooltip).
  const kFovDrawM = 12;
  function fovLatLngs(p, s) {
    const f = s.fov, o = s.T_world_sensor;
    const r = Math.min(f.max_range_m, kFovDrawM);
    const steps = Math.max(2, Math.ceil(f.span_rad / (Math.PI / 36)));
    const out = [toLatLng(p, o.x_m, o.y_m)];
    for (let i = 0; i <= steps; i++) {
      const a = o.yaw_rad + f.first_angle_rad + (f.span_rad * i) / steps;
      out.push(toLatLng(p, o.x_m + r * Math.cos(a), o.y_m + r * Math.sin(a)));
    }
    return out;
  }

  function redrawFleet() {
    fleetLayer.clearLayers();
    if (!pyr) return;
    const p = pyr;
    for (const [id, tr] of trails) {
      if (tr.length > 1) {
        L.polyline(tr.map((q) => toLatLng(p, q.x, q.y)),
                   { className: "tessera-trail", color: "#d9480f", weight: 2, opacity: 0.7, interactive: false })
          .addTo(fleetLayer);
      }
    }
    for (const s of fleet.sensors) {
      if (isFov(s.fov)) {
        L.polygon(fovLatLngs(p, s), { className: "tessera-fov", color: "#1971c2", weight: 1, opacity: 0.5,
                                      fillOpacity: 0.06, interactive: false }).addTo(fleetLayer);
      }
      L.circleMarker(toLatLng(p, s.T_world_sensor.x_m, s.T_world_sensor.y_m),
                     { className: "tessera-mount", radius: 3, color: "#1971c2", weight: 1, fillOpacity: 1 })
        .bindTooltip(isFov(s.fov) ? `${s.sensor_id}: range ${s.fov.max_range_m.toFixed(0)} m` : String(s.sensor_id))
        .addTo(fleetLayer);
    }
    for (const v of fleet.vehicles) {
      const q = v.T_world_vehicle;
      // Screen y points down: a counter-clockwise world yaw is a negative CSS rotation.
      const icon = L.divIcon({
        className: "tessera-vehicle",
        html: `<svg viewBox="-11 -11 22 22" width="22" height="22" style="transform: rotate(${-q.yaw_rad}rad)">` +
              `<path d="M 10 0 L -7 7 L -3 0 L -7 -7 Z"/></svg>`,
        iconSize: [22, 22],
        iconAnchor: [11, 11],
      });
      const m = L.marker(toLatLng(p, q.x_m, q.y_m), { icon, keyboard: false })
        .bindTooltip(`${v.vehicle_id}: x ${q.x_m.toFixed(2)} m, y ${q.y_m.toFixed(2)} m`).addTo(fleetLayer);
      m.getElement()?.setAttribute("data-vehicle-id", v.vehicle_id);
    }
    stats.vehicles = fleet.vehicles.map((v) => ({
      id: v.vehicle_id, x_m: v.T_world_vehicle.x_m, y_m: v.T_world_vehicle.y_m, yaw_rad: v.T_world_vehicle.yaw_rad,
      sensors: Array.isArray(v.sensors) ? v.sensors : [], trail: (trails.get(v.vehicle_id) ?? []).length,
    }));
  }

  // ---- WebSocket /ws: hello, tiles, pyramid, poses (server -> client only). ----
  let ws = null, attempt = 0, fallbackTimer = null;
  function setConn(state, text) {
    stats.ws = state;
    const el = $("conn");
    el.className = `conn conn-${state === "open" ? "live" : state === "closed" ? "down" : "connecting"}`;
    el.textContent = text;
  }
  function startFallback() {
    if (fallbackTimer) return;
    // No push: refetch what is on screen now and then, so the map still moves.
    fallbackTimer = setInterval(() => {
      const v = `p${Date.now()}`;
      for (const k of liveTiles.keys()) refreshTile(k, v, "poll");
    }, kFallbackRefreshMs);
  }
  function stopFallback() { clearInterval(fallbackTimer); fallbackTimer = null; }

  function connect() {
    const scheme = location.protocol === "https:" ? "wss:" : "ws:";
    setConn("connecting", attempt ? "reconnecting" : "connecting");
    ws = new WebSocket(withToken(`${scheme}//${location.host}/ws`));
    ws.onopen = () => {
      attempt = 0;
      stats.wsOpened++;
      setConn("open", "live");
      setError("ws", null);
      stopFallback();
    };
    ws.onmessage = (ev) => {
      let msg;
      try { msg = JSON.parse(ev.data); } catch { stats.badMessages++; return; }
      if (!msg || typeof msg !== "object") { stats.badMessages++; return; }
      if (typeof msg.version === "number") stats.version = msg.version;
      switch (msg.type) {
        case "hello":
          stats.messages.hello++;
          // The pyramid shown came from a status poll or from before a reconnect:
          // tiles may have changed since.
          if (isPyramid(msg.pyramid) && samePyramid(msg.pyramid, pyr)) reloadAll(msg.version, "reconnect");
          else setPyramid(msg.pyramid, msg.version);
          break;
        case "tiles":
          stats.messages.tiles++;
          stats.lastTiles = msg;
          stats.tilesVersions = [...stats.tilesVersions.slice(-19), msg.version];
          if (Array.isArray(msg.tiles) && Number.isInteger(msg.max_zoom)) onTiles(msg);
          else stats.badMessages++;
          break;
        case "pyramid":
          stats.messages.pyramid++;
          // The same pyramid: too many tiles changed to list them (reload all).
          if (isPyramid(msg.pyramid) && samePyramid(msg.pyramid, pyr)) reloadAll(msg.version, "change");
          else setPyramid(msg.pyramid, msg.version);
          break;
        case "poses":
          stats.messages.poses++;
          onPoses(msg.stamp_ns, msg.vehicles, msg.sensors);
          break;
        default:
          stats.messages.unknown++;
      }
    };
    ws.onclose = (ev) => {
      ws = null;
      startFallback();
      const wait = kBackoffMs[Math.min(attempt, kBackoffMs.length - 1)];
      attempt++;
      setConn("closed", `offline, retry in ${(wait / 1000).toFixed(1)} s`);
      if (attempt >= 3) {
        setError("ws", `live updates unavailable (/ws: ${attempt} tries${ev.code !== 1006 ? `, close code ${ev.code}` : ""}); ` +
                       `tiles refresh every ${kFallbackRefreshMs / 1000} s`);
      }
      setTimeout(connect, wait);
    };
  }

  // ---- /api/status every second: sensors, map counters, the pyramid without /ws. ----
  const fmt = (v, digits = 1) => (typeof v === "number" ? (Number.isInteger(v) ? `${v}` : v.toFixed(digits)) : "–");

  // One state per sensor, for the list, its dot and the count in its heading alike.
  // A replay that reached its end (its source status says "finished") is not a
  // fault, though its writer is gone.
  const sensorState = (s) => {
    if (s.source && s.source.state === "finished") return "finished";
    if (s.alive === false) return "dead";
    return s.stale ? "stale" : "live";
  };
  const kStateTitles = {
    live: "publishing",
    stale: "stale: no recent sample",
    dead: "not alive (liveliness lost)",
    finished: "its replay ended: the map keeps what it sent",
  };
  const ago = (age) => {
    if (typeof age !== "number" || !Number.isFinite(age)) return null;
    const a = Math.max(0, age);
    if (a < 90) return `${a.toFixed(a < 10 ? 1 : 0)} s ago`;
    if (a < 5400) return `${Math.round(a / 60)} min ago`;
    return `${(a / 3600).toFixed(1)} h ago`;
  };
  // When fusion last heard of the sensor: its last sample, else its source status.
  const lastSeen = (s) => ago(s.last_sample_age_s) ??
    (s.source ? ago(s.source.received_age_s) : null);

  function showSensors(list) {
    const ul = $("sensors");
    ul.replaceChildren();
    const sensors = [...(Array.isArray(list) ? list : [])]
      .sort((a, b) => String(a.sensor_id).localeCompare(String(b.sensor_id)));
    stats.sensors = sensors.length;
    const states = sensors.map(sensorState);
    stats.sensorStates = Object.fromEntries(sensors.map((s, i) => [String(s.sensor_id), states[i]]));
    const count = (st) => states.filter((x) => x === st).length;
    const notes = ["stale", "dead", "finished"].filter((st) => count(st)).map((st) => `${count(st)} ${st}`);
    $("sensor-count").textContent = sensors.length ? [`${sensors.length}`, ...notes].join(", ") : "";
    if (!sensors.length) {
      const li = document.createElement("li");
      li.className = "dim";
      li.textContent = "no sensor seen yet";
      ul.append(li);
      return;
    }
    sensors.forEach((s, i) => {
      const li = document.createElement("li");
      const state = states[i];
      li.className = `sensor ${state}`;
      li.dataset.sensorId = s.sensor_id;
      li.dataset.state = state;
      li.title = kStateTitles[state];
      const dot = document.createElement("span");
      dot.className = "dot";
      const name = document.createElement("span");
      name.className = "name";
      name.textContent = s.sensor_id;
      if (state !== "live") {
        const b = document.createElement("span");
        b.className = "badge";
        b.textContent = state.toUpperCase();
        name.append(b);
      }
      const rate = document.createElement("span");
      rate.className = "rate";
      rate.textContent = state === "finished" ? "done" : `${fmt(s.fused_per_s)} /s`;
      const detail = document.createElement("span");
      detail.className = "detail";
      const seen = lastSeen(s);
      const parts = [state === "finished" ? `last sample ${seen ?? "never"}` : `last seen ${seen ?? "never"}`];
      if (typeof s.samples_fused === "number") parts.push(`${s.samples_fused.toLocaleString("en")} fused`);
      parts.push(`dropped ${fmt(s.samples_dropped, 0)}`);
      detail.textContent = parts.join(" · ");
      li.append(dot, name, rate, detail);
      ul.append(li);
    });
  }

  // The fusion processes the gateway heard (/api/status fusion_shards, docs/gateway.md):
  // an unsharded fusion is one entry of count 1; shards are named as on the command
  // line (`--shard I/N` is "shard I of N"). Everything from the server goes in as text.
  const fmtCount = (v) => (typeof v === "number" ? v.toLocaleString("en") : "–");
  function showFusion(s) {
    const ul = $("fusion");
    ul.replaceChildren();
    const note = (text) => {
      const li = document.createElement("li");
      li.className = "dim";
      li.textContent = text;
      ul.append(li);
    };
    if (!Array.isArray(s.fusion_shards)) {
      stats.fusion = null;
      $("fusion-count").textContent = "";
      // A gateway that has heard fusion sends its sensors; one without fusion_shards
      // then predates the list.
      note(Array.isArray(s.sensors) ? "this gateway does not list fusion processes (an older version)"
                                    : "no fusion process heard yet");
      return;
    }
    const procs = s.fusion_shards.filter((f) => f && typeof f === "object").map((f) => {
      const n = Number.isInteger(f.count) && f.count > 0 ? f.count : 1;
      return {
        label: n === 1 ? "fusion" : `shard ${Number.isInteger(f.shard) ? f.shard : "?"} of ${n}`,
        fusion_id: String(f.fusion_id ?? ""),
        live: f.live === true,
        age_s: f.last_status_age_s,
        received: f.samples_received,
        fused: f.samples_fused,
        foreign: f.samples_foreign,
        chunks: f.chunks_resident,
        behind: f.map_updates_behind,
        caught_up: f.map_caught_up === true,
      };
    });
    stats.fusion = procs;
    const stale = procs.filter((p) => !p.live).length;
    $("fusion-count").textContent = procs.length ? [`${procs.length}`, ...(stale ? [`${stale} stale`] : [])].join(", ") : "";
    if (!procs.length) { note("no fusion process heard yet"); return; }
    for (const p of procs) {
      const li = document.createElement("li");
      li.className = `fusion-proc ${p.live ? "live" : "stale"}${p.caught_up ? "" : " behind"}`;
      li.dataset.state = p.live ? "live" : "stale";
      li.dataset.fusionId = p.fusion_id;
      li.title = p.live ? "live: a status within the last 3 s" : "stale: no status for 3 s or more";
      const dot = document.createElement("span");
      dot.className = "dot";
      const name = document.createElement("span");
      name.className = "name";
      const label = document.createElement("span");
      label.className = "label";
      label.textContent = p.label;
      name.append(label);
      if (!p.live || !p.caught_up) {
        const b = document.createElement("span");
        b.className = "badge";
        b.textContent = p.live ? "CATCHING UP" : "STALE";
        name.append(b);
      }
      const age = document.createElement("span");
      age.className = "age";
      age.textContent = `${p.live ? "live" : "stale"}, ${ago(p.age_s) ?? "never"}`;
      const id = document.createElement("span");
      id.className = "detail";
      id.textContent = p.fusion_id;
      const counts = document.createElement("span");
      counts.className = "detail counts";
      counts.textContent = [`${fmtCount(p.fused)} fused`, `${fmtCount(p.foreign)} foreign`, `${fmtCount(p.chunks)} chunks`,
                            `${fmtCount(p.behind)} updates behind`, p.caught_up ? "caught up" : "not caught up"].join(" · ");
      li.append(dot, name, age, id, counts);
      ul.append(li);
    }
  }

  function showMapInfo(s) {
    const rows = [];
    const m = s.map || {};
    if (typeof m.known_cells === "number") rows.push(["known cells", m.known_cells.toLocaleString("en")]);
    if (pyr) {
      rows.push(["cell", `${fmt(pyr.cell_m, 3)} m`]);
      rows.push(["map side", `${fmt(pyr.size_m, 1)} m`]);
      rows.push(["zoom levels", `0 – ${pyr.max_zoom}`]);
    }
    if (stats.version !== null) rows.push(["version", `${stats.version}`]);
    rows.push(["live updates", `${stats.messages.tiles}`]);
    const g = s.gateway || {};
    if (typeof g.tiles_served === "number") rows.push(["tiles served", g.tiles_served.toLocaleString("en")]);
    const t = $("mapinfo");
    t.replaceChildren();
    for (const [k, v] of rows) {
      const tr = document.createElement("tr");
      const a = document.createElement("td"), b = document.createElement("td");
      a.textContent = k;
      b.textContent = v;
      tr.append(a, b);
      t.append(tr);
    }
  }

  let polling = false;
  async function pollStatus() {
    if (polling) return;
    polling = true;
    try {
      const r = await fetch(withToken("/api/status"), {
        cache: "no-store",
        headers: token ? { Authorization: `Bearer ${token}` } : {},
      });
      if (!r.ok) throw new Error(r.status === 401 ? "HTTP 401: open the page with ?token=..." : `HTTP ${r.status}`);
      const s = await r.json();
      stats.statusPolls++;
      const hadBounds = mapBounds !== null;
      mapBounds = s.map && Array.isArray(s.map.bounds_m) ? s.map.bounds_m : null;
      // /ws is the authority on the pyramid while it is open (a poll answered just
      // before a "pyramid" message would step back); otherwise the poll is.
      if (s.pyramid && !(ws && ws.readyState === WebSocket.OPEN && stats.messages.hello)) setPyramid(s.pyramid);
      if (!hadBounds && mapBounds && !userView) fitMap();  // first data: frame it
      showSensors(s.sensors);
      showFusion(s);
      // Without /ws the status brings the poses (the same fields as "poses").
      if (!(ws && ws.readyState === WebSocket.OPEN)) onPoses(s.fusion_stamp_ns, s.vehicles, s.sensors);
      showMapInfo(s);
      setError("status", null);
    } catch (e) {
      stats.statusErrors++;
      setError("status", `status unavailable: ${e.message}`);
    } finally {
      polling = false;
    }
  }

  // ---- Cursor and zoom read-outs. ----
  function showZoom() {
    if (!pyr) return;
    const z = map.getZoom();
    const cellPx = (kTilePx * 2 ** z * pyr.cell_m) / pyr.size_m;
    $("zoom").textContent = `zoom ${z} (tiles at ${Math.max(0, Math.min(pyr.max_zoom, z))} of ${pyr.max_zoom}); ` +
      (cellPx >= 1 ? `1 cell = ${fmt(cellPx)} px` : `1 px = ${fmt(1 / cellPx)} cells`);
  }
  const readout = L.control({ position: "bottomleft" });
  readout.onAdd = () => {
    const d = L.DomUtil.create("div", "tessera-readout");
    d.id = "readout";
    d.textContent = "x –, y –";
    return d;
  };
  readout.addTo(map);
  map.on("mousemove", (e) => {
    if (!pyr) return;
    const [x, y] = toWorld(pyr, e.latlng);
    const ix = Math.floor(x / pyr.cell_m), iy = Math.floor(y / pyr.cell_m);
    const text = `x ${x.toFixed(2)} m, y ${y.toFixed(2)} m`;
    $("cursor").textContent = `${text}\ncell (${ix}, ${iy})`;
    $("readout").textContent = text;
  });
  // A scale bar in metres (Leaflet's own assumes geographic coordinates): the
  // longest 1, 2 or 5 x 10^k m that fits in 120 px.
  const scale = L.control({ position: "bottomright" });
  scale.onAdd = () => {
    const d = L.DomUtil.create("div", "tessera-scale");
    d.id = "scale";
    return d;
  };
  scale.addTo(map);
  function showScale() {
    if (!pyr) return;
    const pxPerM = (kTilePx * 2 ** map.getZoom()) / pyr.size_m;
    const maxM = 120 / pxPerM;
    const p10 = 10 ** Math.floor(Math.log10(maxM));
    const m = [5, 2, 1].map((k) => k * p10).find((v) => v <= maxM) ?? p10;
    const el = $("scale");
    el.style.width = `${Math.round(m * pxPerM)}px`;
    el.textContent = m >= 1 ? `${m} m` : `${Math.round(m * 100)} cm`;
  }
  map.on("zoomend", () => { showZoom(); showScale(); });
  map.on("moveend", writeHash);
  // The user moved the view: no automatic framing from now on.
  map.on("dragstart", () => { userView = true; });
  for (const ev of ["wheel", "dblclick"]) map.getContainer().addEventListener(ev, () => { userView = true; });
  map.zoomControl.getContainer().addEventListener("click", () => { userView = true; });
  $("fit").addEventListener("click", fitMap);
  // Exports (docs/gateway.md "Exports"): links, so that the token goes along and the
  // browser saves them. map.tar holds map.yaml and map.pgm of one version; the two
  // apart: map.yaml names map.pgm, save them side by side.
  for (const [id, file] of [["export-tar", "map.tar"], ["export-yaml", "map.yaml"], ["export-pgm", "map.pgm"],
                            ["export-png", "map.png"]]) {
    const a = $(id);
    a.href = withToken(`/${file}`);
    a.download = file;
  }

  // For people in devtools and for the end-to-end test.
  window.tesseraViewer = { map, toLatLng: (x, y) => pyr && toLatLng(pyr, x, y), pyramid: () => pyr,
                           toWorld: (ll) => pyr && toWorld(pyr, ll) };

  pollStatus();
  setInterval(pollStatus, kStatusPeriodMs);
  connect();
})();
