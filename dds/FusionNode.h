#pragma once
// The fusion service on DDS: FusionService (fusion/FusionService.h) fed by the
// tessera/sensor_model reader (FusionModelReader), the tessera/source_status reader
// (FusionSourceStatusReader) and writer liveliness (FusionLivelinessListener), publishing through FusionPublisher. run() is the
// WaitSet loop: wait (only when nothing is queued) until data, a liveliness event,
// a stop or the next publication is due; then drain, fuse one batch, publish.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dds/DdsContext.h"
#include "dds/FusionDiscoveryListener.h"
#include "dds/FusionLivelinessListener.h"
#include "dds/FusionModelReader.h"
#include "dds/FusionPublisher.h"
#include "dds/FusionSourceStatusReader.h"
#include "dds/FusionWireDecoder.h"
#include "dds/SensorIdentity.h"
#include "dds/WriterIdentityListener.h"
#include "fusion/FusionService.h"

namespace tessera {

struct FusionNodeOptions {
  DdsOptions dds;
  std::string map_frame = "map";  // frame_id of rt/map
};

class FusionNode {
 public:
  // The service options must be valid (FusionServiceOptions::validate()).
  static Expected<std::unique_ptr<FusionNode>> Create(const FusionNodeOptions& options,
                                                      FusionServiceOptions service_options,
                                                      std::vector<std::unique_ptr<WarpBackend>> lanes);
  FusionNode(const FusionNode&) = delete;
  FusionNode& operator=(const FusionNode&) = delete;

  // Runs until stop_requested() is true (checked after every wake-up; requestStop()
  // wakes the loop), then fuses and publishes what is queued (FusionService::finish).
  void run(const std::function<bool()>& stop_requested);
  // Thread-safe (e.g. from a signal watcher).
  void requestStop() { stop_.set_trigger_value(true); }
  const FusionService& service() const { return *service_; }

 private:
  explicit FusionNode(const FusionNodeOptions& options) : options_(options) {}

  FusionNodeOptions options_;
  // DDS Security only: each sensor-model writer's bound sensor id, fed by the
  // participant's listener, which must outlive the participant (declared before
  // the context, so destroyed after it).
  std::unique_ptr<WriterBindings> bindings_;
  std::unique_ptr<WriterIdentityListener> identity_listener_;
  // The participant's listener: sensor model writers' vehicles, passing every
  // announcement on to identity_listener_ (when secured). Same lifetime rule.
  std::unique_ptr<FusionDiscoveryListener> discovery_listener_;
  // Declaration order is destruction order reversed: the listener goes first (it
  // detaches from the reader), the context, with the reader and writers, last.
  std::unique_ptr<DdsContext> ctx_;
  dds::DataReader* reader_ = nullptr;
  dds::DataReader* source_reader_ = nullptr;  // tessera/source_status
  dds::GuardCondition wake_, stop_;
  std::unique_ptr<FusionPublisher> publisher_;
  std::unique_ptr<FusionWireDecoder> decoder_;
  std::unique_ptr<FusionService> service_;
  std::unique_ptr<FusionModelReader> model_reader_;
  std::unique_ptr<FusionSourceStatusReader> source_status_reader_;
  std::unique_ptr<FusionLivelinessListener> listener_;
};

}  // namespace tessera
