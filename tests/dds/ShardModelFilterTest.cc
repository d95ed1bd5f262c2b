// The content filter that gives a fusion shard only the models that can touch its
// chunks (dds/ShardModelFilter.h):
//  - the footprint read from the wire is ModelFootprint() of the decoded model, cell
//    for cell, and the wire reader refuses what the decoder refuses;
//  - shards fed only what the filter delivers (with the sequence gaps that leaves)
//    together make the unsharded grid bit for bit, count no source gap, keep every
//    sensor lossless and skip as foreign only the sensors' first models;
//  - through real Fast DDS, a shard's filtered reader takes exactly those models.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <optional>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/core/condition/WaitSet.hpp>

#include "SensorModelPubSubTypes.h"
#include "dds/DdsContext.h"
#include "dds/KeyGuardedType.h"
#include "dds/SensorModelCodec.h"
#include "dds/ShardModelFilter.h"
#include "fusion/FusionService.h"
#include "fusion/ModelFootprint.h"
#include "fusion/SamplingWarp.h"
#include "support/FusionTestModels.h"
#include "support/TestIds.h"
#include "support/WaitUntil.h"
#include "tests/fusion/NoteRecordingSink.h"

namespace tessera {
namespace {

using testing_models::TestDecoder;
using testing_models::TestModel;

// A scan as sensors send them: free up to each beam's hit, occupied at it, nothing
// beyond; some beams with no information at all, some saturated. Wide scans span
// several super-tiles, narrow short ones lie in one.
SensorModelSample FilterScan(std::mt19937& rng, const std::string& id, uint64_t seq, double site_m, bool narrow) {
  std::uniform_real_distribution<double> pos(-site_m, site_m), yaw(-M_PI, M_PI), unit(0.0, 1.0);
  SensorModelSample s;
  s.sensor_id = id;
  s.sequence = seq;
  s.stamp_ns = static_cast<int64_t>(seq) * 100'000'000;
  s.T_world_vehicle = {pos(rng), pos(rng), yaw(rng)};
  s.T_vehicle_sensor = {0.3 * unit(rng), -0.2 * unit(rng), yaw(rng)};
  const int beams = narrow ? 3 : 61;
  const double span = narrow ? 0.1 : 1.5 * M_PI;
  const int cells = narrow ? 8 : 60;
  s.model = PolarModel({-0.5 * span, span / (beams - 1), beams, span / (beams - 1)}, {0.1 * unit(rng), 0.5, cells});
  std::uniform_int_distribution<int> hit(narrow ? 2 : 5, cells - 1);
  for (int b = 0; b < beams; ++b) {
    if (unit(rng) < 0.1) continue;  // no information in this beam
    const int h = hit(rng);
    for (int i = 0; i < h; ++i) s.model.at(b, i) = -0.4f;
    s.model.at(b, h) = unit(rng) < 0.05 ? INFINITY : 0.85f;
  }
  return s;
}

msg::SensorModel Encoded(const SensorModelSample& s) {
  msg::SensorModel m;
  EXPECT_TRUE(EncodeSensorModel(s, {}, m).ok());
  return m;
}

TEST(WireModelReach, IsTheDecodedModelsFootprintCellForCell) {
  const unsigned seed = 31;  // fixed: the same models every run
  std::mt19937 rng(seed);
  int informative = 0;
  for (int k = 0; k < 2000; ++k) {
    const msg::SensorModel m = Encoded(FilterScan(rng, "s", 2, 300.0, k % 4 == 0));
    auto decoded = DecodeSensorModel(m);
    ASSERT_TRUE(decoded.ok()) << decoded.error().ToString();
    auto reach = ReadModelReach(m);
    ASSERT_TRUE(reach.ok()) << reach.error().ToString();
    for (double cell_m : {0.05, 0.5}) {
      const CellBounds want = ModelFootprint(decoded->model, decoded->T_world_sensor(), cell_m);
      const CellBounds got = SectorFootprint(reach->beams, reach->informative_range_m, reach->T_world_sensor, cell_m);
      ASSERT_EQ(got.min_x, want.min_x) << "model " << k << " (seed " << seed << ")";
      ASSERT_EQ(got.min_y, want.min_y) << "model " << k;
      ASSERT_EQ(got.max_x, want.max_x) << "model " << k;
      ASSERT_EQ(got.max_y, want.max_y) << "model " << k;
      informative += want.empty() ? 0 : 1;
    }
  }
  EXPECT_GT(informative, 3000);
  // A model with no information anywhere: no footprint either way.
  SensorModelSample empty = FilterScan(rng, "s", 2, 10.0, false);
  empty.model = PolarModel(empty.model.beams(), empty.model.radial());
  auto reach = ReadModelReach(Encoded(empty));
  ASSERT_TRUE(reach.ok());
  EXPECT_EQ(reach->informative_range_m, 0.0);
}

TEST(WireModelReach, RefusesWhatTheDecoderRefuses) {
  std::mt19937 rng(5);
  const msg::SensorModel good = Encoded(FilterScan(rng, "s", 2, 10.0, false));
  std::vector<std::pair<const char*, msg::SensorModel>> bad;
  auto add = [&](const char* what, auto mutate) {
    msg::SensorModel m = good;
    mutate(m);
    bad.emplace_back(what, m);
  };
  add("empty id", [](msg::SensorModel& m) { m.sensor_id(""); });
  add("non-finite pose", [](msg::SensorModel& m) { m.T_world_vehicle().x_m(NAN); });
  add("no beams", [](msg::SensorModel& m) { m.beam_count(0); });
  add("quantum 0", [](msg::SensorModel& m) { m.value_quantum(0.0f); });
  add("run counts short", [](msg::SensorModel& m) { m.beam_run_count().pop_back(); });
  add("values short", [](msg::SensorModel& m) { m.run_value_q().pop_back(); });
  add("runs past cell_count", [](msg::SensorModel& m) { m.run_length()[0] = 60000; });
  add("zero-length run", [](msg::SensorModel& m) { m.run_length()[0] = 0; });
  for (const auto& [what, m] : bad) {
    EXPECT_FALSE(DecodeSensorModel(m).ok()) << what;
    EXPECT_FALSE(ReadModelReach(m).ok()) << what;
  }
}

TEST(ShardFilterExpression, RoundTripsItsParametersAndRefusesAnythingElse) {
  ShardFilterSpec spec;
  spec.partition = {2, 5, 16};
  spec.cell_m = 0.1;  // not exact in binary: the text must carry every digit
  auto back = ParseShardFilter(ShardFilterExpression(), ShardFilterParameters(spec));
  ASSERT_TRUE(back.ok()) << back.error().ToString();
  EXPECT_EQ(back->partition.shard_index, 2);
  EXPECT_EQ(back->partition.shard_count, 5);
  EXPECT_EQ(back->partition.super_tile_chunks, 16);
  EXPECT_EQ(back->cell_m, 0.1);
  const std::string e = ShardFilterExpression();
  EXPECT_FALSE(ParseShardFilter("x > 3", {"0", "2", "8", "0.05"}).ok());
  EXPECT_FALSE(ParseShardFilter(e, {"0", "2", "8"}).ok());
  EXPECT_FALSE(ParseShardFilter(e, {"2", "2", "8", "0.05"}).ok());  // index not below count
  EXPECT_FALSE(ParseShardFilter(e, {"0", "2", "8", "nan"}).ok());
  EXPECT_FALSE(ParseShardFilter(e, {"0", "2", "8", "inf"}).ok());
  EXPECT_FALSE(ParseShardFilter(e, {"0", "2", "8", "-0.05"}).ok());
  EXPECT_FALSE(ParseShardFilter(e, {" 0", "2", "8", "0.05"}).ok());
  EXPECT_FALSE(ParseShardFilter(e, {"0", "2", "8x", "0.05"}).ok());
  EXPECT_FALSE(ParseShardFilter(e, {"0", "2", "8", ""}).ok());
  // Only the cell sizes fusion takes: a tiny one would put every footprint beyond int64.
  EXPECT_FALSE(ParseShardFilter(e, {"0", "2", "8", "1e-18"}).ok());
  EXPECT_FALSE(ParseShardFilter(e, {"0", "2", "8", "11"}).ok());
  EXPECT_TRUE(ParseShardFilter(e, {"0", "2", "8", "0.001"}).ok());
  EXPECT_TRUE(ParseShardFilter(e, {"0", "2", "8", "10"}).ok());
}

TEST(JudgeModelForShard, FirstModelsAndInvalidOnesGoToEveryShardEmptyOnesToNone) {
  std::mt19937 rng(9);
  const ShardPartition p0({0, 2, 8}), p1({1, 2, 8});
  SensorModelSample s = FilterScan(rng, "s", 1, 10.0, false);
  msg::SensorModel first = Encoded(s);
  EXPECT_EQ(JudgeModelForShard(first, p0, 0.05), ShardVerdict::kFirstModel);
  EXPECT_EQ(JudgeModelForShard(first, p1, 0.05), ShardVerdict::kFirstModel);
  msg::SensorModel invalid = first;
  invalid.sequence_number(2);
  invalid.value_quantum(NAN);
  EXPECT_EQ(JudgeModelForShard(invalid, p0, 0.05), ShardVerdict::kInvalid);
  EXPECT_EQ(JudgeModelForShard(invalid, p1, 0.05), ShardVerdict::kInvalid);
  // A pose the fuser refuses (beyond 1e7 m): every shard gets it to refuse and count.
  msg::SensorModel far = first;
  far.sequence_number(2);
  far.T_world_vehicle().x_m(1e9);
  EXPECT_EQ(JudgeModelForShard(far, p0, 0.05), ShardVerdict::kInvalid);
  EXPECT_EQ(JudgeModelForShard(far, p1, 0.05), ShardVerdict::kInvalid);
  // A first range of 1e300 m: a footprint clamped into int64 (no overflow), over both
  // shards' chunks, so both get it (and refuse it as too large).
  msg::SensorModel remote = first;
  remote.sequence_number(2);
  remote.first_range_m(1e300);
  EXPECT_EQ(JudgeModelForShard(remote, p0, 0.05), ShardVerdict::kTouches);
  EXPECT_EQ(JudgeModelForShard(remote, p1, 0.05), ShardVerdict::kTouches);
  s.sequence = 2;
  s.model = PolarModel(s.model.beams(), s.model.radial());  // nothing informative
  EXPECT_EQ(JudgeModelForShard(Encoded(s), p0, 0.05), ShardVerdict::kElsewhere);
  EXPECT_EQ(JudgeModelForShard(Encoded(s), p1, 0.05), ShardVerdict::kElsewhere);
}

// Shards fed only what their filter delivers, against one unsharded service fed
// everything: the same decoded samples (quantised once, by the encoder), so the
// union of the shards' grids must be the unsharded grid bit for bit.
class FilteredShards : public ::testing::TestWithParam<int> {
 protected:
  struct Instance {
    NoteRecordingSink sink;
    std::unique_ptr<FusionService> service;
  };
  std::unique_ptr<Instance> Make(std::optional<ShardPartitionOptions> shard, ModelDelivery delivery) {
    FusionServiceOptions o;
    o.fuser.cell_m = kCellM;
    o.fuser.shard = shard;
    o.delivery = delivery;
    o.evict_radius_m = 0.0;  // eviction depends on each grid's chunk count: off, to compare whole grids
    EXPECT_TRUE(o.validate().ok()) << o.validate().error().ToString();
    std::vector<std::unique_ptr<WarpBackend>> lanes;
    lanes.push_back(std::make_unique<SamplingWarp>());
    auto s = std::make_unique<Instance>();
    FusionClock clock{[this] { return wall_ns_; }, [this] { return mono_ns_; }};
    s->service = std::make_unique<FusionService>(o, std::move(lanes), decoder_, s->sink, clock);
    s->service->start(mono_ns_);
    return s;
  }
  static constexpr double kCellM = 0.5;  // chunks of 32 m, super-tiles of 256 m
  int64_t wall_ns_ = 1'000'000'000'000, mono_ns_ = 5'000'000'000;
  TestDecoder decoder_;
};

TEST_P(FilteredShards, TogetherMakeTheUnshardedGridWithNoGapsCountedAsLoss) {
  const int n = GetParam();
  auto whole = Make(std::nullopt, ModelDelivery::kEvery);
  std::vector<std::unique_ptr<Instance>> shards;
  std::vector<ShardPartition> parts;
  for (int i = 0; i < n; ++i) {
    shards.push_back(Make(ShardPartitionOptions{i, n, 8}, ModelDelivery::kShardFiltered));
    parts.emplace_back(ShardPartitionOptions{i, n, 8});
  }
  const unsigned seed = 77;
  std::mt19937 rng(seed);
  std::vector<uint64_t> delivered(static_cast<size_t>(n), 0), withheld(static_cast<size_t>(n), 0),
      first_foreign(static_cast<size_t>(n), 0);
  const int sensors = 4, per_sensor = 40;
  for (int seq = 1; seq <= per_sensor; ++seq) {
    for (int k = 0; k < sensors; ++k) {
      // Over a site of 1.6 km: most narrow scans touch one shard, wide ones several.
      const msg::SensorModel wire = Encoded(FilterScan(rng, "s" + std::to_string(k), seq, 800.0, (seq + k) % 2 == 0));
      auto sample = DecodeSensorModel(wire);
      ASSERT_TRUE(sample.ok());
      auto feed = [&](Instance& in) {
        auto m = std::make_unique<TestModel>();
        m->sample = *sample;
        in.service->accept(sample->sensor_id, sample->sequence, WriterKey{static_cast<uint8_t>(k + 1)}, std::move(m),
                           wall_ns_, mono_ns_);
      };
      feed(*whole);
      const CellBounds fp = ModelFootprint(sample->model, sample->T_world_sensor(), kCellM);
      for (int i = 0; i < n; ++i) {
        const size_t u = static_cast<size_t>(i);
        const ShardVerdict v = JudgeModelForShard(wire, parts[u], kCellM);
        // The filter's verdict is the fuser's own foreign test on the decoded model.
        if (seq > 1) {
          EXPECT_EQ(v == ShardVerdict::kTouches, !fp.empty() && parts[u].touches(fp)) << "seed " << seed;
        }
        if (!Delivers(v)) {
          ++withheld[u];
          continue;
        }
        ++delivered[u];
        if (seq == 1 && (fp.empty() || !parts[u].touches(fp))) ++first_foreign[u];
        feed(*shards[u]);
      }
    }
    wall_ns_ += 100'000'000;
    mono_ns_ += 100'000'000;
    while (whole->service->fuseBatch() > 0) {
    }
    for (auto& s : shards)
      while (s->service->fuseBatch() > 0) {
      }
  }
  whole->service->finish();
  for (auto& s : shards) s->service->finish();

  const FusionStats all = whole->service->stats();
  EXPECT_EQ(all.fused, static_cast<uint64_t>(sensors * per_sensor));
  const WorldGrid& g = whole->service->fuser().grid();
  ASSERT_GT(g.chunkCount(), static_cast<size_t>(2 * n));
  size_t shard_chunks = 0;
  for (int i = 0; i < n; ++i) {
    const size_t u = static_cast<size_t>(i);
    const FusionStats st = shards[u]->service->stats();
    EXPECT_GT(withheld[u], 0u) << "shard " << i << ": the site should leave it models to withhold";
    EXPECT_EQ(st.received, delivered[u]);
    // Only a sensor's first model reaches a shard it cannot touch.
    EXPECT_EQ(st.received_foreign, first_foreign[u]) << "shard " << i;
    uint64_t not_delivered = 0;
    for (const auto& [id, s] : st.sensors) {
      EXPECT_EQ(s.source_gaps, 0u) << id;
      EXPECT_EQ(s.overflow, "back-pressure") << id << ": gaps from the filter are no reason for newest-wins";
      not_delivered += s.not_delivered;
    }
    // Every sequence number withheld is counted as not delivered, but for those after
    // a sensor's last delivered model (no later sample shows the gap).
    EXPECT_LE(not_delivered, withheld[u]);
    EXPECT_GT(not_delivered, 0u);
    shard_chunks += shards[u]->service->fuser().grid().chunkCount();
  }
  EXPECT_EQ(shard_chunks, g.chunkCount()) << "a shard created a chunk the unsharded grid lacks, or one is missing";
  g.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk& expected) {
    const int owner = parts[0].shardOfChunk(k);
    const WorldGrid::Chunk* got = shards[static_cast<size_t>(owner)]->service->fuser().grid().findChunk(k);
    ASSERT_NE(got, nullptr) << "chunk (" << k.cx << ", " << k.cy << ") missing from its shard " << owner;
    // Bit for bit (NaN, never observed, included).
    ASSERT_EQ(std::memcmp(got->data(), expected.data(), expected.size() * sizeof(float)), 0)
        << "chunk (" << k.cx << ", " << k.cy << ") of shard " << owner << " (seed " << seed << ")";
  });
}

INSTANTIATE_TEST_SUITE_P(Shards, FilteredShards, ::testing::Values(2, 3));

// Silence, where the filter withholds a sensor's models: its own status (one a
// second, readings_published growing) says it still publishes, so it is live here;
// once its status stops growing it is silent, as it is unfiltered.
TEST_F(FilteredShards, ASensorWhoseStatusCountsNewModelsIsNotSilent) {
  for (ModelDelivery delivery : {ModelDelivery::kShardFiltered, ModelDelivery::kEvery}) {
    auto shard = Make(ShardPartitionOptions{0, 2, 8}, delivery);
    std::mt19937 rng(1);
    auto m = std::make_unique<TestModel>();
    m->sample = FilterScan(rng, "away", 1, 10.0, false);
    shard->service->accept("away", 1, WriterKey{1}, std::move(m), wall_ns_, mono_ns_);
    shard->service->fuseBatch();
    SourceStatusReport status;
    status.state = "running";
    for (int second = 1; second <= 5; ++second) {
      mono_ns_ += 1'000'000'000;
      wall_ns_ += 1'000'000'000;
      status.received_ns = wall_ns_;
      status.stat.readings_published = 10u * static_cast<uint64_t>(second);
      shard->service->onSourceStatus("away", status);
      shard->service->publishStatus(mono_ns_);
      ASSERT_FALSE(shard->sink.status.empty());
      EXPECT_EQ(shard->sink.status.back().sensors.at(0).stale, delivery == ModelDelivery::kEvery && second > 1)
          << ToString(delivery) << ", second " << second;
    }
    mono_ns_ += 2'600'000'000;  // statuses that no longer count new models
    shard->service->onSourceStatus("away", status);
    shard->service->publishStatus(mono_ns_);
    EXPECT_TRUE(shard->sink.status.back().sensors.at(0).stale) << ToString(delivery);
  }
}

// Real Fast DDS: a writer without the factory (so the shard's participant filters on
// receipt) and a shard's filtered reader. The reader takes the sensor's first model
// and the ones that touch its chunks, nothing else, in order.
TEST(ShardContentFilter, AShardsReaderTakesOnlyTheModelsThatCanTouchItsChunks) {
  DdsOptions o;
  o.domain_id = ClaimTestDomain();
  auto sensor = DdsContext::Create(o);
  auto shard = DdsContext::Create(o);
  ASSERT_TRUE(sensor.ok() && shard.ok());
  const ShardFilterSpec spec{{1, 2, 8}, 0.5};
  ASSERT_TRUE(ShardModelFilterFactory::Instance().registerWith(*(*shard)->participant()).ok());
  ASSERT_TRUE(ShardModelFilterFactory::Instance().registerWith(*(*shard)->participant()).ok()) << "twice is fine";
  auto reader = (*shard)->createFilteredReader(
      TopicKind::kSensorModel, SensorModelTypeSupport(), "",
      DdsContext::ContentFilter{kShardFilterClass, ShardFilterExpression(), ShardFilterParameters(spec)});
  ASSERT_TRUE(reader.ok()) << reader.error().ToString();
  auto writer = (*sensor)->createWriter(TopicKind::kSensorModel, SensorModelTypeSupport());
  ASSERT_TRUE(writer.ok());
  ASSERT_TRUE(WaitForMatch(*writer, 1, 10.0)) << "no match on domain " << o.domain_id;

  const ShardPartition part(spec.partition);
  std::mt19937 rng(3);
  std::vector<uint64_t> expected, got;
  const uint64_t withheld_before = ShardModelFilterFactory::Instance().counters().withheld;
  uint64_t withheld = 0;
  msg::SensorModel sample;
  dds::SampleInfo info;
  // Taken as they come: the reader keeps 16 models per sensor, as fusion's does.
  const auto take = [&] {
    while (TakeNext(*reader, sample, info) == TakeResult::kSample) got.push_back(sample.sequence_number());
  };
  for (uint64_t seq = 1; seq <= 40; ++seq) {
    const msg::SensorModel m = Encoded(FilterScan(rng, "dds", seq, 800.0, true));
    const ShardVerdict v = JudgeModelForShard(m, part, spec.cell_m);
    if (Delivers(v))
      expected.push_back(seq);
    else
      ++withheld;
    msg::SensorModel copy = m;
    // A full history of unacknowledged models refuses a write (the sensors retry, as
    // dds/SensorModelPublisher.cc does); taking makes room.
    ASSERT_TRUE(WaitUntil(10.0, [&] {
      if ((*writer)->write(&copy)) return true;
      take();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      return false;
    })) << "sequence " << seq;
    take();
  }
  ASSERT_GT(withheld, 0u);
  ASSERT_GT(expected.size(), 1u);
  WaitUntil(10.0, [&] {
    take();
    if (got.size() >= expected.size()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return false;
  });
  // Whatever else was in flight has arrived once the writer has its acknowledgements.
  EXPECT_EQ((*writer)->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)), ReturnCode_t::RETCODE_OK);
  take();
  EXPECT_EQ(got, expected);
  EXPECT_EQ(ShardModelFilterFactory::Instance().counters().withheld - withheld_before, withheld);
}

// A filter the factory cannot make (another expression) is refused, as an error. Apart
// from the test above: a third participant deleted just before the others made Fast
// DDS 2.9 crash in their teardown (an intraprocess GAP to the deleted participant's
// discovery reader, StatefulWriter::intraprocess_gap), one run in a few dozen under load.
TEST(ShardContentFilter, AFilterOfAnotherExpressionIsRefused) {
  DdsOptions o;
  o.domain_id = ClaimTestDomain();
  auto other = DdsContext::Create(o);
  ASSERT_TRUE(other.ok());
  ASSERT_TRUE(ShardModelFilterFactory::Instance().registerWith(*(*other)->participant()).ok());
  auto refused = (*other)->createFilteredReader(TopicKind::kSensorModel, SensorModelTypeSupport(), "",
                                                DdsContext::ContentFilter{kShardFilterClass, "x > 1", {}});
  EXPECT_FALSE(refused.ok());
}

}  // namespace
}  // namespace tessera
