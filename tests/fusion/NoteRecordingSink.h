#pragma once
// A FusionSink for tests that watch what fusion says and reports, not what it
// publishes: it keeps the log lines and the fusion and sensor status reports, and
// drops the rest (map updates count as not written).
#include <string>
#include <vector>

#include "fusion/FusionSink.h"

namespace tessera {

class NoteRecordingSink final : public FusionSink {
 public:
  bool publishChunk(ChunkKey, const WorldGrid::Chunk&, double, uint64_t, int64_t) override { return true; }
  void retireChunk(ChunkKey) override {}
  MapUpdateWrite publishMapUpdate(const MapUpdate&) override { return {}; }
  bool publishWindow(const std::vector<int8_t>&, const RollingWindow&, int64_t, int64_t) override { return true; }
  bool publishWindowUpdate(const std::vector<int8_t>&, const RasterRect&, int64_t) override { return true; }
  void publishSensorStatus(const std::string&, int64_t, const SensorStatReport& s) override { sensor.push_back(s); }
  void publishFusionStatus(const FusionStatusReport& s) override { status.push_back(s); }
  void note(const std::string& line) override { notes.push_back(line); }
  std::vector<std::string> notes;
  std::vector<FusionStatusReport> status;
  std::vector<SensorStatReport> sensor;
};

}  // namespace tessera
