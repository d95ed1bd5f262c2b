-- wrk script: GET random tiles over every zoom of the pyramid (docs/gateway.md).
-- MAX_ZOOM (environment) is the pyramid's Z; each request picks a zoom uniformly,
-- then a tile uniformly at that zoom, so coarse and fine tiles are both exercised.
local max_zoom = tonumber(os.getenv("MAX_ZOOM") or "3")
local counter = 0

function setup(thread)
  counter = counter + 1
  thread:set("seed", counter)
end

function init(args)
  math.randomseed(seed or 1)
end

function request()
  local z = math.random(0, max_zoom)
  local n = 2 ^ z
  local x = math.random(0, n - 1)
  local y = math.random(0, n - 1)
  return wrk.format("GET", string.format("/tiles/%d/%d/%d.png", z, x, y))
end

function done(summary, latency, requests)
  local s = summary.duration / 1e6
  io.write(string.format("tiles/s %.0f  p50 %.2f ms  p99 %.2f ms  errors %d (non-2xx %d)\n",
    summary.requests / s, latency:percentile(50) / 1000, latency:percentile(99) / 1000,
    summary.errors.connect + summary.errors.read + summary.errors.write + summary.errors.timeout,
    summary.errors.status))
end
