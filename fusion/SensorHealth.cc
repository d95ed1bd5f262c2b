#include "fusion/SensorHealth.h"

#include <algorithm>
#include <cmath>

#include "core/Check.h"

namespace tessera {

Status SensorHealthOptions::validate() const {
  if (!(silence_stale_s > 0.0 && std::isfinite(silence_stale_s)))
    return MakeError(ErrorKind::kInvalidArgument, "silence_stale_s must be finite and > 0");
  if (!(silence_periods >= 1.0 && std::isfinite(silence_periods)))
    return MakeError(ErrorKind::kInvalidArgument, "silence_periods must be finite and >= 1");
  if (!(progress_stale_s > 0.0 && std::isfinite(progress_stale_s)))
    return MakeError(ErrorKind::kInvalidArgument, "progress_stale_s must be finite and > 0");
  return OkStatus();
}

const char* ToString(StaleReason r) {
  switch (r) {
    case StaleReason::kNone: return "live";
    case StaleReason::kLivelinessLost: return "liveliness lost";
    case StaleReason::kSilent: return "silent";
  }
  return "?";
}

SensorHealth::SensorHealth(SensorHealthOptions options) : options_(options) { TESSERA_CHECK(options_.validate().ok()); }

void SensorHealth::onSample(const std::string& sensor, const WriterKey& writer, int64_t now_ns) {
  Sensor& s = sensors_[sensor];
  if (std::find(s.writers.begin(), s.writers.end(), writer) == s.writers.end()) s.writers.push_back(writer);
  // A writer whose data arrives is alive unless DDS says otherwise later. Not an
  // overwrite: a sample taken after its writer's liveliness was lost may have been
  // received before (a killed process's queued samples); only the listener, whose
  // events come in order, revives a writer.
  writer_alive_.emplace(writer, true);
  // A valid sample makes a NOT_ALIVE instance ALIVE again (DDS's instance states),
  // and samples and instance states are taken in the order they reached the reader.
  s.instance_not_alive = false;
  if (s.samples > 0 && now_ns > s.last_sample_ns) {
    const double dt = static_cast<double>(now_ns - s.last_sample_ns) * 1e-9;
    s.mean_interval_s = s.samples == 1 ? dt : 0.8 * s.mean_interval_s + 0.2 * dt;
  }
  s.last_sample_ns = std::max(s.last_sample_ns, now_ns);
  ++s.samples;
}

void SensorHealth::onBacklog(const std::string& sensor, int64_t now_ns) {
  Sensor& s = sensors_[sensor];
  s.last_backlog_ns = std::max(s.last_backlog_ns, now_ns);
}

void SensorHealth::onProgress(const std::string& sensor, int64_t now_ns) {
  auto it = sensors_.find(sensor);
  if (it != sensors_.end()) it->second.last_progress_ns = std::max(it->second.last_progress_ns, now_ns);
}

void SensorHealth::onLiveliness(const WriterKey& writer, bool alive) { writer_alive_[writer] = alive; }

void SensorHealth::onInstanceNotAlive(const std::string& sensor) {
  // The instance's state, not its writers': a writer's liveliness comes only from
  // the listener. (Setting the writers dead here was wrong when the NOT_ALIVE state
  // was taken after the listener's "liveliness regained": the sensor stayed
  // "liveliness lost" while its samples were fused.)
  auto it = sensors_.find(sensor);
  if (it != sensors_.end()) it->second.instance_not_alive = true;
}

bool SensorHealth::writerAlive(const WriterKey& w) const {
  auto it = writer_alive_.find(w);
  return it != writer_alive_.end() && it->second;
}

bool SensorHealth::alive(const std::string& sensor) const {
  auto it = sensors_.find(sensor);
  if (it == sensors_.end() || it->second.instance_not_alive) return false;
  return std::any_of(it->second.writers.begin(), it->second.writers.end(), [&](const WriterKey& w) { return writerAlive(w); });
}

StaleReason SensorHealth::staleReason(const std::string& sensor, int64_t now_ns) const {
  auto it = sensors_.find(sensor);
  if (it == sensors_.end()) return StaleReason::kSilent;
  const Sensor& s = it->second;
  if (!alive(sensor)) return StaleReason::kLivelinessLost;
  const double limit_s = std::max(options_.silence_stale_s, options_.silence_periods * s.mean_interval_s);
  const int64_t last = std::max(s.last_sample_ns, s.last_backlog_ns);
  if (static_cast<double>(now_ns - last) * 1e-9 <= limit_s) return StaleReason::kNone;
  if (s.last_progress_ns > 0 && static_cast<double>(now_ns - s.last_progress_ns) * 1e-9 <= options_.progress_stale_s)
    return StaleReason::kNone;
  return StaleReason::kSilent;
}

std::vector<std::string> SensorHealth::sensors() const {
  std::vector<std::string> out;
  for (const auto& [id, _] : sensors_) out.push_back(id);
  return out;
}

}  // namespace tessera
