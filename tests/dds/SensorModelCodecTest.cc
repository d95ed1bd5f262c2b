#include "dds/SensorModelCodec.h"

#include <gtest/gtest.h>

#include <random>

#include "dds/GridCodec.h"

namespace tessera {
namespace {

SensorModelSample SickDirac() {
  // 361 beams, 5 cm radial cells to 81.91 m, Dirac-like beams: l_emp up to a hit.
  SensorModelSample s;
  s.sensor_id = "sick-front-left";
  s.sequence = 42;
  s.stamp_ns = 1234567890;
  s.T_world_vehicle = {1.0, -2.0, 0.3};
  s.T_vehicle_sensor = {2.25, 0.9, M_PI / 4};
  s.model = PolarModel({-M_PI / 2, M_PI / 360, 361, M_PI / 360}, {0.0, 0.05, 1639});
  std::mt19937 rng(7);  // fixed seed: deterministic hit cells
  std::uniform_int_distribution<int> hit(10, 1600);
  for (int b = 0; b < 361; ++b) {
    const int z = hit(rng);
    for (int i = 0; i < z; ++i) s.model.at(b, i) = -2.9371f;
    s.model.at(b, z) = 9.8213f;
  }
  return s;
}

TEST(SensorModelCodec, RoundTripWithinHalfAQuantum) {
  const SensorModelSample in = SickDirac();
  msg::SensorModel wire;
  SensorModelCodecOptions o;
  ASSERT_TRUE(EncodeSensorModel(in, o, wire).ok());
  auto out = DecodeSensorModel(wire);
  ASSERT_TRUE(out.ok()) << out.error().ToString();
  EXPECT_EQ(out->sensor_id, in.sensor_id);
  EXPECT_EQ(out->sequence, in.sequence);
  EXPECT_EQ(out->stamp_ns, in.stamp_ns);
  EXPECT_DOUBLE_EQ(out->T_vehicle_sensor.yaw_rad, in.T_vehicle_sensor.yaw_rad);
  EXPECT_EQ(out->model.beams().beam_count, 361);
  double max_err = 0.0;
  for (int b = 0; b < 361; ++b)
    for (int i = 0; i < 1639; ++i)
      max_err = std::max(max_err, static_cast<double>(std::abs(out->model.at(b, i) - in.model.at(b, i))));
  // Rounding to the nearest quantum: error <= quantum / 2 (+ float rounding).
  EXPECT_LE(max_err, o.value_quantum / 2 + 1e-6);
  EXPECT_LE(max_err, 0.01);  // the wire budget's bound
}

// The streaming decoder reuses one model: each decode must equal a fresh
// DecodeSensorModel of the same sample, whatever the previous one left (longer
// beams, a failed decode half-way, another geometry).
TEST(SensorModelDecoder, EachDecodeEqualsAFreshOne) {
  SensorModelSample far = SickDirac(), near = SickDirac();
  for (int b = 0; b < 361; ++b) {
    for (int i = 0; i < 1639; ++i) near.model.at(b, i) = 0.0f;
    for (int i = 0; i < 5 + b % 7; ++i) near.model.at(b, i) = -1.5f;
  }
  SensorModelSample other = near;
  other.model = PolarModel({-1.0, 0.01, 201, 0.01}, {0.1, 0.05, 400});
  for (int b = 0; b < 201; ++b) other.model.at(b, 10 + b % 50) = 4.0f;
  std::vector<msg::SensorModel> wires(3);
  ASSERT_TRUE(EncodeSensorModel(far, {}, wires[0]).ok());
  ASSERT_TRUE(EncodeSensorModel(near, {}, wires[1]).ok());
  ASSERT_TRUE(EncodeSensorModel(other, {}, wires[2]).ok());
  msg::SensorModel broken = wires[0];
  broken.run_length()[broken.run_length().size() - 1] = 60000;  // the last beam overruns
  SensorModelDecoder decoder;
  auto check = [&](const msg::SensorModel& w) {
    auto fresh = DecodeSensorModel(w);
    ASSERT_TRUE(fresh.ok());
    ASSERT_TRUE(decoder.decode(w).ok());
    const PolarModel& a = decoder.sample().model;
    const PolarModel& b = fresh->model;
    ASSERT_EQ(a.beams().beam_count, b.beams().beam_count);
    ASSERT_EQ(a.radial().cell_count, b.radial().cell_count);
    EXPECT_EQ(a.radial().first_range_m, b.radial().first_range_m);
    EXPECT_EQ(decoder.sample().sequence, fresh->sequence);
    for (int beam = 0; beam < a.beams().beam_count; ++beam)
      for (int i = 0; i < a.radial().cell_count; ++i) ASSERT_EQ(a.at(beam, i), b.at(beam, i)) << beam << ", " << i;
    // The extents the decoder records (PolarModel::setWrittenExtent) equal a full scan.
    for (int beam = 0; beam < a.beams().beam_count; ++beam) {
      ASSERT_EQ(a.extent(beam), CountInformativeCells(a.beam(beam), a.radial().cell_count)) << beam;
      ASSERT_EQ(b.extent(beam), CountInformativeCells(b.beam(beam), b.radial().cell_count)) << beam;
    }
    EXPECT_TRUE(a.extentsCached());
  };
  check(wires[0]);
  check(wires[1]);  // shorter beams after longer ones
  EXPECT_FALSE(decoder.decode(broken).ok());
  check(wires[1]);  // after a decode that failed half-way
  check(wires[0]);
  check(wires[2]);  // another geometry
  check(wires[1]);
}

TEST(SensorModelCodec, PiecewiseConstantScanFitsTheWireBudget) {
  msg::SensorModel wire;
  ASSERT_TRUE(EncodeSensorModel(SickDirac(), {}, wire).ok());
  // Two runs per beam: 361 * (2 + 2 * 4) bytes of runs plus the header.
  EXPECT_LE(SerializedSize(wire), 16u * 1024u);
  EXPECT_EQ(wire.run_length().size(), 2u * 361u);
}

TEST(SensorModelCodec, InfinitiesSurviveAsSaturation) {
  SensorModelSample s = SickDirac();
  s.model.at(0, 0) = -INFINITY;
  msg::SensorModel wire;
  ASSERT_TRUE(EncodeSensorModel(s, {}, wire).ok());
  auto out = DecodeSensorModel(wire);
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(out->model.at(0, 0), -INFINITY);
}

class BadSample : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(EncodeSensorModel(SickDirac(), {}, wire).ok()); }
  void ExpectRejected(ErrorKind kind, const std::string& words) {
    auto out = DecodeSensorModel(wire);
    ASSERT_FALSE(out.ok());
    EXPECT_EQ(out.error().kind, kind) << out.error().ToString();
    EXPECT_NE(out.error().message.find(words), std::string::npos) << out.error().message;
  }
  msg::SensorModel wire;
};

TEST_F(BadSample, BeamCountDisagreesWithRunCounts) {
  wire.beam_count(360);
  ExpectRejected(ErrorKind::kInconsistent, "beam_run_count");
}
TEST_F(BadSample, RunArraysOfDifferentLengths) {
  wire.run_value_q().pop_back();
  ExpectRejected(ErrorKind::kInconsistent, "run_value_q");
}
TEST_F(BadSample, RunsCoverMoreThanTheBeam) {
  wire.run_length()[0] = 60000;
  ExpectRejected(ErrorKind::kInconsistent, "cell_count");
}
TEST_F(BadSample, RunCountsDoNotSum) {
  wire.beam_run_count()[3] += 1;
  ExpectRejected(ErrorKind::kInconsistent, "sums to");
}
TEST_F(BadSample, ZeroLengthRun) {
  wire.run_length()[5] = 0;
  ExpectRejected(ErrorKind::kInconsistent, "zero-length");
}
TEST_F(BadSample, NonFinitePose) {
  msg::Pose2D p = wire.T_world_vehicle();
  p.x_m(NAN);
  wire.T_world_vehicle(p);
  ExpectRejected(ErrorKind::kInvalidArgument, "pose");
}
TEST_F(BadSample, BadGeometry) {
  wire.range_cell_m(-0.05);
  ExpectRejected(ErrorKind::kInvalidArgument, "cell_m");
}
TEST_F(BadSample, BadQuantum) {
  wire.value_quantum(NAN);
  ExpectRejected(ErrorKind::kInvalidArgument, "value_quantum");
}
TEST_F(BadSample, EmptySensorId) {
  wire.sensor_id("");
  ExpectRejected(ErrorKind::kInvalidArgument, "sensor_id");
}

TEST(GridCodec, RoundTripAndValidation) {
  WorldGrid::Chunk c(WorldGrid::kChunkCells * WorldGrid::kChunkCells, WorldGrid::kUnknown);
  c[17] = -3.5f;
  msg::GridChunk m;
  EncodeGridChunk({3, -2}, c, 0.05, 9, 100, m);
  auto d = DecodeGridChunk(m, 0.05, 7.0f);
  ASSERT_TRUE(d.ok()) << d.error().ToString();
  EXPECT_EQ(d->key, (ChunkKey{3, -2}));
  EXPECT_FLOAT_EQ((*d->values)[17], -3.5f);
  EXPECT_FALSE(DecodeGridChunk(m, 0.1, 7.0f).ok());  // another map's cell size
  m.log_odds()[0] = 50.0f;
  EXPECT_EQ(DecodeGridChunk(m, 0.05, 7.0f).error().kind, ErrorKind::kOutOfRange);
  m.log_odds().pop_back();
  EXPECT_EQ(DecodeGridChunk(m, 0.05, 7.0f).error().kind, ErrorKind::kInconsistent);
}

}  // namespace
}  // namespace tessera
