// FusionService::rejectIdentity: a sample whose sensor id is not its writer's bound
// id (DDS Security, dds/SensorIdentity.h) is rejected and counted, leaves no trace
// on the sensor it claims to be, and is logged without flooding the log.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "fusion/FusionService.h"
#include "fusion/SamplingWarp.h"
#include "tests/fusion/NoteRecordingSink.h"
#include "support/FusionTestModels.h"

namespace tessera {
namespace {

using testing_models::NoDecoder;

TEST(FusionServiceIdentity, AMismatchIsRejectedCountedAndLeavesTheClaimedSensorAlone) {
  FusionServiceOptions o;
  o.fuser.cell_m = 0.5;
  ASSERT_TRUE(o.validate().ok());
  std::vector<std::unique_ptr<WarpBackend>> lanes;
  lanes.push_back(std::make_unique<SamplingWarp>());
  NoDecoder decoder;
  NoteRecordingSink sink;
  FusionService s(o, std::move(lanes), decoder, sink);
  for (int i = 0; i < 2001; ++i) s.rejectIdentity("sensor model sample for sensor id 'a' ...: identity mismatch");
  const FusionStats st = s.stats();
  EXPECT_EQ(st.received, 2001u);
  EXPECT_EQ(st.rejected, 2001u);
  EXPECT_EQ(st.identity_mismatch, 2001u);
  EXPECT_EQ(s.identityMismatches(), 2001u);
  EXPECT_TRUE(st.sensors.empty());  // no record for the claimed id
  EXPECT_EQ(s.queued(), 0u);
  EXPECT_NE(s.lastError().find("identity mismatch"), std::string::npos);
  // The first, the 1001st and the 2001st.
  ASSERT_EQ(sink.notes.size(), 3u);
  EXPECT_EQ(sink.notes[0].rfind("rejected sample: sensor model sample for sensor id 'a'", 0), 0u) << sink.notes[0];
  EXPECT_NE(sink.notes[0].find("(1 identity mismatches so far)"), std::string::npos) << sink.notes[0];
  EXPECT_NE(sink.notes[2].find("(2001 identity mismatches so far)"), std::string::npos) << sink.notes[2];
  s.publishStatus(0);
  ASSERT_EQ(sink.status.size(), 1u);
  EXPECT_EQ(sink.status[0].samples_rejected, 2001u);
  EXPECT_TRUE(sink.status[0].sensors.empty());
  EXPECT_EQ(ToJson(st).at("identity_mismatch"), 2001);
}

}  // namespace
}  // namespace tessera
