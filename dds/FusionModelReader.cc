#include "dds/FusionModelReader.h"

#include <exception>
#include <memory>

#include "dds/FusionWireDecoder.h"
#include "dds/FusionWriterKey.h"

namespace tessera {

namespace dds = eprosima::fastdds::dds;

namespace {
constexpr const char* kUndeserializable = "sensor model sample: payload could not be deserialized";
}  // namespace

FusionModelReader::FusionModelReader(dds::DataReader& reader, const WriterBindings* bindings)
    : reader_(reader), bindings_(bindings) {
  // Own one element: take copies into it (no loans to return). Fast DDS appends
  // after the current length, so every take starts from length 0 (resetTake).
  take_seq_.length(1);
  take_infos_.length(1);
  resetTake();
}

void FusionModelReader::resetTake() {
  take_seq_.length(0);
  take_infos_.length(0);
}

size_t FusionModelReader::takeInstance(FusionService& service, const dds::InstanceHandle_t& h, size_t max,
                                       int64_t now_wall, int64_t now_mono) {
  size_t taken = 0;
  while (taken < max) {
    ReturnCode_t rc;
    resetTake();
    try {
      rc = reader_.take_instance(take_seq_, take_infos_, 1, h);
    } catch (const std::exception&) {  // a payload the generated code cannot deserialize
      service.rejectUnreadable(kUndeserializable);
      ++taken;
      continue;
    }
    if (rc != ReturnCode_t::RETCODE_OK || take_seq_.length() == 0) break;
    accept(service, take_seq_[0], take_infos_[0], now_wall, now_mono);
    ++taken;
  }
  return taken;
}

void FusionModelReader::drain(FusionService& service) {
  const int64_t now_wall = service.clock().wall_ns(), now_mono = service.clock().monotonic_ns();
  // Instances fusion has not looked at (a new sensor, or one that came back after
  // losing its writers): read one sample (not taken: its queue's room decides
  // below) to learn which sensor the instance is.
  dds::InstanceHandle_t prev = dds::HANDLE_NIL;
  for (size_t guard = 0; guard < 4096; ++guard) {
    ReturnCode_t rc;
    resetTake();
    try {
      rc = reader_.read_next_instance(take_seq_, take_infos_, 1, prev, dds::ANY_SAMPLE_STATE, dds::NEW_VIEW_STATE,
                                      dds::ANY_INSTANCE_STATE);
    } catch (const std::exception&) {
      // The instance's first sample cannot be deserialized: take it out (Fast DDS
      // drops a sample whose deserialization throws during a take), count it, and
      // look at the same instance again, so it does not hide the instances after it.
      service.rejectUnreadable(kUndeserializable);
      resetTake();
      try {
        (void)reader_.take_next_instance(take_seq_, take_infos_, 1, prev, dds::ANY_SAMPLE_STATE, dds::NEW_VIEW_STATE,
                                         dds::ANY_INSTANCE_STATE);
      } catch (const std::exception&) {
      }
      continue;
    }
    if (rc != ReturnCode_t::RETCODE_OK || take_seq_.length() == 0) break;
    prev = take_infos_[0].instance_handle;
    if (take_infos_[0].valid_data) instance_sensor_.emplace(prev, take_seq_[0].sensor_id().to_string());
  }
  // Known sensors: newest-wins ones are emptied (bounded per pass, for fairness);
  // back-pressure ones only up to their queue's room, the rest stays in DDS.
  for (const auto& [h, id] : instance_sensor_) {
    const size_t budget = service.takeBudget(id);
    if (budget > 0) takeInstance(service, h, budget, now_wall, now_mono);
  }
}

void FusionModelReader::accept(FusionService& service, msg::SensorModel& m, const dds::SampleInfo& info,
                               int64_t now_wall, int64_t now_mono) {
  if (!info.valid_data) {
    // An instance state change: the sensor's writers are gone (unregistered or
    // lost liveliness). Samples already queued are still fused.
    auto it = instance_sensor_.find(info.instance_handle);
    if (it == instance_sensor_.end() || info.instance_state == dds::ALIVE_INSTANCE_STATE) return;
    // A dispose is one writer's word (any writer of the key may send one): under DDS
    // Security only the sensor's own writer may end its instance, or another
    // identity could mark a live sensor stale.
    if (bindings_ != nullptr && info.instance_state == dds::NOT_ALIVE_DISPOSED_INSTANCE_STATE) {
      const IdentityVerdict v = bindings_->check(WriterKeyOf(info.publication_handle), it->second);
      if (v.check != IdentityCheck::kMatch) {
        service.rejectIdentity(DescribeRefusal(v, it->second));
        return;
      }
    }
    service.onInstanceNotAlive(it->second);
    return;
  }
  const std::string id = m.sensor_id().to_string();
  instance_sensor_.emplace(info.instance_handle, id);
  if (bindings_ != nullptr) {
    // Before the sample reaches the sensor's queue, health or sequence tracking: a
    // forged sample must not touch the sensor it claims to be.
    const IdentityVerdict v = bindings_->check(WriterKeyOf(info.publication_handle), id);
    if (v.check != IdentityCheck::kMatch) {
      service.rejectIdentity(DescribeRefusal(v, id));
      return;
    }
  }
  const uint64_t seq = m.sequence_number();
  service.accept(id, seq, WriterKeyOf(info.publication_handle), std::make_unique<FusionWireModel>(std::move(m)),
                 now_wall, now_mono);
}

}  // namespace tessera
