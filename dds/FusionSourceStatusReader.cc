#include "dds/FusionSourceStatusReader.h"

#include <exception>
#include <string>
#include <string_view>

#include "dds/DdsContext.h"
#include "dds/FusionWriterKey.h"

namespace tessera {

namespace {
SourceStatReport FromMsg(const msg::SourceStat& m) {
  SourceStatReport r;
  r.readings_received = m.readings_received();
  r.readings_published = m.readings_published();
  r.readings_rejected = m.readings_rejected();
  r.no_transform = m.no_transform();
  r.tilted = m.tilted();
  r.late = m.late();
  r.no_camera_info = m.no_camera_info();
  r.transform_seen = m.transform_seen();
  r.newest_transform_age_s = m.newest_transform_age_s();
  return r;
}
}  // namespace

void FusionSourceStatusReader::drain(FusionService& service) {
  eprosima::fastdds::dds::SampleInfo info;
  for (size_t i = 0; i < kMaxPerDrain; ++i) {
    // Not TakeNext: an instance state change (a sensor process gone) is skipped, and
    // the samples behind it are taken in the same drain.
    ReturnCode_t rc;
    try {
      rc = reader_.take_next_sample(&sample_, &info);
    } catch (const std::exception&) {  // a payload the generated code cannot deserialize
      service.rejectUnreadable("source status sample: payload could not be deserialized");
      continue;
    }
    if (rc != ReturnCode_t::RETCODE_OK) break;
    if (!info.valid_data) continue;
    const std::string id = sample_.sensor_id().to_string();
    if (bindings_ != nullptr) {
      const IdentityVerdict v = bindings_->check(WriterKeyOf(info.publication_handle), id);
      if (v.check != IdentityCheck::kMatch) {
        // DescribeRefusal names a sensor model; this is a source status.
        std::string why = DescribeRefusal(v, id);
        constexpr std::string_view kModel = "sensor model sample";
        if (why.rfind(kModel, 0) == 0) why.replace(0, kModel.size(), "source status sample");
        service.rejectIdentity(why);
        continue;
      }
    }
    SourceStatusReport r;
    r.source = sample_.source().to_string();
    r.pose_source = sample_.pose_source().to_string();
    r.state = sample_.state().to_string();
    r.stamp_ns = sample_.stamp_ns();
    r.received_ns = service.clock().wall_ns();
    r.stat = FromMsg(sample_.stat());
    service.onSourceStatus(id, std::move(r));
  }
}

}  // namespace tessera
