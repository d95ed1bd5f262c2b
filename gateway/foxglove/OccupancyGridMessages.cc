#include "gateway/foxglove/OccupancyGridMessages.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "Ros2OccupancyGridPubSubTypes.h"
#include "core/IntegerDivision.h"

namespace tessera::foxglove {

namespace {

namespace ros = ::nav_msgs::msg::dds_;
namespace ros_map = ::map_msgs::msg::dds_;

void SetHeader(::std_msgs::msg::dds_::Header_& h, Ros2Time stamp, const std::string& frame_id) {
  h.stamp().sec(stamp.sec);
  h.stamp().nanosec(stamp.nanosec);
  h.frame_id(frame_id);
}

// The generated type's own serialize: exactly the bytes a DataWriter would send.
template <typename PubSubType, typename Msg>
Expected<std::string> Serialize(Msg& msg) {
  PubSubType type;
  const uint32_t size = type.getSerializedSizeProvider(&msg)();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(size);
  if (!type.serialize(&msg, &payload))
    return MakeError(ErrorKind::kInconsistent, "CDR serialization of a " + std::to_string(size) + "-byte message failed");
  return std::string(reinterpret_cast<const char*>(payload.data), payload.length);
}

int64_t Width(const CellBounds& b) { return b.max_x - b.min_x; }
int64_t Height(const CellBounds& b) { return b.max_y - b.min_y; }

}  // namespace

Ros2Time Ros2TimeOfNs(uint64_t unix_ns) {
  return {static_cast<int32_t>(unix_ns / 1000000000u), static_cast<uint32_t>(unix_ns % 1000000000u)};
}

int8_t OccupancyOf(float log_odds) {
  switch (PgmPixelOf(log_odds)) {
    case kPgmOccupied: return 100;
    case kPgmFree: return 0;
    default: return -1;
  }
}

Expected<MapRaster> PlanOccupancyGrid(const MapSource& source, uint64_t max_cells) {
  MapExportOptions o;
  o.max_cells = max_cells;
  for (o.level = 0;; ++o.level) {
    auto plan = PlanMapExport(source, o);
    if (plan.ok() || plan.error().kind != ErrorKind::kOutOfRange || o.level == 40) return plan;
  }
}

Expected<std::vector<int8_t>> ReadOccupancy(const MapSource& source, const MapRaster& raster,
                                            const CellBounds& blocks) {
  if (raster.blocks.empty()) return std::vector<int8_t>{-1};  // the empty map: one unknown cell
  const size_t n = static_cast<size_t>(Width(blocks) * Height(blocks));
  std::vector<float> values(n);
  if (Status s = source.readLevel(raster.level, blocks, raster.reduction, values.data()); !s) return s.error();
  std::vector<int8_t> out(n);
  std::transform(values.begin(), values.end(), out.begin(), OccupancyOf);
  return out;
}

Expected<std::string> OccupancyGridCdr(const MapSource& source, const MapRaster& raster, Ros2Time stamp,
                                       const std::string& frame_id) {
  auto cells = ReadOccupancy(source, raster, raster.blocks);
  if (!cells) return cells.error();
  ros::OccupancyGrid_ m;
  SetHeader(m.header(), stamp, frame_id);
  ros::MapMetaData_& info = m.info();
  info.map_load_time().sec(stamp.sec);
  info.map_load_time().nanosec(stamp.nanosec);
  info.resolution(static_cast<float>(raster.resolution_m));
  info.width(static_cast<uint32_t>(raster.width));
  info.height(static_cast<uint32_t>(raster.height));
  info.origin().position().x(raster.origin_x_m);
  info.origin().position().y(raster.origin_y_m);
  info.origin().position().z(0.0);
  info.origin().orientation().w(1.0);
  m.data(std::move(*cells));
  return Serialize<ros::OccupancyGrid_PubSubType>(m);
}

std::vector<CellBounds> UpdateRects(const MapRaster& raster, const std::vector<CellBounds>& cells, size_t max_rects) {
  std::vector<CellBounds> out;
  if (raster.blocks.empty()) return out;
  const int64_t k = int64_t{1} << std::min(raster.level, 62);
  for (const CellBounds& c : cells) {
    if (c.empty()) continue;
    const CellBounds b{std::max(FloorDiv(c.min_x, k), raster.blocks.min_x),
                       std::max(FloorDiv(c.min_y, k), raster.blocks.min_y),
                       std::min(CeilDiv(c.max_x, k), raster.blocks.max_x),
                       std::min(CeilDiv(c.max_y, k), raster.blocks.max_y)};
    if (!b.empty()) out.push_back(b);
  }
  if (out.size() > max_rects) {
    CellBounds all;
    for (const CellBounds& b : out) all = Union(all, b);
    out.assign(1, all);
  }
  return out;
}

Expected<std::string> OccupancyGridUpdateCdr(const MapSource& source, const MapRaster& raster,
                                             const CellBounds& blocks, Ros2Time stamp, const std::string& frame_id) {
  auto cells = ReadOccupancy(source, raster, blocks);
  if (!cells) return cells.error();
  ros_map::OccupancyGridUpdate_ m;
  SetHeader(m.header(), stamp, frame_id);
  m.x(static_cast<int32_t>(blocks.min_x - raster.blocks.min_x));
  m.y(static_cast<int32_t>(blocks.min_y - raster.blocks.min_y));
  m.width(static_cast<uint32_t>(Width(blocks)));
  m.height(static_cast<uint32_t>(Height(blocks)));
  m.data(std::move(*cells));
  return Serialize<ros_map::OccupancyGridUpdate_PubSubType>(m);
}

bool SameGrid(const MapRaster& a, const MapRaster& b) {
  return a.level == b.level && a.blocks.min_x == b.blocks.min_x && a.blocks.min_y == b.blocks.min_y &&
         a.blocks.max_x == b.blocks.max_x && a.blocks.max_y == b.blocks.max_y && a.width == b.width && a.height == b.height;
}

}  // namespace tessera::foxglove
