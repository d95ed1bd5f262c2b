#include "dds/SensorModelCodec.h"

#include <algorithm>
#include <cmath>


namespace tessera {

Status SensorModelCodecOptions::validate() const {
  if (!(value_quantum > 0.0f && value_quantum <= 1.0f))
    return MakeError(ErrorKind::kInvalidArgument, "value_quantum must be in ]0, 1]");
  return OkStatus();
}

namespace {
int16_t Quantise(float v, float quantum) {
  if (std::isnan(v)) return 0;
  const double q = std::round(static_cast<double>(v) / quantum);
  return static_cast<int16_t>(std::clamp(q, -double{kSaturatedQ}, double{kSaturatedQ}));
}
float Dequantise(int16_t q, float quantum) {
  if (q >= kSaturatedQ) return INFINITY;
  if (q <= -kSaturatedQ) return -INFINITY;
  return static_cast<float>(q) * quantum;
}
msg::Pose2D ToMsg(const Pose2& p) {
  msg::Pose2D m;
  m.x_m(p.x_m);
  m.y_m(p.y_m);
  m.yaw_rad(p.yaw_rad);
  return m;
}
Pose2 FromMsg(const msg::Pose2D& m) { return {m.x_m(), m.y_m(), m.yaw_rad()}; }
}  // namespace

Status EncodeSensorModel(const SensorModelSample& s, const SensorModelCodecOptions& options, msg::SensorModel& out) {
  if (auto st = options.validate(); !st) return st;
  if (s.sensor_id.empty() || s.sensor_id.size() > 64)
    return MakeError(ErrorKind::kInvalidArgument, "sensor_id must have 1..64 characters");
  const BeamGeometry& g = s.model.beams();
  const RadialGeometry& r = s.model.radial();
  if (auto st = g.validate(); !st) return st;
  if (auto st = r.validate(); !st) return st;
  out.sensor_id(s.sensor_id);
  out.sequence_number(s.sequence);
  out.stamp_ns(s.stamp_ns);
  out.T_vehicle_sensor(ToMsg(s.T_vehicle_sensor));
  out.T_world_vehicle(ToMsg(s.T_world_vehicle));
  out.first_angle_rad(g.first_angle_rad);
  out.angle_increment_rad(g.angle_increment_rad);
  out.beam_count(static_cast<uint32_t>(g.beam_count));
  out.beam_aperture_rad(g.beam_aperture_rad);
  out.first_range_m(r.first_range_m);
  out.range_cell_m(r.cell_m);
  out.cell_count(static_cast<uint32_t>(r.cell_count));
  out.value_quantum(options.value_quantum);
  auto& counts = out.beam_run_count();
  auto& lengths = out.run_length();
  auto& values = out.run_value_q();
  counts.clear();
  lengths.clear();
  values.clear();
  counts.reserve(static_cast<size_t>(g.beam_count));
  for (int b = 0; b < g.beam_count; ++b) {
    const float* v = s.model.beam(b);
    // Truncate after the last cell that is non-zero once quantised.
    int n = r.cell_count;
    while (n > 0 && Quantise(v[n - 1], options.value_quantum) == 0) --n;
    uint16_t runs = 0;
    int i = 0;
    while (i < n) {
      const int16_t q = Quantise(v[i], options.value_quantum);
      int j = i + 1;
      while (j < n && Quantise(v[j], options.value_quantum) == q) ++j;
      lengths.push_back(static_cast<uint16_t>(j - i));
      values.push_back(q);
      ++runs;
      i = j;
    }
    counts.push_back(runs);
  }
  return OkStatus();
}

namespace {
Error BadModel(ErrorKind k, const std::string& m) { return MakeError(k, "sensor model sample: " + m); }

// A sample's poses, geometry and run tables, checked; nothing of its cells.
struct CheckedHeader {
  Pose2 T_vehicle_sensor, T_world_vehicle;
  BeamGeometry beams;
  RadialGeometry radial;
  float quantum = 0.0f;
};
Expected<CheckedHeader> CheckHeader(const msg::SensorModel& in) {
  CheckedHeader h;
  h.T_vehicle_sensor = FromMsg(in.T_vehicle_sensor());
  h.T_world_vehicle = FromMsg(in.T_world_vehicle());
  if (!h.T_vehicle_sensor.isFinite() || !h.T_world_vehicle.isFinite())
    return BadModel(ErrorKind::kInvalidArgument, "non-finite pose");
  h.beams = BeamGeometry{in.first_angle_rad(), in.angle_increment_rad(),
                         static_cast<int>(std::min<uint32_t>(in.beam_count(), 1u << 20)), in.beam_aperture_rad()};
  h.radial = RadialGeometry{in.first_range_m(), in.range_cell_m(),
                            static_cast<int>(std::min<uint32_t>(in.cell_count(), 1u << 20))};
  if (auto st = ValidateModelSize(h.beams, h.radial); !st) return BadModel(st.error().kind, st.error().message);
  h.quantum = in.value_quantum();
  if (!(h.quantum > 0.0f && h.quantum <= 1.0f)) return BadModel(ErrorKind::kInvalidArgument, "value_quantum must be in ]0, 1]");
  const auto& counts = in.beam_run_count();
  const auto& lengths = in.run_length();
  const auto& values = in.run_value_q();
  if (counts.size() != static_cast<size_t>(h.beams.beam_count))
    return BadModel(ErrorKind::kInconsistent, "beam_count is " + std::to_string(h.beams.beam_count) +
                                             " but beam_run_count has " + std::to_string(counts.size()) + " entries");
  if (lengths.size() != values.size())
    return BadModel(ErrorKind::kInconsistent, "run_length has " + std::to_string(lengths.size()) + " entries, run_value_q " +
                                             std::to_string(values.size()));
  size_t total_runs = 0;
  for (uint16_t c : counts) total_runs += c;
  if (total_runs != lengths.size())
    return BadModel(ErrorKind::kInconsistent, "beam_run_count sums to " + std::to_string(total_runs) + " runs but " +
                                             std::to_string(lengths.size()) + " are present");
  return h;
}

// One run of beam b, checked against the cells before it.
Status CheckRun(int b, int cell, int len, const RadialGeometry& r) {
  if (len == 0) return BadModel(ErrorKind::kInconsistent, "zero-length run in beam " + std::to_string(b));
  if (cell + len > r.cell_count)
    return BadModel(ErrorKind::kInconsistent, "beam " + std::to_string(b) + " runs cover more than cell_count = " +
                                             std::to_string(r.cell_count) + " cells");
  return OkStatus();
}

// Everything of a sample but its cells, checked; `written` says which cells of
// s.model may hold values of an earlier sample (all of them when unknown) and is
// updated as cells are written, so a decode that fails half-way leaves it true.
Status DecodeInto(const msg::SensorModel& in, SensorModelSample& s, std::vector<int>& written) {
  s.sensor_id = in.sensor_id().to_string();
  if (s.sensor_id.empty()) return BadModel(ErrorKind::kInvalidArgument, "empty sensor_id");
  s.sequence = in.sequence_number();
  s.stamp_ns = in.stamp_ns();
  auto h = CheckHeader(in);
  if (!h) return h.error();
  s.T_vehicle_sensor = h->T_vehicle_sensor;
  s.T_world_vehicle = h->T_world_vehicle;
  const BeamGeometry& g = h->beams;
  const RadialGeometry& r = h->radial;
  const float quantum = h->quantum;
  const auto& counts = in.beam_run_count();
  const auto& lengths = in.run_length();
  const auto& values = in.run_value_q();
  const BeamGeometry& og = s.model.beams();
  const RadialGeometry& orad = s.model.radial();
  const bool same_shape = og.beam_count == g.beam_count && orad.cell_count == r.cell_count &&
                          written.size() == static_cast<size_t>(g.beam_count);
  if (same_shape && og.first_angle_rad == g.first_angle_rad && og.angle_increment_rad == g.angle_increment_rad &&
      og.beam_aperture_rad == g.beam_aperture_rad && orad.first_range_m == r.first_range_m && orad.cell_m == r.cell_m) {
    // Same geometry: clear what the previous sample wrote (below, beam by beam).
  } else {
    s.model = PolarModel(g, r);  // all 0
    written.assign(static_cast<size_t>(g.beam_count), 0);
  }
  size_t j = 0;
  for (int b = 0; b < g.beam_count; ++b) {
    float* v = s.model.beam(b);
    int cell = 0;
    for (uint16_t k = 0; k < counts[static_cast<size_t>(b)]; ++k, ++j) {
      const int len = lengths[j];
      if (auto st = CheckRun(b, cell, len, r); !st) return st;
      const float val = Dequantise(values[j], quantum);
      std::fill(v + cell, v + cell + len, val);
      cell += len;
      written[static_cast<size_t>(b)] = std::max(written[static_cast<size_t>(b)], cell);
    }
    // Cells past this beam's runs are 0: clear what an earlier sample left there.
    int& w = written[static_cast<size_t>(b)];
    if (w > cell) std::fill(v + cell, v + w, 0.0f);
    w = cell;
    s.model.setWrittenExtent(b, cell);  // every cell from `cell` on is 0 now
  }
  return OkStatus();
}
}  // namespace

Expected<SensorModelSample> DecodeSensorModel(const msg::SensorModel& in) {
  SensorModelSample s;
  std::vector<int> written;
  if (auto st = DecodeInto(in, s, written); !st) return st.error();
  return s;
}

Expected<ModelReach> ReadModelReach(const msg::SensorModel& in) {
  if (in.sensor_id().to_string().empty()) return BadModel(ErrorKind::kInvalidArgument, "empty sensor_id");
  auto h = CheckHeader(in);
  if (!h) return h.error();
  const auto& counts = in.beam_run_count();
  const auto& lengths = in.run_length();
  const auto& values = in.run_value_q();
  // A beam's informative cells end with its last run of a non-zero value: every
  // quantum is in ]0, 1], so a non-zero q decodes to a non-zero value (Dequantise).
  int best = 0;
  size_t j = 0;
  for (int b = 0; b < h->beams.beam_count; ++b) {
    int cell = 0, informative = 0;
    for (uint16_t k = 0; k < counts[static_cast<size_t>(b)]; ++k, ++j) {
      const int len = lengths[j];
      if (auto st = CheckRun(b, cell, len, h->radial); !st) return st.error();
      cell += len;
      if (values[j] != 0) informative = cell;
    }
    best = std::max(best, informative);
  }
  ModelReach reach;
  reach.beams = h->beams;
  reach.T_world_vehicle = h->T_world_vehicle;
  reach.T_world_sensor = h->T_world_vehicle * h->T_vehicle_sensor;
  // As PolarModel::informativeRange computes it, operation for operation.
  reach.informative_range_m = best == 0 ? 0.0 : h->radial.first_range_m + best * h->radial.cell_m;
  return reach;
}

Status SensorModelDecoder::decode(const msg::SensorModel& in) { return DecodeInto(in, sample_, written_); }

size_t SerializedSize(const msg::SensorModel& in) {
  // The 4-byte encapsulation header precedes the CDR body on the wire.
  return 4 + msg::SensorModel::getCdrSerializedSize(in);
}

}  // namespace tessera
