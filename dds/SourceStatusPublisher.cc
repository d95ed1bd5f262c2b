#include "dds/SourceStatusPublisher.h"

#include <cmath>

#include "SourceStatusPubSubTypes.h"
#include "core/Clock.h"
#include "dds/KeyGuardedType.h"
#include "dds/SensorIdentity.h"

namespace tessera {

namespace {
// The IDL's bounds (idl/SourceStatus.idl): a longer string would be cut on the wire.
constexpr size_t kMaxSensorIdChars = 64, kMaxSourceChars = 16;

Status Validate(const SourceStatusPublisherOptions& o) {
  if (o.sensor_id.empty() || o.sensor_id.size() > kMaxSensorIdChars)
    return MakeError(ErrorKind::kInvalidArgument, "source status: sensor id must have 1..64 characters");
  if (o.source.size() > kMaxSourceChars || o.pose_source.size() > kMaxSourceChars)
    return MakeError(ErrorKind::kInvalidArgument, "source status: source and pose_source may have at most 16 characters");
  if (!std::isfinite(o.period_s) || o.period_s <= 0.0)
    return MakeError(ErrorKind::kInvalidArgument, "source status: period_s must be finite and > 0");
  return OkStatus();
}
}  // namespace

Expected<std::unique_ptr<SourceStatusPublisher>> SourceStatusPublisher::Create(
    DdsContext& ctx, const SourceStatusPublisherOptions& options) {
  if (auto st = Validate(options); !st) return st.error();
  // Under DDS Security in the sensor's own partition, as its models are
  // (dds/SensorModelPublisher.cc): fusion accepts a source status only when its
  // sensor_id is the one its writer's partition names.
  std::string partition;
  if (ctx.secured()) {
    auto p = SensorPartition(options.sensor_id);
    if (!p) return p.error();
    partition = std::move(*p);
  }
  auto writer = ctx.createWriter(
      TopicKind::kSourceStatus, dds::TypeSupport(new KeyGuardedType<msg::SourceStatusPubSubType>()), partition);
  if (!writer) return writer.error();
  return std::unique_ptr<SourceStatusPublisher>(new SourceStatusPublisher(options, *writer));
}

void SourceStatusPublisher::publishIfDue(const msg::SourceStat& stat) {
  const auto now = std::chrono::steady_clock::now();
  if (last_ != std::chrono::steady_clock::time_point{} && now - last_ < std::chrono::duration<double>(o_.period_s))
    return;
  publish(stat);
}

std::string_view ToString(SourceState state) {
  switch (state) {
    case SourceState::kRunning: return "running";
    case SourceState::kFinished: return "finished";
    case SourceState::kStopped: return "stopped";
  }
  return "running";
}

void SourceStatusPublisher::publish(const msg::SourceStat& stat, SourceState state) {
  last_ = std::chrono::steady_clock::now();
  msg_.sensor_id(o_.sensor_id);
  msg_.stamp_ns(WallClockNs());
  msg_.source(o_.source);
  msg_.pose_source(o_.pose_source);
  msg_.stat(stat);
  msg_.state(std::string(ToString(state)));
  // Keep last 1, transient local: a write never blocks for long, and one that fails
  // is replaced by the next period's, which holds every count anyway.
  (void)writer_->write(&msg_);
  // The last one says how the run ended: give fusion a moment to have it before the
  // process (and its participant) goes away.
  if (state != SourceState::kRunning) (void)writer_->wait_for_acknowledgments({1, 0});
}

}  // namespace tessera
