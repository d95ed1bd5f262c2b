// Writes the seed files of tests/fuzz/corpus/shard_filter/: a shard filter's parameters
// on the first line, then a CDR-serialized msg::SensorModel (as a sensor writes it on
// tessera/sensor_model), for models that touch the shard, that lie elsewhere, and a
// sensor's first. Not part of the build; link against a build tree's libraries, e.g.:
//   g++ -std=c++20 -I. -Ibuild/idl/gen -I/usr/include/eigen3 tests/fuzz/make_shard_filter_corpus.cc \
//     build/dds/libtessera_dds.a build/idl/libtessera_idl.a build/core/libtessera_core.a \
//     -lfastrtps -lfastcdr -o /tmp/make_shard_filter_corpus
//   /tmp/make_shard_filter_corpus tests/fuzz/corpus/shard_filter
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "SensorModelPubSubTypes.h"
#include "dds/SensorModelCodec.h"
#include "tests/fuzz/CorpusCdr.h"

namespace {

bool Write(const std::string& path, const std::string& parameters, uint64_t sequence, double x_m, double y_m,
           int beams, double range_m) {
  tessera::SensorModelSample s;
  s.sensor_id = "seed";
  s.sequence = sequence;
  s.stamp_ns = 1'700'000'000'000'000'000;
  s.T_world_vehicle = tessera::Pose2{x_m, y_m, 0.3};
  tessera::BeamGeometry bg;
  bg.first_angle_rad = -M_PI / 2;
  bg.angle_increment_rad = M_PI / (beams - 1);
  bg.beam_count = beams;
  bg.beam_aperture_rad = bg.angle_increment_rad;
  tessera::RadialGeometry rg;
  rg.cell_m = 0.05;
  rg.cell_count = static_cast<int>(range_m / rg.cell_m);
  s.model = tessera::PolarModel(bg, rg);
  for (int b = 0; b < beams; ++b)
    for (int i = 0; i < rg.cell_count; ++i) s.model.at(b, i) = i + 2 < rg.cell_count ? -0.4f : 2.0f;
  tessera::msg::SensorModel m;
  if (!tessera::EncodeSensorModel(s, tessera::SensorModelCodecOptions{}, m).ok()) return false;
  return tessera::fuzz::WriteCdr<tessera::msg::SensorModelPubSubType>(path, m, parameters + "\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  const bool ok = Write(dir + "/near_origin", "0 2 8 0.050000000000000003", 7, 1.0, 2.0, 181, 8.0) &&
                  Write(dir + "/other_shard", "1 2 8 0.050000000000000003", 7, 1.0, 2.0, 181, 8.0) &&
                  Write(dir + "/far_away", "2 3 4 0.10000000000000001", 9, -900.0, 450.0, 31, 4.0) &&
                  Write(dir + "/first_model", "0 2 8 0.050000000000000003", 1, 30.0, -20.0, 11, 2.0);
  if (!ok) std::fprintf(stderr, "could not write the seeds into %s\n", dir.c_str());
  return ok ? 0 : 1;
}
