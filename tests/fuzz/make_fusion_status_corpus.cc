// Writes the seed files of tests/fuzz/corpus/fusion_status/ (CDR-serialized
// msg::FusionStatus samples as fusion publishes them on tessera/fusion_status): a
// fusion with two posed sensors of one vehicle and one not yet posed, and a shard of
// two. Not part of the build; link against a build tree's libraries, e.g.:
//   g++ -std=c++20 -I. -Ibuild/idl/gen tests/fuzz/make_fusion_status_corpus.cc \
//     build/idl/libtessera_idl.a -lfastrtps -lfastcdr -o /tmp/make_fusion_status_corpus
//   /tmp/make_fusion_status_corpus tests/fuzz/corpus/fusion_status
#include <cstdio>
#include <fstream>
#include <string>

#include "StatusPubSubTypes.h"
#include "tests/fuzz/CorpusCdr.h"

namespace {

tessera::msg::SensorStat Sensor(const std::string& id, bool posed, double x_m) {
  tessera::msg::SensorStat s;
  s.sensor_id(id);
  s.samples_fused(12);
  s.samples_received(12);
  s.last_sequence(12);
  s.last_stamp_ns(1'700'000'000'000'000'000);
  s.last_received_ns(1'700'000'000'000'000'000);
  s.alive(true);
  s.overflow(std::string("newest-wins"));
  s.pose_known(posed);
  if (posed) {
    s.T_world_vehicle().x_m(x_m);
    s.T_world_vehicle().y_m(2.0);
    s.T_world_sensor().x_m(x_m + 0.5);
    s.T_world_sensor().y_m(2.0);
    s.T_world_sensor().yaw_rad(1.0);
    s.fov_first_angle_rad(-1.5);
    s.fov_span_rad(3.0);
    s.max_range_m(30.0);
  }
  return s;
}

bool Write(const std::string& path, tessera::msg::FusionStatus& m) {
  return tessera::fuzz::WriteCdr<tessera::msg::FusionStatusPubSubType>(path, m);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  tessera::msg::FusionStatus m;
  m.fusion_id(std::string("fusion"));
  m.stamp_ns(1'700'000'000'000'000'000);
  m.samples_received(36);
  m.samples_fused(36);
  m.chunks_resident(40);
  m.session_id(0x1234abcdULL);
  m.map_update_sequence(9);
  m.shard_count(1);
  m.sensors().push_back(Sensor("front", true, 1.0));
  m.sensors().push_back(Sensor("rear", true, 1.0));
  m.sensors().push_back(Sensor("quiet", false, 0.0));
  bool ok = Write(dir + "/one_vehicle", m);
  m.fusion_id(std::string("fusion-1-of-2"));
  m.shard_index(1);
  m.shard_count(2);
  ok = ok && Write(dir + "/shard", m);
  if (!ok) std::fprintf(stderr, "could not write the seeds into %s\n", dir.c_str());
  return ok ? 0 : 1;
}
