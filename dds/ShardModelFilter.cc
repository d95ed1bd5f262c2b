#include "dds/ShardModelFilter.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string_view>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>

#include "SensorModelPubSubTypes.h"
#include "dds/SensorModelCodec.h"
#include "fusion/GridFuser.h"
#include "fusion/ModelFootprint.h"

namespace tessera {

namespace dds = eprosima::fastdds::dds;

Status ShardFilterSpec::validate() const {
  if (auto s = partition.validate(); !s) return s;
  // Fusion's own range: a shard's cell size is its fuser's.
  if (!(cell_m >= kMinGridCellM && cell_m <= kMaxGridCellM))
    return MakeError(ErrorKind::kInvalidArgument, "cell_m must be in [0.001, 10] m");
  return OkStatus();
}

const char* ShardFilterExpression() {
  return "footprint touches shard %0 of %1 (super-tiles of %2 chunks, cells of %3 m)";
}

std::vector<std::string> ShardFilterParameters(const ShardFilterSpec& spec) {
  char cell[32];
  std::snprintf(cell, sizeof cell, "%.17g", spec.cell_m);  // round-trips the double exactly
  return {std::to_string(spec.partition.shard_index), std::to_string(spec.partition.shard_count),
          std::to_string(spec.partition.super_tile_chunks), cell};
}

namespace {
bool ParseInt(const std::string& s, int& out) {
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && p == end && !s.empty();
}
bool ParseDouble(const std::string& s, double& out) {
  // Digits, one point and an exponent only: no "inf", "nan", hex or spaces.
  if (s.empty() || s.find_first_not_of("0123456789.eE+-") != std::string::npos) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}
}  // namespace

Expected<ShardFilterSpec> ParseShardFilter(const std::string& expression, const std::vector<std::string>& parameters) {
  if (expression != ShardFilterExpression())
    return MakeError(ErrorKind::kInvalidArgument,
                     "shard filter: unknown expression '" + expression + "' (expected '" + ShardFilterExpression() + "')");
  if (parameters.size() != 4)
    return MakeError(ErrorKind::kInvalidArgument,
                     "shard filter: 4 parameters expected, " + std::to_string(parameters.size()) + " given");
  ShardFilterSpec spec;
  if (!ParseInt(parameters[0], spec.partition.shard_index) || !ParseInt(parameters[1], spec.partition.shard_count) ||
      !ParseInt(parameters[2], spec.partition.super_tile_chunks) || !ParseDouble(parameters[3], spec.cell_m))
    return MakeError(ErrorKind::kInvalidArgument, "shard filter: parameters must be three integers and a decimal");
  if (auto s = spec.validate(); !s) return MakeError(ErrorKind::kInvalidArgument, "shard filter: " + s.error().message);
  return spec;
}

ShardVerdict JudgeModelForShard(const msg::SensorModel& model, const ShardPartition& partition, double cell_m) {
  if (model.sequence_number() == 1) return ShardVerdict::kFirstModel;
  auto reach = ReadModelReach(model);
  // What the fuser refuses before its footprint (fusion/GridFuser.cc) every shard
  // gets, to refuse and count alike.
  if (!reach || !WithinWorld(reach->T_world_vehicle) || !WithinWorld(reach->T_world_sensor))
    return ShardVerdict::kInvalid;
  const CellBounds fp = SectorFootprint(reach->beams, reach->informative_range_m, reach->T_world_sensor, cell_m);
  if (fp.empty()) return ShardVerdict::kElsewhere;
  return partition.touches(fp) ? ShardVerdict::kTouches : ShardVerdict::kElsewhere;
}

namespace {

class ShardModelFilter final : public dds::IContentFilter {
 public:
  ShardModelFilter(const ShardFilterSpec& spec, ShardModelFilterFactory::Atomics& counters)
      : partition_(spec.partition), cell_m_(spec.cell_m), counters_(counters) {}

  bool evaluate(const SerializedPayload& payload, const FilterSampleInfo&, const GUID_t&) const override {
    counters_.evaluated.fetch_add(1, std::memory_order_relaxed);
    // One scratch sample per thread: Fast DDS may evaluate from the writing thread
    // and from its asynchronous sender at once; the sequences keep their capacity.
    thread_local msg::SensorModel scratch;
    bool read = false;
    try {
      // The generated type's deserialize() would write the payload's encapsulation
      // field, which Fast DDS owns: read it here instead. FastBuffer wants a mutable
      // pointer and only reads through it.
      eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(const_cast<unsigned char*>(payload.data)),
                                           payload.length);
      eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
      cdr.read_encapsulation();
      scratch.deserialize(cdr);
      read = true;
    } catch (const std::exception&) {  // fastcdr's exceptions derive from std::exception
      read = false;
    }
    if (!read) {
      counters_.unreadable.fetch_add(1, std::memory_order_relaxed);
      return true;
    }
    if (Delivers(JudgeModelForShard(scratch, partition_, cell_m_))) return true;
    counters_.withheld.fetch_add(1, std::memory_order_relaxed);
    return false;
  }

 private:
  ShardPartition partition_;
  double cell_m_;
  ShardModelFilterFactory::Atomics& counters_;
};

}  // namespace

ShardModelFilterFactory& ShardModelFilterFactory::Instance() {
  static ShardModelFilterFactory* const factory = new ShardModelFilterFactory();  // never destroyed: see the header
  return *factory;
}

Status ShardModelFilterFactory::registerWith(dds::DomainParticipant& participant) {
  if (participant.lookup_content_filter_factory(kShardFilterClass) == this) return OkStatus();
  if (participant.register_content_filter_factory(kShardFilterClass, this) != ReturnCode_t::RETCODE_OK)
    return MakeError(ErrorKind::kEnvironment,
                     std::string("cannot register the DDS content filter factory ") + kShardFilterClass);
  return OkStatus();
}

ShardFilterCounters ShardModelFilterFactory::counters() const {
  ShardFilterCounters c;
  c.evaluated = counters_.evaluated.load(std::memory_order_relaxed);
  c.withheld = counters_.withheld.load(std::memory_order_relaxed);
  c.unreadable = counters_.unreadable.load(std::memory_order_relaxed);
  return c;
}

dds::IContentFilterFactory::ReturnCode_t ShardModelFilterFactory::create_content_filter(
    const char* filter_class_name, const char* type_name, const dds::TopicDataType*, const char* filter_expression,
    const ParameterSeq& filter_parameters, dds::IContentFilter*& filter_instance) {
  // A filter of another class, or on another type, is not ours to make: refused,
  // a writer then sends that reader everything and its own participant filters.
  if (filter_class_name == nullptr || std::string_view(filter_class_name) != kShardFilterClass || type_name == nullptr ||
      msg::SensorModelPubSubType().getName() != std::string_view(type_name) || filter_expression == nullptr)
    return ReturnCode_t::RETCODE_BAD_PARAMETER;
  std::vector<std::string> parameters;
  for (dds::LoanableCollection::size_type i = 0; i < filter_parameters.length(); ++i)
    parameters.emplace_back(filter_parameters[i] != nullptr ? filter_parameters[i] : "");
  auto spec = ParseShardFilter(filter_expression, parameters);
  if (!spec) return ReturnCode_t::RETCODE_BAD_PARAMETER;
  // An update (new parameters for an existing filter) replaces it.
  delete static_cast<ShardModelFilter*>(filter_instance);
  filter_instance = new ShardModelFilter(*spec, counters_);
  return ReturnCode_t::RETCODE_OK;
}

dds::IContentFilterFactory::ReturnCode_t ShardModelFilterFactory::delete_content_filter(
    const char* filter_class_name, dds::IContentFilter* filter_instance) {
  if (filter_class_name == nullptr || std::string_view(filter_class_name) != kShardFilterClass)
    return ReturnCode_t::RETCODE_BAD_PARAMETER;
  delete static_cast<ShardModelFilter*>(filter_instance);
  return ReturnCode_t::RETCODE_OK;
}

}  // namespace tessera
