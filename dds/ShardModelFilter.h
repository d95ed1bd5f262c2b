#pragma once
// The DDS content filter that gives a fusion shard only the sensor models that can
// touch its chunks (fusion/ShardPartition.h). A shard subscribes to
// tessera/sensor_model through a ContentFilteredTopic of filter class
// kShardFilterClass, and its participant evaluates the filter on every model it
// receives, before the model enters the reader's history: a withheld model costs
// the shard one deserialization, never a queue slot, a decode or a warp, and it
// still asserts its writer's liveliness (Fast DDS's StatefulReader does so before
// filtering), so a sensor driving elsewhere stays alive here.
//
// Where the filter runs: Fast DDS 2.9 evaluates a reader's filter at the writer
// (and then sends nothing for a withheld model) only for writers with an infinite
// liveliness lease (DataWriterImpl, filtering_enabled) that share the factory. The
// sensors' writers have a 1 s lease, so that a killed sensor is seen within about
// a second (dds/DdsContext.cc); the models therefore still cross the network to
// every shard. A writer that registers this factory and has no lease gets
// writer-side filtering with nothing else changed.
//
// A model reaches shard I of N when
//   - its footprint (fusion/ModelFootprint.h), read from the wire without decoding
//     its cells (ReadModelReach), touches a chunk shard I owns; or
//   - it is the first of its sensor's process (sequence number 1): every shard
//     learns of the sensor's restart (fusion/GridFuser.cc, the sequence rule); or
//   - it cannot be read or is invalid: every shard refuses it and counts it, as an
//     unfiltered fusion does.
// A model that can touch no cell (nothing informative) reaches no shard.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/topic/IContentFilterFactory.hpp>

#include "SensorModel.h"  // generated from idl/SensorModel.idl
#include "core/Expected.h"
#include "fusion/ShardPartition.h"

namespace tessera {

// The filter class name every participant registers the factory under.
inline constexpr const char* kShardFilterClass = "TESSERA_SHARD_FOOTPRINT";

// What one shard's filter needs: its partition and the grid's cell size.
struct ShardFilterSpec {
  ShardPartitionOptions partition;
  double cell_m = 0.05;
  Status validate() const;
};

// The filter expression (fixed text) and its four parameters (shard index, shard
// count, super-tile chunks, cell size in metres with every digit a double has), as
// the shard's ContentFilteredTopic announces them to every writer.
const char* ShardFilterExpression();
std::vector<std::string> ShardFilterParameters(const ShardFilterSpec& spec);
// Refuses another expression, another number of parameters, anything but plain
// decimals, and a spec that does not validate().
Expected<ShardFilterSpec> ParseShardFilter(const std::string& expression, const std::vector<std::string>& parameters);

enum class ShardVerdict {
  kTouches,     // the footprint touches a chunk of the shard
  kFirstModel,  // sequence number 1: every shard gets it
  kInvalid,     // refused by the decoder: every shard gets it to refuse and count
  kElsewhere,   // touches no chunk of the shard (or no cell at all): withheld
};
ShardVerdict JudgeModelForShard(const msg::SensorModel& model, const ShardPartition& partition, double cell_m);
inline bool Delivers(ShardVerdict v) { return v != ShardVerdict::kElsewhere; }

// Per process, over every filter the factory made (in a shard: its reader's).
struct ShardFilterCounters {
  uint64_t evaluated = 0;
  uint64_t withheld = 0;    // kElsewhere
  uint64_t unreadable = 0;  // payloads that did not deserialize (delivered, for the shard to count)
};

class ShardModelFilterFactory final : public eprosima::fastdds::dds::IContentFilterFactory {
 public:
  // One per process, never destroyed: Fast DDS keeps a raw pointer to it in every
  // participant it is registered with and in every filter a writer made from it,
  // until those entities go, so a factory that outlives them all has no order of
  // destruction to get wrong.
  static ShardModelFilterFactory& Instance();

  // On a participant before its filtered topic is made (and on a writer's, before it
  // matches a shard, for writer-side filtering). Registering twice is fine.
  Status registerWith(eprosima::fastdds::dds::DomainParticipant& participant);
  ShardFilterCounters counters() const;

  ReturnCode_t create_content_filter(const char* filter_class_name, const char* type_name,
                                     const eprosima::fastdds::dds::TopicDataType* data_type,
                                     const char* filter_expression, const ParameterSeq& filter_parameters,
                                     eprosima::fastdds::dds::IContentFilter*& filter_instance) override;
  ReturnCode_t delete_content_filter(const char* filter_class_name,
                                     eprosima::fastdds::dds::IContentFilter* filter_instance) override;

  struct Atomics {
    std::atomic<uint64_t> evaluated{0}, withheld{0}, unreadable{0};
  };

 private:
  ShardModelFilterFactory() = default;
  Atomics counters_;
};

}  // namespace tessera
