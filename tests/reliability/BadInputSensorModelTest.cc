// Bad-input matrix, row "tessera/sensor_model" (dds/SensorModelCodec -> fusion/GridFuser,
// docs/reliability.md), plus the fusion-side liveliness inputs (fusion/SensorHealth).
// The pipeline is fusion's (fusion/FusionService.cc, through fuseBatch): SensorModelDecoder::decode,
// then GridFuser::fuse (fuseBatch gives fuse()'s results in order, checked by
// GridFuser.BatchOnTwoLanesEqualsSerialFusionInOrder). Every test fuses a good sample, snapshots the world grid,
// feeds the bad one and checks: the error (kind and message), the counters (the
// fuser's for what reaches it; a decode error is the Status, which fusion counts in
// samples_rejected), the grid unchanged cell by cell, and no trace left: the next
// good sample gives exactly the grid of a fusion that never saw the bad one.
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "SensorModelPubSubTypes.h"
#include "components/DiracModel.h"
#include "dds/SensorModelCodec.h"
#include "fusion/CpuWarp.h"
#include "fusion/GridFuser.h"
#include "fusion/SensorHealth.h"
#include "tests/reliability/BadInputSupport.h"

namespace tessera {
namespace {

using reliability::ExpectTruncatedPayloadsRefused;
using reliability::FailsWith;
using reliability::SameGrid;
using reliability::Snapshot;

constexpr int64_t kT0 = 1'700'000'000'000'000'000;  // a 2023 wall-clock stamp, ns
constexpr int64_t kPeriodNs = 100'000'000;          // 10 Hz

// A SICK-like scan: 181 beams over 180 deg, every reading 4 m, max range 10 m.
LaserScan GoodScan() {
  LaserScan s;
  s.geometry = {-M_PI / 2, M_PI / 180, 181, M_PI / 180};
  s.ranges_m.assign(181, 4.0f);
  s.max_range_m = 10.0;
  return s;
}

SensorModelSample GoodSample(uint64_t seq, int64_t stamp_ns, const std::string& id = "lms-front") {
  auto model = BuildDiracModel(GoodScan(), DiracModelOptions{});
  EXPECT_TRUE(model.ok());
  SensorModelSample s;
  s.sensor_id = id;
  s.sequence = seq;
  s.stamp_ns = stamp_ns;
  s.T_world_vehicle = {1.0 + 0.01 * static_cast<double>(seq), 2.0, 0.1};
  s.T_vehicle_sensor = {0.5, 0.0, 0.0};
  s.model = std::move(*model);
  return s;
}

msg::SensorModel GoodWire(uint64_t seq, int64_t stamp_ns) {
  msg::SensorModel m;
  EXPECT_TRUE(EncodeSensorModel(GoodSample(seq, stamp_ns), SensorModelCodecOptions{}, m).ok());
  return m;
}

CpuWarpOptions SingleThreaded() {
  CpuWarpOptions o;
  o.thread_count = 1;
  return o;
}

// Fusion's input path without DDS.
struct Fusion {
  Fusion() : fuser(Options(), std::make_unique<CpuWarp>(SingleThreaded())) {}
  static GridFuserOptions Options() {
    GridFuserOptions o;
    o.cell_m = 0.1;
    return o;
  }
  Status feed(const msg::SensorModel& m) {
    if (Status st = decoder.decode(m); !st) return st;
    return fuser.fuse(decoder.sample());
  }
  GridFuser fuser;
  SensorModelDecoder decoder;
};

enum class RejectedBy { kDecoder, kFuser };

// The common check of a cell: `bad` (sequence 2) is rejected with `kind` and `what`,
// the grid is unchanged, the right counter moved, and after the good sample 2 the grid
// equals that of a fusion fed only the two good samples.
void ExpectRejectedWithoutTrace(const msg::SensorModel& bad, RejectedBy by, ErrorKind kind, const std::string& what) {
  Fusion f, reference;
  ASSERT_TRUE(f.feed(GoodWire(1, kT0)).ok());
  ASSERT_TRUE(reference.feed(GoodWire(1, kT0)).ok());
  const auto before = Snapshot(f.fuser.grid());
  EXPECT_TRUE(FailsWith(f.feed(bad), kind, what));
  EXPECT_TRUE(SameGrid(before, f.fuser.grid()));
  EXPECT_EQ(f.fuser.counters().fused, 1u);
  EXPECT_EQ(f.fuser.counters().rejected, by == RejectedBy::kFuser ? 1u : 0u);
  ASSERT_TRUE(f.feed(GoodWire(2, kT0 + kPeriodNs)).ok());
  ASSERT_TRUE(reference.feed(GoodWire(2, kT0 + kPeriodNs)).ok());
  EXPECT_TRUE(SameGrid(Snapshot(reference.fuser.grid()), f.fuser.grid()));
}

// The same for a decoded sample handed to the fuser directly (in-process producers).
void ExpectFuserRejects(const SensorModelSample& bad, ErrorKind kind, const std::string& what) {
  Fusion f;
  ASSERT_TRUE(f.fuser.fuse(GoodSample(1, kT0)).ok());
  const auto before = Snapshot(f.fuser.grid());
  EXPECT_TRUE(FailsWith(f.fuser.fuse(bad), kind, what));
  EXPECT_TRUE(SameGrid(before, f.fuser.grid()));
  EXPECT_EQ(f.fuser.counters().rejected, 1u);
  EXPECT_EQ(f.fuser.counters().fused, 1u);
}

TEST(BadInput, SensorModel_Truncated) {
  // A payload cut on the wire: the generated type refuses it (fusion counts it as
  // "payload could not be deserialized"), nothing is decoded.
  ExpectTruncatedPayloadsRefused<msg::SensorModelPubSubType>(GoodWire(2, kT0 + kPeriodNs), {8u});
  // Runs cut short (a writer that lost the tail of its arrays): rejected whole.
  msg::SensorModel runs = GoodWire(2, kT0 + kPeriodNs);
  runs.run_length().resize(runs.run_length().size() / 2);
  runs.run_value_q().resize(runs.run_length().size());
  ExpectRejectedWithoutTrace(runs, RejectedBy::kDecoder, ErrorKind::kInconsistent, "beam_run_count sums to");
}

TEST(BadInput, SensorModel_Oversized) {
  // 65535 beams x 65535 cells passes each count's check but is a 17 GB dense model:
  // refused before anything is allocated.
  msg::SensorModel huge = GoodWire(2, kT0 + kPeriodNs);
  huge.beam_count(65535);
  huge.angle_increment_rad(1e-5);
  huge.cell_count(65535);
  huge.beam_run_count().assign(65535, 0);
  huge.run_length().clear();
  huge.run_value_q().clear();
  ExpectRejectedWithoutTrace(huge, RejectedBy::kDecoder, ErrorKind::kOutOfRange, "cells a model may have");
  // Counts beyond the geometry's limits.
  msg::SensorModel beams = GoodWire(2, kT0 + kPeriodNs);
  beams.beam_count(4'000'000'000u);
  ExpectRejectedWithoutTrace(beams, RejectedBy::kDecoder, ErrorKind::kInvalidArgument,
                             "beam_count must be in 1..65535");
  // A run longer than the beam.
  msg::SensorModel run = GoodWire(2, kT0 + kPeriodNs);
  run.run_length()[0] = 65535;
  ExpectRejectedWithoutTrace(run, RejectedBy::kDecoder, ErrorKind::kInconsistent, "runs cover more than cell_count");
  // A pose 1e9 m away: the footprint's cell indices would overflow.
  msg::SensorModel far = GoodWire(2, kT0 + kPeriodNs);
  far.T_world_vehicle().x_m(1e9);
  ExpectRejectedWithoutTrace(far, RejectedBy::kFuser, ErrorKind::kOutOfRange, "more than 1e7 m from the world origin");
  // A footprint beyond max_footprint_cells (a 10 km model at 0.5 m... here: long cells).
  msg::SensorModel wide = GoodWire(2, kT0 + kPeriodNs);
  wide.range_cell_m(10.0);  // 200 cells of 10 m: a 2 km radius = 1.6e9 cells of 0.1 m
  ExpectRejectedWithoutTrace(wide, RejectedBy::kFuser, ErrorKind::kOutOfRange, "exceeds max_footprint_cells");
  // A first range of 1e300 m (finite, so the decoder takes it): the footprint's cell
  // indices are clamped, not overflowed (UBSan in the sanitizer suite), and too many.
  msg::SensorModel remote = GoodWire(2, kT0 + kPeriodNs);
  remote.first_range_m(1e300);
  ExpectRejectedWithoutTrace(remote, RejectedBy::kFuser, ErrorKind::kOutOfRange, "exceeds max_footprint_cells");
  // A sensor id longer than the wire's string<64> (in-process producers).
  ExpectFuserRejects(GoodSample(2, kT0 + kPeriodNs, std::string(65, 'x')), ErrorKind::kInvalidArgument,
                     "sensor id must have 1..64 characters, got 65");
  // An id that is not UTF-8 (ids are shown to people and written as JSON), from the
  // wire and in process: a stray byte, a sequence cut short, an overlong '/'.
  for (const std::string id : {"lms\xff", "lms\xc3", "lms\xc0\xaf"}) {
    msg::SensorModel bytes = GoodWire(2, kT0 + kPeriodNs);
    bytes.sensor_id(id);
    ExpectRejectedWithoutTrace(bytes, RejectedBy::kFuser, ErrorKind::kInvalidArgument, "is not UTF-8");
    ExpectFuserRejects(GoodSample(2, kT0 + kPeriodNs, id), ErrorKind::kInvalidArgument, "is not UTF-8");
  }
}

TEST(BadInput, SensorModel_NaN) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  msg::SensorModel pose = GoodWire(2, kT0 + kPeriodNs);
  pose.T_world_vehicle().yaw_rad(nan);
  ExpectRejectedWithoutTrace(pose, RejectedBy::kDecoder, ErrorKind::kInvalidArgument, "non-finite pose");
  msg::SensorModel mount = GoodWire(2, kT0 + kPeriodNs);
  mount.T_vehicle_sensor().x_m(inf);
  ExpectRejectedWithoutTrace(mount, RejectedBy::kDecoder, ErrorKind::kInvalidArgument, "non-finite pose");
  msg::SensorModel angle = GoodWire(2, kT0 + kPeriodNs);
  angle.first_angle_rad(nan);
  ExpectRejectedWithoutTrace(angle, RejectedBy::kDecoder, ErrorKind::kInvalidArgument, "beam angles must be finite");
  msg::SensorModel range = GoodWire(2, kT0 + kPeriodNs);
  range.first_range_m(inf);
  ExpectRejectedWithoutTrace(range, RejectedBy::kDecoder, ErrorKind::kInvalidArgument, "first_range_m must be finite");
  msg::SensorModel quantum = GoodWire(2, kT0 + kPeriodNs);
  quantum.value_quantum(std::numeric_limits<float>::quiet_NaN());
  ExpectRejectedWithoutTrace(quantum, RejectedBy::kDecoder, ErrorKind::kInvalidArgument, "value_quantum");
  // In process the fuser checks the same (its counter), and a NaN cell value too.
  SensorModelSample s = GoodSample(2, kT0 + kPeriodNs);
  s.T_world_vehicle.x_m = nan;
  ExpectFuserRejects(s, ErrorKind::kInvalidArgument, "non-finite pose");
  SensorModelSample cell = GoodSample(2, kT0 + kPeriodNs);
  for (int i = 0; i < cell.model.radial().cell_count; ++i) cell.model.at(90, i) = std::nanf("");
  ExpectFuserRejects(cell, ErrorKind::kInvalidArgument, "NaN updates");
}

TEST(BadInput, SensorModel_Negative) {
  msg::SensorModel cell = GoodWire(2, kT0 + kPeriodNs);
  cell.range_cell_m(-0.05);
  ExpectRejectedWithoutTrace(cell, RejectedBy::kDecoder, ErrorKind::kInvalidArgument, "radial cell_m");
  msg::SensorModel first = GoodWire(2, kT0 + kPeriodNs);
  first.first_range_m(-1.0);
  ExpectRejectedWithoutTrace(first, RejectedBy::kDecoder, ErrorKind::kInvalidArgument, "first_range_m");
  msg::SensorModel quantum = GoodWire(2, kT0 + kPeriodNs);
  quantum.value_quantum(-0.005f);
  ExpectRejectedWithoutTrace(quantum, RejectedBy::kDecoder, ErrorKind::kInvalidArgument, "value_quantum");
  msg::SensorModel aperture = GoodWire(2, kT0 + kPeriodNs);
  aperture.beam_aperture_rad(-0.01);
  ExpectRejectedWithoutTrace(aperture, RejectedBy::kDecoder, ErrorKind::kInvalidArgument, "beam_aperture_rad");
  // A negative stamp: the fuser rejects it and counts it per sensor.
  msg::SensorModel stamp = GoodWire(2, -5);
  ExpectRejectedWithoutTrace(stamp, RejectedBy::kFuser, ErrorKind::kOutOfRange, "negative stamp_ns -5");
  Fusion f;
  ASSERT_TRUE(f.feed(GoodWire(1, kT0)).ok());
  EXPECT_FALSE(f.feed(GoodWire(2, -5)).ok());
  EXPECT_EQ(f.fuser.sensors().at("lms-front").bad_stamp, 1u);
}

TEST(BadInput, SensorModel_InconsistentSizes) {
  msg::SensorModel counts = GoodWire(2, kT0 + kPeriodNs);
  counts.beam_run_count().pop_back();
  ExpectRejectedWithoutTrace(counts, RejectedBy::kDecoder, ErrorKind::kInconsistent,
                             "beam_count is 181 but beam_run_count has 180 entries");
  msg::SensorModel values = GoodWire(2, kT0 + kPeriodNs);
  values.run_value_q().pop_back();
  ExpectRejectedWithoutTrace(values, RejectedBy::kDecoder, ErrorKind::kInconsistent, "run_value_q");
  // A zero-length run half-way through: the decoder has written half the model when it
  // stops; the next sample must not see any of it (ExpectRejectedWithoutTrace).
  msg::SensorModel zero = GoodWire(2, kT0 + kPeriodNs);
  size_t run = 0;
  for (size_t b = 0; b < 100; ++b) run += zero.beam_run_count()[b];
  zero.run_length()[run] = 0;
  ExpectRejectedWithoutTrace(zero, RejectedBy::kDecoder, ErrorKind::kInconsistent, "zero-length run in beam 100");
}

TEST(BadInput, SensorModel_DuplicateOrOutOfOrderSequence) {
  Fusion f, reference;
  ASSERT_TRUE(f.feed(GoodWire(5, kT0)).ok());
  ASSERT_TRUE(reference.feed(GoodWire(5, kT0)).ok());
  const auto before = Snapshot(f.fuser.grid());
  EXPECT_TRUE(FailsWith(f.feed(GoodWire(5, kT0 + kPeriodNs)), ErrorKind::kInconsistent, "duplicate or out of order"));
  EXPECT_TRUE(FailsWith(f.feed(GoodWire(3, kT0 + kPeriodNs)), ErrorKind::kInconsistent, "duplicate or out of order"));
  EXPECT_TRUE(SameGrid(before, f.fuser.grid()));
  const SensorCounters& sc = f.fuser.sensors().at("lms-front");
  EXPECT_EQ(sc.out_of_order, 2u);
  EXPECT_EQ(sc.rejected, 2u);
  EXPECT_EQ(sc.last_sequence, 5u);
  // Sequence 1 after a later one is a restarted sensor (a new time base too: its
  // stamps may start anywhere); a second 1 right after it is a duplicate.
  ASSERT_TRUE(f.feed(GoodWire(1, kT0 - 3600 * 1'000'000'000LL)).ok());
  const auto after_restart = Snapshot(f.fuser.grid());
  EXPECT_TRUE(FailsWith(f.feed(GoodWire(1, kT0 - 3600 * 1'000'000'000LL)), ErrorKind::kInconsistent,
                        "duplicate or out of order"));
  EXPECT_TRUE(SameGrid(after_restart, f.fuser.grid()));
  EXPECT_EQ(f.fuser.sensors().at("lms-front").out_of_order, 3u);
  ASSERT_TRUE(reference.feed(GoodWire(1, kT0 - 3600 * 1'000'000'000LL)).ok());
  EXPECT_TRUE(SameGrid(Snapshot(reference.fuser.grid()), f.fuser.grid()));
}

TEST(BadInput, SensorModel_FarTimestamps) {
  // The rule (docs/reliability.md): against the sensor's own last fused stamp, never
  // fusion's clock. Back = out of order; more than max_stamp_step_s ahead = rejected;
  // stamp_rebase_samples in a row that agree with each other = the clock was stepped.
  constexpr int64_t kHourNs = 3600LL * 1'000'000'000LL;
  Fusion f, reference;
  ASSERT_TRUE(f.feed(GoodWire(1, kT0)).ok());
  ASSERT_TRUE(reference.feed(GoodWire(1, kT0)).ok());
  const auto before = Snapshot(f.fuser.grid());
  EXPECT_TRUE(FailsWith(f.feed(GoodWire(2, kT0 + 2 * kHourNs)), ErrorKind::kOutOfRange, "more than max_stamp_step_s"));
  EXPECT_TRUE(
      FailsWith(f.feed(GoodWire(3, kT0 - 1)), ErrorKind::kInconsistent, "before the sensor's last fused stamp"));
  EXPECT_TRUE(FailsWith(f.feed(GoodWire(4, 1)), ErrorKind::kInconsistent, "out of order"));  // 1970
  EXPECT_TRUE(SameGrid(before, f.fuser.grid()));
  EXPECT_EQ(f.fuser.sensors().at("lms-front").bad_stamp, 3u);
  EXPECT_EQ(f.fuser.sensors().at("lms-front").last_stamp_ns, kT0);
  // Lone wild stamps do not move the base: the next sample on time is fused.
  ASSERT_TRUE(f.feed(GoodWire(5, kT0 + kPeriodNs)).ok());
  ASSERT_TRUE(reference.feed(GoodWire(5, kT0 + kPeriodNs)).ok());
  EXPECT_TRUE(SameGrid(Snapshot(reference.fuser.grid()), f.fuser.grid()));
  // A clock stepped 2 h ahead (NTP after boot): rejected until 5 in a row agree, then
  // followed, so the sensor is not locked out.
  const int rebase = Fusion::Options().stamp_rebase_samples;
  for (int k = 0; k < rebase - 1; ++k)
    EXPECT_FALSE(f.feed(GoodWire(6 + k, kT0 + 2 * kHourNs + k * kPeriodNs)).ok()) << k;
  EXPECT_TRUE(f.feed(GoodWire(6 + rebase - 1, kT0 + 2 * kHourNs + (rebase - 1) * kPeriodNs)).ok());
  EXPECT_EQ(f.fuser.sensors().at("lms-front").stamp_rebases, 1u);
  EXPECT_TRUE(f.feed(GoodWire(6 + rebase, kT0 + 2 * kHourNs + rebase * kPeriodNs)).ok());
}

TEST(BadInput, SensorModel_StampStepGrowsWithTheSequenceNumbersBetween) {
  // A fusion shard sees a sensor again after its drive through other shards' regions
  // (dds/ShardModelFilter.h): the sequence numbers in between are the time it was
  // away. The allowance is max_stamp_step_s per sequence number since the last
  // sample judged, so a wild stamp right after a gap is still refused.
  constexpr int64_t kHourNs = 3600LL * 1'000'000'000LL;
  Fusion f;
  ASSERT_TRUE(f.feed(GoodWire(1, kT0)).ok());
  EXPECT_TRUE(f.feed(GoodWire(4, kT0 + 5 * kHourNs / 2)).ok()) << "3 sequence numbers: up to 3 h";
  EXPECT_TRUE(FailsWith(f.feed(GoodWire(5, kT0 + 4 * kHourNs)), ErrorKind::kOutOfRange, "more than max_stamp_step_s"));
  // Refused samples count as judged: the next one's allowance starts from them.
  EXPECT_TRUE(FailsWith(f.feed(GoodWire(6, kT0 + 4 * kHourNs + kPeriodNs)), ErrorKind::kOutOfRange,
                        "more than max_stamp_step_s"));
  EXPECT_TRUE(f.feed(GoodWire(7, kT0 + 5 * kHourNs / 2 + kPeriodNs)).ok());
  EXPECT_EQ(f.fuser.sensors().at("lms-front").bad_stamp, 2u);
}

// Fusion-side liveliness inputs (fusion/SensorHealth): DDS events, not payloads. They
// can arrive duplicated or out of order (lost before any sample, for a writer or
// instance fusion never saw): no sensor is invented, and a new sample revives.
TEST(BadInput, Liveliness_DuplicateOrOutOfOrder) {
  SensorHealth h;
  const WriterKey known{1}, stranger{9};
  h.onLiveliness(stranger, false);  // before any sample of that writer
  h.onLiveliness(stranger, false);  // duplicated
  h.onInstanceNotAlive("never-seen");
  EXPECT_TRUE(h.sensors().empty());
  h.onSample("lms-front", known, 1'000'000'000);
  EXPECT_EQ(h.staleReason("lms-front", 1'100'000'000), StaleReason::kNone);
  h.onLiveliness(known, false);
  h.onLiveliness(known, false);
  EXPECT_EQ(h.staleReason("lms-front", 1'100'000'000), StaleReason::kLivelinessLost);
  h.onLiveliness(known, true);  // liveliness regained (out of order with the loss: last word wins)
  EXPECT_EQ(h.staleReason("lms-front", 1'100'000'000), StaleReason::kNone);
  h.onInstanceNotAlive("lms-front");
  h.onInstanceNotAlive("lms-front");
  EXPECT_EQ(h.staleReason("lms-front", 1'100'000'000), StaleReason::kLivelinessLost);
  const WriterKey restarted{2};
  h.onSample("lms-front", restarted, 1'200'000'000);  // a restarted process: a new writer
  EXPECT_EQ(h.staleReason("lms-front", 1'250'000'000), StaleReason::kNone);
  EXPECT_EQ(h.sensors(), std::vector<std::string>{"lms-front"});
}

}  // namespace
}  // namespace tessera
