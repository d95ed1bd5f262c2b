// GridFuser with GridResidence::kBackend: the grid of the region being observed kept
// on the backend (fusion/ResidentGrid.h), the WorldGrid fed from its read-backs.
//
// Per fuseBatch() call: every item is admitted in order on the host (the sequence,
// stamp and footprint rules, the shard's ownership), exactly as the host path does;
// the models that fit the resident region are added there in one addModels() call
// (one upload and few draws on a GPU), and only the chunks they changed are read back
// and written into the WorldGrid. A model that does not fit first moves the region
// (the pending models flushed, the new square loaded from the WorldGrid) or, when it
// cannot move yet or the footprint is larger than the square, is warped and added on
// the host after the pending models, and its cells are written back. done(i) comes
// in item order once item i is in the grid: at the flush after it. With
// ResidentReadBack::kPipelined the read-back of a flush is only queued there and is
// written into the WorldGrid at the next flush (after that flush's draws are queued)
// or at syncResident(), and before anything else reads or changes the WorldGrid or
// the square (a move, a model on the host, eviction).
//
// Unknown cells. The backend's grid holds unknown as 0; the WorldGrid keeps NaN for a
// cell never observed. A read-back cell whose value equals the host's (0 for unknown)
// is left as it is, so an unknown cell stays unknown until a model changes it. (A
// cell first observed in a batch whose updates sum to exactly 0 therefore stays
// unknown, where the host path would make it a known 0.)
#include <algorithm>
#include <cmath>
#include <set>

#include "core/Check.h"
#include "core/Clock.h"
#include "fusion/GridFuser.h"

namespace tessera {

namespace {
bool Inside(const CellBounds& inner, const CellBounds& outer) {
  return inner.min_x >= outer.min_x && inner.min_y >= outer.min_y && inner.max_x <= outer.max_x &&
         inner.max_y <= outer.max_y;
}
bool AllFinite(const PolarModel& m) {
  for (int b = 0; b < m.beams().beam_count; ++b)
    for (int i = 0; i < m.radial().cell_count; ++i)
      if (!std::isfinite(m.at(b, i))) return false;
  return true;
}
int64_t FloorToChunk(int64_t v) {
  const int64_t c = WorldGrid::kChunkCells;
  return (v >= 0 ? v / c : -((-v + c - 1) / c)) * c;
}
}  // namespace

Status GridFuser::loadResidentRegion(const CellBounds& around) {
  const int64_t side = options_.resident_region_cells;
  const int64_t cx = (around.min_x + around.max_x) / 2, cy = (around.min_y + around.max_y) / 2;
  CellBounds r;
  r.min_x = FloorToChunk(cx - side / 2);
  r.min_y = FloorToChunk(cy - side / 2);
  r.max_x = r.min_x + side;
  r.max_y = r.min_y + side;
  const CellBounds old = resident_region_;
  const CellBounds kept = Intersect(old, r);
  resident_region_ = CellBounds{};
  if (!kept.empty()) {
    // The overlap stays where it is (equal to the WorldGrid's: every read-back was
    // collected before a move); only the strips around it come from the host.
    if (auto s = resident_->moveGrid(r); !s) return s;
    resident_region_ = r;
    const CellBounds strips[4] = {{r.min_x, r.min_y, r.max_x, kept.min_y},
                                  {r.min_x, kept.max_y, r.max_x, r.max_y},
                                  {r.min_x, kept.min_y, kept.min_x, kept.max_y},
                                  {kept.max_x, kept.min_y, r.max_x, kept.max_y}};
    for (const CellBounds& strip : strips)
      if (auto s = writeResident(strip); !s) {
        resident_region_ = CellBounds{};
        return s;
      }
    models_since_load_ = 0;
    ++counters_.resident_region_loads;
    ++counters_.resident_region_moves;
    return OkStatus();
  }
  GridPatch p;
  p.reset(r, options_.cell_m);
  const int64_t n = WorldGrid::kChunkCells;
  for (int64_t y0 = r.min_y; y0 < r.max_y; y0 += n)
    for (int64_t x0 = r.min_x; x0 < r.max_x; x0 += n) {
      const WorldGrid::Chunk* c = grid_.findChunk(WorldGrid::ChunkOf(x0, y0));
      if (c == nullptr) continue;
      for (int64_t ly = 0; ly < n; ++ly) {
        float* row = p.values.data() + (y0 - r.min_y + ly) * p.width() + (x0 - r.min_x);
        const float* src = c->data() + ly * n;
        for (int64_t lx = 0; lx < n; ++lx) row[lx] = std::isnan(src[lx]) ? 0.0f : src[lx];
      }
    }
  if (auto s = resident_->loadGrid(p); !s) return s;
  resident_region_ = r;
  models_since_load_ = 0;
  ++counters_.resident_region_loads;
  return OkStatus();
}

Status GridFuser::writeResident(const CellBounds& bounds) {
  const CellBounds b = Intersect(bounds, resident_region_);
  if (b.empty()) return OkStatus();
  GridPatch p;
  p.reset(b, options_.cell_m);  // zeros: unknown, and chunks the host does not hold
  const int64_t n = WorldGrid::kChunkCells;
  const ChunkKey lo = WorldGrid::ChunkOf(b.min_x, b.min_y), hi = WorldGrid::ChunkOf(b.max_x - 1, b.max_y - 1);
  for (int32_t ky = lo.cy; ky <= hi.cy; ++ky)
    for (int32_t kx = lo.cx; kx <= hi.cx; ++kx) {
      const WorldGrid::Chunk* c = grid_.findChunk({kx, ky});
      if (c == nullptr) continue;
      const CellBounds part = Intersect(WorldGrid::BoundsOf({kx, ky}), b);
      const int64_t x0 = int64_t{kx} * n, y0 = int64_t{ky} * n;
      for (int64_t iy = part.min_y; iy < part.max_y; ++iy) {
        const float* src = c->data() + (iy - y0) * n;
        float* dst = p.values.data() + (iy - b.min_y) * p.width() + (part.min_x - b.min_x);
        for (int64_t ix = part.min_x; ix < part.max_x; ++ix, ++dst) *dst = std::isnan(src[ix - x0]) ? 0.0f : src[ix - x0];
      }
    }
  return resident_->writeCells(p);
}

Status GridFuser::readBackResident(std::span<const CellBounds> changed, size_t models) {
  std::set<ChunkKey> key_set;
  for (const CellBounds& c : changed) {
    const CellBounds b = Intersect(c, resident_region_);
    if (b.empty()) continue;
    const ChunkKey lo = WorldGrid::ChunkOf(b.min_x, b.min_y), hi = WorldGrid::ChunkOf(b.max_x - 1, b.max_y - 1);
    for (int32_t cy = lo.cy; cy <= hi.cy; ++cy)
      for (int32_t cx = lo.cx; cx <= hi.cx; ++cx)
        if (!shard_ || shard_->ownsChunk({cx, cy})) key_set.insert({cx, cy});
  }
  if (key_set.empty()) return OkStatus();
  std::vector<ChunkKey> keys(key_set.begin(), key_set.end());
  std::vector<CellBounds> regions;
  regions.reserve(keys.size());
  for (const ChunkKey& k : keys) regions.push_back(WorldGrid::BoundsOf(k));  // inside: the region is chunk-aligned
  if (options_.resident_read_back == ResidentReadBack::kSynchronous) {
    auto patches = resident_->readCells(regions);
    if (!patches) return patches.error();
    writeReadBack(keys, *patches);
    return OkStatus();
  }
  TESSERA_CHECK(!readback_pending_);  // every caller collected the last one first
  if (auto s = resident_->startReadCells(regions); !s) return s;
  readback_keys_ = std::move(keys);
  readback_models_ = models;
  readback_pending_ = true;
  return OkStatus();
}

void GridFuser::writeReadBack(const std::vector<ChunkKey>& keys, const std::vector<GridPatch>& patches) {
  TESSERA_CHECK(keys.size() == patches.size());
  const size_t cells = static_cast<size_t>(WorldGrid::kChunkCells) * WorldGrid::kChunkCells;
  for (size_t i = 0; i < keys.size(); ++i) {
    const ChunkKey& k = keys[i];
    const std::vector<float>& gpu = patches[i].values;
    TESSERA_CHECK(gpu.size() == cells);
    const WorldGrid::Chunk* have = grid_.findChunk(k);
    WorldGrid::Chunk* c = nullptr;
    for (size_t j = 0; j < cells; ++j) {
      const float host = have != nullptr ? (*have)[j] : WorldGrid::kUnknown;
      if (gpu[j] == (std::isnan(host) ? 0.0f : host)) continue;
      if (c == nullptr) {
        c = &grid_.chunk(k);  // created on the first change; marks nothing dirty by itself
        grid_.markDirty(k);
      }
      (*c)[j] = gpu[j];
      ++counters_.cells_updated;
    }
  }
}

Status GridFuser::syncResident() {
  if (!readback_pending_) return OkStatus();
  readback_pending_ = false;
  auto patches = resident_->finishReadCells();
  if (!patches) {
    // Those models were reported fused: their cells are lost from the WorldGrid, and
    // counted. The backend's grid is no longer trusted: loaded afresh at the next model.
    ++counters_.resident_batch_failures;
    counters_.resident_models_unread += readback_models_;
    resident_region_ = CellBounds{};
    readback_keys_.clear();
    return MakeError(patches.error().kind, "the resident grid's read-back failed (" + std::to_string(readback_models_) +
                                               " models fused on the GPU are not in the map): " +
                                               patches.error().message);
  }
  writeReadBack(readback_keys_, *patches);
  readback_keys_.clear();
  return OkStatus();
}

void GridFuser::fuseBatchResident(size_t count, const BatchSource& source, const BatchDone& done, StageLaps& laps) {
  struct Pending {
    size_t item;
    const SensorModelSample* sample;
    Status status;
    SensorCounters* sc;  // on the backend: the sensor whose fused count it raised
  };
  std::vector<Pending> pending;
  std::vector<PosedModel> models;
  PreparedUpdate& bookkeeping = scratch_;  // apply()'s counters and sensor state, no cells
  auto flush = [&] {
    if (!models.empty()) {
      laps.lap(FusionStage::kQueue, MonotonicClockNs());
      const int64_t t0 = MonotonicClockNs();
      Status st = OkStatus();
      auto changed = resident_->addModels(models);
      const int64_t t1 = MonotonicClockNs();
      laps.lap(FusionStage::kWarp, t1);
      if (!changed) {
        st = changed.error();
      } else {
        for (const CellBounds& c : *changed)
          if (!c.empty()) counters_.cells_warped += static_cast<uint64_t>((c.max_x - c.min_x) * (c.max_y - c.min_y));
        // The last batch's copy, queued before these draws, is done or nearly: collected
        // now, while the backend draws this batch; then this batch's copy is queued.
        st = syncResident();
        if (st.ok()) st = readBackResident(*changed, models.size());
      }
      laps.lap(FusionStage::kAdd, MonotonicClockNs());
      const double per_model_ms = static_cast<double>(t1 - t0) * 1e-6 / static_cast<double>(models.size());
      for (size_t m = 0; m < models.size(); ++m) warp_ms_.add(per_model_ms);
      if (st.ok()) {
        counters_.resident_models += models.size();
      } else {
        // The backend failed (an environment failure): what it holds is unknown, so the
        // batch's models are rejected with its error and the region is loaded afresh
        // from the WorldGrid at the next model. Their sensors' sequence and stamp stay
        // advanced, as for any rejected model that passed the rules.
        ++counters_.resident_batch_failures;
        resident_region_ = CellBounds{};
        for (Pending& p : pending) {
          if (p.sc == nullptr) continue;
          --p.sc->fused;
          --counters_.fused;
          ++p.sc->rejected;
          ++counters_.rejected;
          p.status = MakeError(st.error().kind, "the resident grid failed: " + st.error().message);
        }
      }
      models.clear();
    }
    for (const Pending& p : pending) done(p.item, p.sample, p.status);
    pending.clear();
  };
  for (size_t i = 0; i < count; ++i) {
    laps.lap(FusionStage::kQueue, MonotonicClockNs());
    Expected<const SensorModelSample*> got = source(i);
    laps.lap(FusionStage::kDecode, MonotonicClockNs());
    if (!got) {
      pending.push_back({i, nullptr, got.error(), nullptr});
      continue;
    }
    if (*got == nullptr) {
      pending.push_back({i, nullptr, OkStatus(), nullptr});
      continue;
    }
    const SensorModelSample& sample = **got;
    SensorCounters* sc = nullptr;
    if (auto e = admit(sample, &sc)) {
      pending.push_back({i, &sample, *e, nullptr});
      continue;
    }
    // prepare()'s checks on the sample alone, without its warp.
    bookkeeping.warped = true;
    bookkeeping.empty_footprint = false;
    bookkeeping.foreign = false;
    bookkeeping.error.reset();
    bookkeeping.sparse.clear(options_.cell_m);
    bookkeeping.band_count = 0;
    bookkeeping.safety.clear();
    bookkeeping.cells_warped = 0;
    const Pose2 T_world_sensor = sample.T_world_sensor();
    const CellBounds fp = ModelFootprint(sample.model, T_world_sensor, options_.cell_m);
    const double cells =
        fp.empty() ? 0.0 : static_cast<double>(fp.max_x - fp.min_x) * static_cast<double>(fp.max_y - fp.min_y);
    if (fp.empty()) {
      (shard_ ? bookkeeping.foreign : bookkeeping.empty_footprint) = true;
    } else if (cells > options_.max_footprint_cells) {
      bookkeeping.error = MakeError(ErrorKind::kOutOfRange,
                                    "footprint of " + std::to_string(cells) + " cells exceeds max_footprint_cells");
    } else if (shard_) {
      shard_->ownedBands(fp, bookkeeping.band_bounds);
      bookkeeping.foreign = bookkeeping.band_bounds.empty();
    }
    if (!bookkeeping.foreign && !bookkeeping.empty_footprint && !bookkeeping.error && !AllFinite(sample.model))
      bookkeeping.error = MakeError(ErrorKind::kInvalidArgument,
                                    "model values must be finite on the resident grid (a probability of 0 or 1?)");
    if (bookkeeping.foreign || bookkeeping.empty_footprint || bookkeeping.error) {
      pending.push_back({i, &sample, apply(sample, *sc, bookkeeping), nullptr});
      continue;
    }
    // A square placed on chunk borders around the footprint holds it when it is a
    // chunk narrower than the square.
    const int64_t room = options_.resident_region_cells - WorldGrid::kChunkCells;
    const bool fits = fp.max_x - fp.min_x <= room && fp.max_y - fp.min_y <= room;
    // Safety radius: the worst case near the sensor is the host's (GridFuser.h); such
    // a model goes to the host whole.
    const bool on_backend = fits && options_.safety_radius_m == 0.0;
    if (on_backend && !Inside(fp, resident_region_) &&
        (resident_region_.empty() ||
         models_since_load_ >= static_cast<uint64_t>(options_.resident_min_models_between_moves))) {
      flush();
      // The WorldGrid must hold every model before the square is loaded from it.
      (void)syncResident();  // a failure is counted, and the square loaded below anyway
      if (!loadResidentRegion(fp)) ++counters_.resident_batch_failures;  // then to the host, below
    }
    if (on_backend && Inside(fp, resident_region_)) {
      // Its counters and sensor state now, so that the next sample of its sensor is
      // judged against it; its cells at the flush.
      bookkeeping.empty_footprint = true;
      (void)apply(sample, *sc, bookkeeping);
      models.push_back({&sample.model, T_world_sensor});
      pending.push_back({i, &sample, OkStatus(), sc});
      ++models_since_load_;
      continue;
    }
    // On the host, after the pending models (the grid's order is the items' order),
    // with the lane's own warp; then its cells on the backend too.
    flush();
    // The host adds to the WorldGrid and writes its cells back: the read-back in flight,
    // which holds those cells as they were, goes in first.
    (void)syncResident();  // a failure is counted; the model is still added on the host
    ++counters_.resident_host_fallbacks;
    laps.lap(FusionStage::kQueue, MonotonicClockNs());
    prepare(sample, *lanes_.front(), scratch_);
    laps.lap(FusionStage::kWarp, MonotonicClockNs());
    Status st = apply(sample, *sc, scratch_);
    if (st.ok() && !resident_region_.empty()) {
      CellBounds touched = scratch_.sparse.bounds();
      for (size_t b = 0; b < scratch_.band_count; ++b) touched = Union(touched, scratch_.bands[b].bounds());
      for (const PreparedUpdate::SafetyCell& c : scratch_.safety)
        touched = Union(touched, CellBounds{c.ix, c.iy, c.ix + 1, c.iy + 1});
      if (!writeResident(touched)) {
        ++counters_.resident_batch_failures;
        resident_region_ = CellBounds{};
      }
    }
    laps.lap(FusionStage::kAdd, MonotonicClockNs());
    pending.push_back({i, &sample, st, nullptr});
    flush();
  }
  flush();
  laps.lap(FusionStage::kQueue, MonotonicClockNs());
}

}  // namespace tessera
