// Tessera viewer (docs/viewer.md): Leaflet with L.CRS.Simple over the gateway's XYZ
// tiles (docs/tiles.md), live refreshes from the /ws WebSocket, the sensor list and
// map counters from /api/status.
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
    messages: { hello: 0, tiles: 0, pyramid: 0, unknown: 0 },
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

  function fitMap() {
    if (!pyr) return;
    const b = mapBounds || [pyr.origin_m[0], pyr.origin_m[1] - pyr.size_m,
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
    } else {
      fitMap();
    }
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

  // ---- WebSocket /ws: hello, tiles, pyramid (server -> client only). ----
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

  function showSensors(list) {
    const ul = $("sensors");
    ul.replaceChildren();
    const sensors = [...(Array.isArray(list) ? list : [])]
      .sort((a, b) => String(a.sensor_id).localeCompare(String(b.sensor_id)));
    stats.sensors = sensors.length;
    const stale = sensors.filter((s) => s.stale || s.alive === false).length;
    $("sensor-count").textContent = sensors.length ? `${sensors.length}${stale ? `, ${stale} stale` : ""}` : "";
    if (!sensors.length) {
      const li = document.createElement("li");
      li.className = "dim";
      li.textContent = "no sensor seen yet";
      ul.append(li);
      return;
    }
    for (const s of sensors) {
      const li = document.createElement("li");
      const state = s.alive === false ? "dead" : s.stale ? "stale" : "live";
      li.className = `sensor ${state}`;
      li.dataset.sensorId = s.sensor_id;
      li.title = state === "live" ? "publishing" : state === "stale" ? "stale: no recent sample" : "not alive (liveliness lost)";
      const dot = document.createElement("span");
      dot.className = "dot";
      const name = document.createElement("span");
      name.className = "name";
      name.textContent = s.sensor_id;
      if (state !== "live") {
        const b = document.createElement("span");
        b.className = "badge";
        b.textContent = state === "stale" ? "STALE" : "DEAD";
        name.append(b);
      }
      const rate = document.createElement("span");
      rate.className = "rate";
      rate.textContent = `${fmt(s.fused_per_s)} /s`;
      const detail = document.createElement("span");
      detail.className = "detail";
      detail.textContent = `dropped ${fmt(s.samples_dropped, 0)}`;
      li.append(dot, name, rate, detail);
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
      if (!hadBounds && mapBounds) fitMap();  // first data: frame it
      showSensors(s.sensors);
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
  $("fit").addEventListener("click", fitMap);

  // For people in devtools and for the end-to-end test.
  window.tesseraViewer = { map, toLatLng: (x, y) => pyr && toLatLng(pyr, x, y), pyramid: () => pyr };

  pollStatus();
  setInterval(pollStatus, kStatusPeriodMs);
  connect();
})();
