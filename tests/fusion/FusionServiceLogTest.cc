// What fusion writes into its log about a sensor comes from the sensor: its id. The
// lines the service hands its sink (FusionSink::note, printed by the DDS adapter)
// carry that id escaped (core/LogEscape.h), so that an id with a newline cannot forge
// a log line, nor one with an escape sequence rewrite the operator's terminal.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "fusion/FusionService.h"
#include "fusion/SamplingWarp.h"
#include "support/FusionTestModels.h"

namespace tessera {
namespace {

using testing_models::OneBeamModel;
using testing_models::TestDecoder;
using testing_models::TestModel;

// Keeps the log lines; publishes nowhere.
class NoteSink final : public FusionSink {
 public:
  bool publishChunk(ChunkKey, const WorldGrid::Chunk&, double, uint64_t, int64_t) override { return true; }
  void retireChunk(ChunkKey) override {}
  MapUpdateWrite publishMapUpdate(const MapUpdate&) override { return {0, true}; }
  bool publishWindow(const std::vector<int8_t>&, const RollingWindow&, int64_t, int64_t) override { return true; }
  bool publishWindowUpdate(const std::vector<int8_t>&, const RasterRect&, int64_t) override { return true; }
  void publishSensorStatus(const std::string&, int64_t, const SensorStatReport&) override {}
  void publishFusionStatus(const FusionStatusReport&) override {}
  void note(const std::string& line) override { notes.push_back(line); }
  std::vector<std::string> notes;
};

const std::string kForgingId = "a\nfusion: sensor 'b' is live\x1b[31m";
const std::string kEscapedId = "a\\nfusion: sensor 'b' is live\\x1b[31m";

class FusionServiceLog : public ::testing::Test {
 protected:
  std::unique_ptr<FusionService> Make() {
    FusionServiceOptions o;
    o.fuser.cell_m = 0.5;
    EXPECT_TRUE(o.validate().ok());
    std::vector<std::unique_ptr<WarpBackend>> lanes;
    lanes.push_back(std::make_unique<SamplingWarp>());
    FusionClock clock{[this] { return wall_ns_; }, [this] { return mono_ns_; }};
    return std::make_unique<FusionService>(o, std::move(lanes), decoder_, sink_, clock);
  }
  void ExpectEveryNoteEscaped() {
    ASSERT_FALSE(sink_.notes.empty());
    for (const std::string& line : sink_.notes) {
      EXPECT_EQ(line.find('\n'), std::string::npos) << line;
      EXPECT_EQ(line.find('\x1b'), std::string::npos) << line;
    }
  }

  int64_t wall_ns_ = 1'000'000'000'000, mono_ns_ = 5'000'000'000;
  TestDecoder decoder_;
  NoteSink sink_;
};

// The line about a sensor that drops models itself names it.
TEST_F(FusionServiceLog, ASensorIdWithANewlineAndAnEscapeSequenceIsEscapedInTheLog) {
  auto s = Make();
  s->accept(kForgingId, 1, WriterKey{1}, OneBeamModel(kForgingId, 1), wall_ns_, mono_ns_);
  s->accept(kForgingId, 5, WriterKey{1}, OneBeamModel(kForgingId, 5), wall_ns_, mono_ns_);
  ASSERT_EQ(sink_.notes.size(), 1u);
  EXPECT_EQ(sink_.notes[0], "sensor '" + kEscapedId + "' drops models itself (sequence 5 after 1): newest-wins");
  ExpectEveryNoteEscaped();
}

// A rejected sample's line quotes the fuser's error, which quotes the id.
TEST_F(FusionServiceLog, ARejectionThatQuotesTheIdIsEscapedInTheLog) {
  auto s = Make();
  auto m = OneBeamModel(kForgingId, 1);
  m->sample.T_world_vehicle.x_m = std::nan("");
  s->accept(kForgingId, 1, WriterKey{1}, std::move(m), wall_ns_, mono_ns_);
  s->fuseBatch();
  ASSERT_EQ(sink_.notes.size(), 1u);
  EXPECT_EQ(sink_.notes[0], "rejected sample: invalid argument: sensor '" + kEscapedId + "' seq 1: non-finite pose");
  ExpectEveryNoteEscaped();
}

}  // namespace
}  // namespace tessera
