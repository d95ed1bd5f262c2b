#include "dds/MapUpdateCodec.h"

#include <cmath>
#include <set>
#include <string>

namespace tessera {

namespace {
constexpr int kChunkCells = WorldGrid::kChunkCells;
constexpr int kCells = ChunkDelta::kCells;

Error Bad(ErrorKind kind, const std::string& what) { return MakeError(kind, "map update: " + what); }

// Runs of alternating false/true states over kCells cells, starting with false.
template <class IsSet>
std::vector<uint16_t> Runs(IsSet is_set) {
  std::vector<uint16_t> runs;
  bool state = false;
  uint16_t len = 0;
  for (int i = 0; i < kCells; ++i) {
    if (is_set(i) != state) {
      runs.push_back(len);
      state = !state;
      len = 0;
    }
    ++len;
  }
  runs.push_back(len);
  return runs;
}
}  // namespace

Status MapUpdateLimits::validate() const {
  if (!(cell_m > 0.0) || !std::isfinite(cell_m)) return MakeError(ErrorKind::kInvalidArgument, "cell_m must be > 0");
  if (!(max_clamp_log_odds > 0.0f) || !std::isfinite(max_clamp_log_odds))
    return MakeError(ErrorKind::kInvalidArgument, "max_clamp_log_odds must be > 0");
  if (max_chunks == 0) return MakeError(ErrorKind::kInvalidArgument, "max_chunks must be >= 1");
  if (max_abs_chunk_index <= 0 || max_abs_chunk_index > (1 << 23))
    return MakeError(ErrorKind::kInvalidArgument, "max_abs_chunk_index must be in 1..2^23");
  return OkStatus();
}

void EncodeMapUpdate(const MapUpdate& in, msg::MapUpdate& out) {
  out.session_id(in.session_id);
  out.sequence_number(in.sequence);
  out.stamp_ns(in.stamp_ns);
  out.cell_m(in.cell_m);
  out.clamp_log_odds(in.clamp_log_odds);
  out.chunk_cells(static_cast<uint16_t>(kChunkCells));
  out.chunks().resize(in.chunks.size());
  for (size_t c = 0; c < in.chunks.size(); ++c) {
    const ChunkDelta& d = in.chunks[c];
    msg::MapDeltaChunk& m = out.chunks()[c];
    m.cx(d.key.cx);
    m.cy(d.key.cy);
    m.revision(d.revision);
    m.previous_revision(d.previous_revision);
    m.delta_runs(Runs([&](int i) { return d.delta[static_cast<size_t>(i)] != 0.0f; }));
    m.delta_values().clear();
    for (float v : d.delta)
      if (v != 0.0f) m.delta_values().push_back(v);
    if (d.newlyObservedCount() == 0) m.observed_runs().clear();
    else m.observed_runs(Runs([&](int i) { return d.newlyObserved(i % kChunkCells, i / kChunkCells); }));
  }
}

Expected<MapUpdate> DecodeMapUpdate(const msg::MapUpdate& in, const MapUpdateLimits& limits) {
  if (in.session_id() == 0) return Bad(ErrorKind::kInvalidArgument, "session_id 0");
  if (in.sequence_number() == 0) return Bad(ErrorKind::kInvalidArgument, "sequence 0 (sequences start at 1)");
  // Fusion's wall clock, shown in status only: order is (session, sequence), never the
  // stamp, so a stamp far ahead of the gateway's clock (another host's) is kept as
  // sent; one before 1970 is no clock at all (as tessera/grid's, dds/GridCodec.cc).
  if (in.stamp_ns() < 0) return Bad(ErrorKind::kOutOfRange, "negative stamp_ns " + std::to_string(in.stamp_ns()));
  if (in.chunk_cells() != kChunkCells)
    return Bad(ErrorKind::kInconsistent, "chunk_cells " + std::to_string(in.chunk_cells()) + ", expected 64");
  if (!std::isfinite(in.cell_m()) || std::abs(in.cell_m() - limits.cell_m) > 1e-9 * limits.cell_m)
    return Bad(ErrorKind::kOutOfRange,
               "cell_m " + std::to_string(in.cell_m()) + " differs from the gateway's " + std::to_string(limits.cell_m));
  const float clamp = in.clamp_log_odds();
  if (!std::isfinite(clamp) || !(clamp > 0.0f) || clamp > limits.max_clamp_log_odds)
    return Bad(ErrorKind::kOutOfRange, "clamp_log_odds " + std::to_string(clamp) + " outside (0, " +
                                           std::to_string(limits.max_clamp_log_odds) + "]");
  if (in.chunks().size() > limits.max_chunks)
    return Bad(ErrorKind::kInconsistent,
               std::to_string(in.chunks().size()) + " chunks, at most " + std::to_string(limits.max_chunks));
  const float max_delta = 2.0f * clamp * (1.0f + 1e-6f);
  MapUpdate out;
  out.session_id = in.session_id();
  out.sequence = in.sequence_number();
  out.stamp_ns = in.stamp_ns();
  out.cell_m = in.cell_m();
  out.clamp_log_odds = clamp;
  out.chunks.resize(in.chunks().size());
  std::set<ChunkKey> seen;
  for (size_t c = 0; c < in.chunks().size(); ++c) {
    const msg::MapDeltaChunk& m = in.chunks()[c];
    const std::string where = "chunk " + std::to_string(c) + " (" + std::to_string(m.cx()) + ", " +
                              std::to_string(m.cy()) + "): ";
    if (std::abs(static_cast<int64_t>(m.cx())) > limits.max_abs_chunk_index ||
        std::abs(static_cast<int64_t>(m.cy())) > limits.max_abs_chunk_index)
      return Bad(ErrorKind::kOutOfRange, where + "key beyond +-" + std::to_string(limits.max_abs_chunk_index));
    const ChunkKey key{m.cx(), m.cy()};
    if (!seen.insert(key).second) return Bad(ErrorKind::kInconsistent, where + "appears twice");
    ChunkDelta& d = out.chunks[c];
    d.key = key;
    d.revision = m.revision();
    d.previous_revision = m.previous_revision();
    if (d.previous_revision >= d.revision && d.previous_revision != 0)
      return Bad(ErrorKind::kInconsistent, where + "previous_revision not below revision");
    d.delta.assign(kCells, 0.0f);
    // Delta runs: zero, non-zero, zero, ...; the values fill the non-zero runs.
    if (m.delta_runs().size() > static_cast<size_t>(kCells) + 1)
      return Bad(ErrorKind::kInconsistent, where + "too many delta runs");
    size_t at = 0, value = 0;
    for (size_t r = 0; r < m.delta_runs().size(); ++r) {
      const size_t len = m.delta_runs()[r];
      if (at + len > static_cast<size_t>(kCells)) return Bad(ErrorKind::kInconsistent, where + "delta runs exceed 4096 cells");
      if (r % 2 == 1) {
        if (value + len > m.delta_values().size())
          return Bad(ErrorKind::kInconsistent, where + "fewer delta_values than the runs say");
        for (size_t i = 0; i < len; ++i) {
          const float v = m.delta_values()[value + i];
          if (!std::isfinite(v)) return Bad(ErrorKind::kInvalidArgument, where + "non-finite delta");
          if (std::abs(v) > max_delta)
            return Bad(ErrorKind::kOutOfRange, where + "|delta| " + std::to_string(std::abs(v)) + " > 2 * clamp");
          d.delta[at + i] = v;
        }
        value += len;
      }
      at += len;
    }
    if (at != static_cast<size_t>(kCells))
      return Bad(ErrorKind::kInconsistent, where + "delta runs cover " + std::to_string(at) + " cells, not 4096");
    if (value != m.delta_values().size())
      return Bad(ErrorKind::kInconsistent, where + std::to_string(m.delta_values().size()) +
                                               " delta_values for runs of " + std::to_string(value));
    // Newly observed runs: not, newly, not, ...
    if (!m.observed_runs().empty()) {
      if (m.observed_runs().size() > static_cast<size_t>(kCells) + 1)
        return Bad(ErrorKind::kInconsistent, where + "too many observed runs");
      at = 0;
      for (size_t r = 0; r < m.observed_runs().size(); ++r) {
        const size_t len = m.observed_runs()[r];
        if (at + len > static_cast<size_t>(kCells))
          return Bad(ErrorKind::kInconsistent, where + "observed runs exceed 4096 cells");
        if (r % 2 == 1)
          for (size_t i = at; i < at + len; ++i)
            d.newly_observed[i / kChunkCells] |= uint64_t{1} << (i % kChunkCells);
        at += len;
      }
      if (at != static_cast<size_t>(kCells))
        return Bad(ErrorKind::kInconsistent, where + "observed runs cover " + std::to_string(at) + " cells, not 4096");
    }
  }
  return out;
}

}  // namespace tessera
