// libFuzzer target for the fusion shards' DDS content filter (dds/ShardModelFilter.h),
// both of its inputs from the network: the parameters a remote shard's reader
// announces (ParseShardFilter), and a sample payload judged the way the filter's
// evaluate() reads it (the encapsulation, then the CDR body, no decode of cells).
//
// Input: the parameters on the first line, separated by spaces; the rest is the
// payload. An accepted spec must validate and round-trip through
// ShardFilterParameters exactly; a payload the filter reads must get a verdict that
// agrees with the decoder and the fuser: kInvalid exactly when DecodeSensorModel refuses
// a model that is not a sensor's first or the fuser refuses its pose (WithinWorld), and
// kTouches exactly for the others whose footprint touches the shard.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>

#include "SensorModel.h"
#include "dds/SensorModelCodec.h"
#include "dds/ShardModelFilter.h"
#include "fusion/GridFuser.h"
#include "fusion/ModelFootprint.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > (1u << 20)) return 0;
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  const size_t eol = in.find('\n');
  const std::string_view line = in.substr(0, eol);
  std::vector<std::string> parameters;
  for (size_t at = 0; at <= line.size();) {
    const size_t sp = std::min(line.find(' ', at), line.size());
    parameters.emplace_back(line.substr(at, sp - at));
    at = sp + 1;
  }
  // Another expression is refused whatever the parameters.
  if (std::string(line) != tessera::ShardFilterExpression() && tessera::ParseShardFilter(std::string(line), parameters))
    std::abort();
  tessera::ShardFilterSpec spec;  // the default spec judges the payload when the parameters are refused
  spec.partition.shard_count = 2;
  if (auto parsed = tessera::ParseShardFilter(tessera::ShardFilterExpression(), parameters)) {
    if (!parsed->validate().ok()) std::abort();
    auto again = tessera::ParseShardFilter(tessera::ShardFilterExpression(), tessera::ShardFilterParameters(*parsed));
    if (!again || again->partition.shard_index != parsed->partition.shard_index ||
        again->partition.shard_count != parsed->partition.shard_count ||
        again->partition.super_tile_chunks != parsed->partition.super_tile_chunks || again->cell_m != parsed->cell_m)
      std::abort();
    spec = *parsed;
  }
  if (eol == std::string_view::npos) return 0;
  // The payload, read as the filter's evaluate() reads it.
  std::vector<char> payload(in.begin() + static_cast<std::ptrdiff_t>(eol) + 1, in.end());
  if (payload.empty()) return 0;
  tessera::msg::SensorModel m;
  try {
    eprosima::fastcdr::FastBuffer buffer(payload.data(), payload.size());
    eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
    cdr.read_encapsulation();
    m.deserialize(cdr);
  } catch (const std::exception&) {
    return 0;  // the filter delivers what it cannot read, and the reader refuses it
  }
  const tessera::ShardPartition partition(spec.partition);
  const tessera::ShardVerdict v = tessera::JudgeModelForShard(m, partition, spec.cell_m);
  const auto decoded = tessera::DecodeSensorModel(m);
  switch (v) {
    case tessera::ShardVerdict::kFirstModel:
      if (m.sequence_number() != 1) std::abort();
      break;
    case tessera::ShardVerdict::kInvalid:
      if (decoded.ok() && tessera::WithinWorld(decoded->T_world_vehicle) && tessera::WithinWorld(decoded->T_world_sensor()))
        std::abort();
      break;
    case tessera::ShardVerdict::kTouches:
    case tessera::ShardVerdict::kElsewhere: {
      if (!decoded.ok() || !tessera::WithinWorld(decoded->T_world_vehicle) ||
          !tessera::WithinWorld(decoded->T_world_sensor()))
        std::abort();
      const tessera::CellBounds fp = tessera::SectorFootprint(decoded->model.beams(), decoded->model.informativeRange(),
                                                              decoded->T_world_sensor(), spec.cell_m);
      const bool touches = !fp.empty() && partition.touches(fp);
      if (touches != (v == tessera::ShardVerdict::kTouches)) std::abort();
      break;
    }
  }
  return 0;
}
