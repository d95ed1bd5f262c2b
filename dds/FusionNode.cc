#include "dds/FusionNode.h"

#include <algorithm>
#include <cstdio>

#include "SensorModelPubSubTypes.h"
#include "SourceStatusPubSubTypes.h"
#include "dds/KeyGuardedType.h"
#include "dds/SensorModelCodec.h"
#include "dds/ShardModelFilter.h"

namespace tessera {

Expected<std::unique_ptr<FusionNode>> FusionNode::Create(const FusionNodeOptions& options,
                                                         FusionServiceOptions service_options,
                                                         std::vector<std::unique_ptr<WarpBackend>> lanes) {
  std::unique_ptr<FusionNode> n(new FusionNode(options));
  // Under DDS Security every sensor writes in the partition of its sensor id, which
  // its grant must allow: fusion reads them all and binds each writer to its id
  // (dds/SensorIdentity.h). Without security there is no identity to bind.
  const bool secured = !options.dds.security.dir.empty();
  if (secured) {
    n->bindings_ = std::make_unique<WriterBindings>();
    n->identity_listener_ = std::make_unique<WriterIdentityListener>(*n->bindings_);
  }
  n->discovery_listener_ = std::make_unique<FusionDiscoveryListener>(n->identity_listener_.get());
  auto ctx = DdsContext::Create(options.dds, n->discovery_listener_.get());
  if (!ctx) return ctx.error();
  n->ctx_ = std::move(*ctx);
  const std::string model_partition = secured ? kAnySensorPartition : "";
  Expected<dds::DataReader*> reader = MakeError(ErrorKind::kEnvironment, "no reader");
  if (service_options.delivery == ModelDelivery::kShardFiltered) {
    ShardFilterSpec spec;
    spec.partition = *service_options.fuser.shard;  // FusionServiceOptions::validate: a shard of two or more
    spec.cell_m = service_options.fuser.cell_m;
    if (auto s = ShardModelFilterFactory::Instance().registerWith(*n->ctx_->participant()); !s) return s.error();
    reader = n->ctx_->createFilteredReader(
        TopicKind::kSensorModel, SensorModelTypeSupport(), model_partition,
        DdsContext::ContentFilter{kShardFilterClass, ShardFilterExpression(), ShardFilterParameters(spec)});
    if (!reader) {
      // Every model then, as an unfiltered shard takes them: slower, never wrong.
      std::fprintf(stderr, "tessera fusion: %s; the shard takes every model instead\n",
                   reader.error().ToString().c_str());
      service_options.delivery = ModelDelivery::kEvery;
    }
  }
  if (!reader) reader = n->ctx_->createReader(TopicKind::kSensorModel, SensorModelTypeSupport(), model_partition);
  if (!reader) return reader.error();
  n->reader_ = *reader;
  // Sensor processes' own counters, in their partitions as their models are.
  auto source_reader = n->ctx_->createReader(TopicKind::kSourceStatus,
                                             dds::TypeSupport(new KeyGuardedType<msg::SourceStatusPubSubType>()),
                                             secured ? kAnySensorPartition : "");
  if (source_reader) {
    n->source_reader_ = *source_reader;
  } else if (secured) {
    // A permissions document from before tessera/source_status (SECURITY.md) does not
    // grant it: fusion runs on without the sensors' source counters, and says so.
    std::fprintf(stderr,
                 "tessera fusion: no tessera/source_status reader (%s): sensors' source counters are not reported\n",
                 source_reader.error().ToString().c_str());
  } else {
    return source_reader.error();
  }
  n->listener_ = std::make_unique<FusionLivelinessListener>(*n->reader_, n->wake_);
  auto publisher = FusionPublisher::Create(*n->ctx_, options.map_frame);
  if (!publisher) return publisher.error();
  n->publisher_ = std::move(*publisher);
  n->decoder_ = std::make_unique<FusionWireDecoder>(service_options.max_batch);
  n->service_ =
      std::make_unique<FusionService>(std::move(service_options), std::move(lanes), *n->decoder_, *n->publisher_);
  n->model_reader_ = std::make_unique<FusionModelReader>(*n->reader_, n->bindings_.get());
  if (n->source_reader_ != nullptr)
    n->source_status_reader_ = std::make_unique<FusionSourceStatusReader>(*n->source_reader_, n->bindings_.get());
  return n;
}

void FusionNode::run(const std::function<bool()>& stop_requested) {
  FusionService& service = *service_;
  const FusionClock& clock = service.clock();
  dds::WaitSet waitset;
  reader_->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
  waitset.attach_condition(reader_->get_statuscondition());
  if (source_reader_ != nullptr) {
    source_reader_->get_statuscondition().set_enabled_statuses(dds::StatusMask::data_available());
    waitset.attach_condition(source_reader_->get_statuscondition());
  }
  waitset.attach_condition(stop_);
  waitset.attach_condition(wake_);
  service.start(clock.monotonic_ns());
  const FusionServiceOptions& o = service.options();
  std::fprintf(stderr,
               "tessera fusion: domain %d, cell %.3f m, clamp ±%.1f, backend %s x %d lanes, queue %d/%d per sensor, "
               "window %.0f x %.0f m\n",
               options_.dds.domain_id, o.fuser.cell_m, o.fuser.clamp_log_odds,
               std::string(service.fuser().backend().name()).c_str(), service.fuser().laneCount(),
               o.queues.capacity_per_sensor, o.queues.newest_wins_capacity, o.window.width_m, o.window.height_m);

  while (!stop_requested()) {
    const int64_t now = clock.monotonic_ns();
    if (service.queued() == 0) {
      const int64_t wait_ns = std::clamp<int64_t>(service.nextDueNs() - now, 0, 100 * 1000 * 1000);
      dds::ConditionSeq active;
      service.lap(FusionStage::kQueue);
      waitset.wait(active, eprosima::fastrtps::Duration_t(0, static_cast<uint32_t>(wait_ns)));
      service.lap(FusionStage::kWait);
      wake_.set_trigger_value(false);
    }
    for (const auto& e : listener_->take()) service.onLiveliness(e.writer, e.alive);
    // Before the models: a writer is discovered before its first model can arrive,
    // so every model drained below finds its writer's vehicle already known.
    for (const auto& e : discovery_listener_->take()) {
      if (e.removed)
        service.onWriterRemoved(e.writer);
      else
        service.onWriterUserData(e.writer, e.user_data);
    }
    model_reader_->drain(service);
    if (source_status_reader_) source_status_reader_->drain(service);
    service.lap(FusionStage::kTake);
    service.fuseBatch();
    service.publishDue(clock.monotonic_ns());
  }
  service.finish();
}

}  // namespace tessera
