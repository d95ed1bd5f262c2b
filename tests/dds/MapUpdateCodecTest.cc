// tessera/map_update on the wire: the run-length encoding round-trips exactly, and
// every kind of bad sample is rejected whole with a reason.
#include "dds/MapUpdateCodec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace tessera {
namespace {

MapUpdate Sample() {
  MapUpdate u;
  u.session_id = 0xfeedfacecafebeefull;
  u.sequence = 3;
  u.stamp_ns = 123;
  u.cell_m = 0.05;
  u.clamp_log_odds = 7.0f;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> v(-14.0f, 14.0f);
  for (int c = 0; c < 3; ++c) {
    ChunkDelta d;
    d.key = {c - 1, 2 * c};
    d.revision = 10 + static_cast<uint64_t>(c);
    d.previous_revision = c == 0 ? 0 : 5;
    d.delta.assign(ChunkDelta::kCells, 0.0f);
    for (int i = 0; i < ChunkDelta::kCells; ++i)
      if ((i / 37 + c) % 3 == 0) d.delta[static_cast<size_t>(i)] = v(rng);
    d.delta[0] = c == 1 ? 1.0f : 0.0f;       // a value run at cell 0
    d.delta[4095] = c == 2 ? -1.0f : 0.0f;   // and at the last cell
    for (int y = 0; y < 64; y += 3) d.newly_observed[static_cast<size_t>(y)] = 0xF0F0F0F0F0F0F0F0ull >> c;
    if (c == 0) d.newly_observed.fill(0);  // none: observed_runs stays empty
    u.chunks.push_back(std::move(d));
  }
  return u;
}

TEST(MapUpdateCodec, RoundTripIsExact) {
  const MapUpdate u = Sample();
  msg::MapUpdate m;
  EncodeMapUpdate(u, m);
  EXPECT_TRUE(m.chunks()[0].observed_runs().empty());
  auto d = DecodeMapUpdate(m, MapUpdateLimits{});
  ASSERT_TRUE(d.ok()) << d.error().ToString();
  EXPECT_EQ(d->session_id, u.session_id);
  EXPECT_EQ(d->sequence, u.sequence);
  EXPECT_EQ(d->stamp_ns, u.stamp_ns);
  ASSERT_EQ(d->chunks.size(), u.chunks.size());
  for (size_t c = 0; c < u.chunks.size(); ++c) {
    EXPECT_EQ(d->chunks[c].key, u.chunks[c].key);
    EXPECT_EQ(d->chunks[c].revision, u.chunks[c].revision);
    EXPECT_EQ(d->chunks[c].previous_revision, u.chunks[c].previous_revision);
    EXPECT_EQ(d->chunks[c].delta, u.chunks[c].delta);  // bit for bit: never quantised
    EXPECT_EQ(d->chunks[c].newly_observed, u.chunks[c].newly_observed);
  }
  // Zero runs make it compact: far fewer values than cells.
  EXPECT_LT(m.chunks()[0].delta_values().size(), 2000u);
}

TEST(MapUpdateCodec, BadSamplesAreRejectedWithAReason) {
  msg::MapUpdate good;
  EncodeMapUpdate(Sample(), good);
  struct Case {
    const char* what;
    std::function<void(msg::MapUpdate&)> spoil;
    const char* expect;
  };
  const std::vector<Case> cases = {
      {"session 0", [](msg::MapUpdate& m) { m.session_id(0); }, "session_id"},
      {"sequence 0", [](msg::MapUpdate& m) { m.sequence_number(0); }, "sequence"},
      {"chunk size", [](msg::MapUpdate& m) { m.chunk_cells(32); }, "chunk_cells"},
      {"cell size", [](msg::MapUpdate& m) { m.cell_m(0.1); }, "cell_m"},
      {"nan cell size", [](msg::MapUpdate& m) { m.cell_m(std::nan("")); }, "cell_m"},
      {"clamp", [](msg::MapUpdate& m) { m.clamp_log_odds(-1.0f); }, "clamp"},
      {"inf clamp", [](msg::MapUpdate& m) { m.clamp_log_odds(INFINITY); }, "clamp"},
      {"key", [](msg::MapUpdate& m) { m.chunks()[1].cx((1 << 23) + 1); }, "key"},
      {"negative key", [](msg::MapUpdate& m) { m.chunks()[1].cy(-(1 << 30)); }, "key"},
      {"duplicate", [](msg::MapUpdate& m) { m.chunks()[2].cx(m.chunks()[0].cx()), m.chunks()[2].cy(m.chunks()[0].cy()); }, "twice"},
      {"nan delta", [](msg::MapUpdate& m) { m.chunks()[2].delta_values()[3] = std::nanf(""); }, "non-finite"},
      {"inf delta", [](msg::MapUpdate& m) { m.chunks()[2].delta_values()[3] = INFINITY; }, "non-finite"},
      {"big delta", [](msg::MapUpdate& m) { m.chunks()[2].delta_values()[3] = 14.5f; }, "2 * clamp"},
      {"short runs", [](msg::MapUpdate& m) { m.chunks()[1].delta_runs().back() -= 1; }, "cover"},
      {"long runs", [](msg::MapUpdate& m) { m.chunks()[1].delta_runs().back() += 1; }, "exceed"},
      {"extra values", [](msg::MapUpdate& m) { m.chunks()[1].delta_values().push_back(1.0f); }, "delta_values"},
      {"missing values", [](msg::MapUpdate& m) { m.chunks()[1].delta_values().pop_back(); }, "delta_values"},
      {"observed runs", [](msg::MapUpdate& m) { m.chunks()[1].observed_runs().back() += 1; }, "observed runs"},
      {"short observed runs", [](msg::MapUpdate& m) { m.chunks()[1].observed_runs() = {1, 2}; }, "observed runs"},
      {"previous revision", [](msg::MapUpdate& m) { m.chunks()[1].previous_revision(m.chunks()[1].revision()); }, "previous_revision"},
      {"too many chunks", [](msg::MapUpdate& m) { m.chunks().resize(1025, m.chunks()[0]); }, "chunks"},
  };
  for (const Case& c : cases) {
    msg::MapUpdate m = good;
    c.spoil(m);
    auto d = DecodeMapUpdate(m, MapUpdateLimits{});
    ASSERT_FALSE(d.ok()) << c.what;
    EXPECT_NE(d.error().message.find(c.expect), std::string::npos) << c.what << ": " << d.error().ToString();
  }
}

TEST(MapDeltaTracker, DeltasLeadFromThePreviousPublicationToNow) {
  MapDeltaTracker t;
  std::vector<float> chunk(ChunkDelta::kCells, WorldGrid::kUnknown);
  chunk[5] = 2.0f;
  chunk[6] = 0.0f;  // observed, 0
  ChunkDelta d;
  ASSERT_TRUE(t.diff({1, 1}, chunk.data(), 1, d));
  EXPECT_EQ(d.delta[5], 2.0f);
  EXPECT_EQ(d.delta[6], 0.0f);
  EXPECT_TRUE(d.newlyObserved(5, 0));
  EXPECT_TRUE(d.newlyObserved(6, 0));
  EXPECT_EQ(d.newlyObservedCount(), 2);
  EXPECT_FALSE(t.diff({1, 1}, chunk.data(), 2, d));  // nothing changed
  chunk[5] = 7.0f;
  ASSERT_TRUE(t.diff({1, 1}, chunk.data(), 3, d));
  EXPECT_EQ(d.delta[5], 5.0f);
  EXPECT_EQ(d.newlyObservedCount(), 0);
  EXPECT_EQ(d.revision, 3u);
  EXPECT_EQ(d.previous_revision, 1u);  // revision 2 sent nothing
  t.forget({1, 1});  // evicted: the next publication starts from unknown
  ASSERT_TRUE(t.diff({1, 1}, chunk.data(), 4, d));
  EXPECT_EQ(d.previous_revision, 0u);
  EXPECT_EQ(d.delta[5], 7.0f);
  EXPECT_EQ(d.newlyObservedCount(), 2);
}

}  // namespace
}  // namespace tessera
