#include "dds/SensorIdentity.h"

namespace tessera {

namespace {
// Partition names are fnmatch patterns on either side of a match, and in the grants.
bool HoldsWildcard(const std::string& s) { return s.find_first_of("*?[]\\") != std::string::npos; }
}  // namespace

Expected<std::string> SensorPartition(const std::string& sensor_id) {
  if (sensor_id.empty()) return MakeError(ErrorKind::kInvalidArgument, "an empty sensor id has no partition");
  if (HoldsWildcard(sensor_id))
    return MakeError(ErrorKind::kInvalidArgument,
                     "with DDS Security a sensor id may not hold * ? [ ] or \\ (its writer's partition, " +
                         std::string(kSensorPartitionPrefix) + "ID, would be a pattern naming other sensors)");
  return std::string(kSensorPartitionPrefix) + sensor_id;
}

std::optional<std::string> BoundSensorId(const std::vector<std::string>& partitions) {
  if (partitions.size() != 1) return std::nullopt;
  const std::string& p = partitions.front();
  if (p.size() <= kSensorPartitionPrefix.size() || p.compare(0, kSensorPartitionPrefix.size(), kSensorPartitionPrefix) != 0)
    return std::nullopt;
  std::string id = p.substr(kSensorPartitionPrefix.size());
  if (HoldsWildcard(id)) return std::nullopt;
  return id;
}

std::string DescribeRefusal(const IdentityVerdict& v, const std::string& sample_sensor_id) {
  const std::string head = "sensor model sample for sensor id '" + sample_sensor_id + "' ";
  switch (v.check) {
    case IdentityCheck::kMatch: return "";
    case IdentityCheck::kUnknownWriter:
      return head + "from a writer fusion has no discovery data for: identity not checked, refused";
    case IdentityCheck::kUnbound:
      return head + "from a writer bound to no sensor id (its partitions name no single sensor, or changed " +
             "after it matched): refused";
    case IdentityCheck::kMismatch:
      return head + "from a writer bound to sensor id '" + v.bound_id + "' (DDS Security partition " +
             std::string(kSensorPartitionPrefix) + v.bound_id + "): identity mismatch, refused";
  }
  return head + "refused";
}

void WriterBindings::onDiscovered(const Key& writer, const std::vector<std::string>& partitions) {
  std::lock_guard<std::mutex> lock(mu_);
  bound_[writer] = BoundSensorId(partitions);
}

void WriterBindings::onQosChanged(const Key& writer, const std::vector<std::string>& partitions) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = bound_.find(writer);
  if (it == bound_.end()) {
    bound_.emplace(writer, std::nullopt);  // never seen matching: nothing to keep
    return;
  }
  if (it->second != BoundSensorId(partitions)) it->second = std::nullopt;
}

void WriterBindings::onRemoved(const Key& writer) {
  std::lock_guard<std::mutex> lock(mu_);
  if (bound_.find(writer) == bound_.end()) return;
  removed_.push_back(writer);
  while (removed_.size() > kRemovedKept) {
    bound_.erase(removed_.front());
    removed_.pop_front();
  }
}

IdentityVerdict WriterBindings::check(const Key& writer, const std::string& sample_sensor_id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = bound_.find(writer);
  if (it == bound_.end()) return {IdentityCheck::kUnknownWriter, ""};
  if (!it->second) return {IdentityCheck::kUnbound, ""};
  if (*it->second != sample_sensor_id) return {IdentityCheck::kMismatch, *it->second};
  return {IdentityCheck::kMatch, *it->second};
}

size_t WriterBindings::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return bound_.size();
}

}  // namespace tessera
