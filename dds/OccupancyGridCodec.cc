#include "dds/OccupancyGridCodec.h"

#include <cmath>

namespace tessera {

namespace {
builtin_interfaces::msg::dds_::Time_ RosTime(int64_t ns) {
  builtin_interfaces::msg::dds_::Time_ t;
  int64_t sec = ns / 1000000000, nsec = ns % 1000000000;
  if (nsec < 0) nsec += 1000000000, --sec;
  t.sec(static_cast<int32_t>(sec));
  t.nanosec(static_cast<uint32_t>(nsec));
  return t;
}
}  // namespace

void EncodeOccupancyGrid(const std::vector<int8_t>& raster, const OccupancyGridGeometry& g, int64_t stamp_ns,
                         int64_t map_load_ns, const std::string& frame_id, nav_msgs::msg::dds_::OccupancyGrid_& out) {
  out.header().stamp(RosTime(stamp_ns));
  out.header().frame_id(frame_id);
  auto& info = out.info();
  info.map_load_time(RosTime(map_load_ns));
  info.resolution(static_cast<float>(g.cell_m));
  info.width(g.width_cells);
  info.height(g.height_cells);
  info.origin().position().x(g.origin_x_m);
  info.origin().position().y(g.origin_y_m);
  info.origin().position().z(0.0);
  info.origin().orientation().x(0.0);
  info.origin().orientation().y(0.0);
  info.origin().orientation().z(0.0);
  info.origin().orientation().w(1.0);
  out.data() = raster;
}

void EncodeOccupancyGridUpdate(const std::vector<int8_t>& cells, int64_t x, int64_t y, int64_t width, int64_t height,
                               int64_t stamp_ns, const std::string& frame_id,
                               map_msgs::msg::dds_::OccupancyGridUpdate_& out) {
  out.header().stamp(RosTime(stamp_ns));
  out.header().frame_id(frame_id);
  out.x(static_cast<int32_t>(x));
  out.y(static_cast<int32_t>(y));
  out.width(static_cast<uint32_t>(width));
  out.height(static_cast<uint32_t>(height));
  out.data() = cells;
}

Status ValidateOccupancyGrid(const nav_msgs::msg::dds_::OccupancyGrid_& in) {
  const auto& info = in.info();
  if (!(std::isfinite(info.resolution()) && info.resolution() > 0.0f))
    return MakeError(ErrorKind::kInvalidArgument, "OccupancyGrid: resolution must be finite and > 0");
  if (static_cast<uint64_t>(info.width()) * info.height() != in.data().size())
    return MakeError(ErrorKind::kInconsistent, "OccupancyGrid: width x height (" + std::to_string(info.width()) + " x " +
                                                   std::to_string(info.height()) + ") != data size " +
                                                   std::to_string(in.data().size()));
  for (int8_t v : in.data())
    if (v < -1 || v > 100) return MakeError(ErrorKind::kOutOfRange, "OccupancyGrid: value " + std::to_string(v) + " not in -1..100");
  return OkStatus();
}

}  // namespace tessera
