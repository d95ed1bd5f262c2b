#pragma once
// Which sensor ids a DDS writer may write, under DDS Security (SECURITY.md, "Which
// sensor id a sensor identity may write"). A sensor's tessera/sensor_model writer
// is in the partition that names its sensor id (SensorPartition), and the signed
// permissions document lets each sensor identity publish only in the partitions of
// its own ids. The access-control plugin checks a writer's partitions against its
// identity's grant where the writer is created and, with the grant its participant
// sent in the authentication handshake, on every participant that matches it. So
// the partition a matched writer announced is authenticated, and fusion binds each
// writer to the id it names and accepts a sample only when the sample's sensor_id
// is that id (WriterBindings).
//
// Nothing here talks to DDS: dds/WriterIdentityListener.h feeds the bindings from
// discovery, dds/FusionModelReader.cc checks each sample against them.
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/Expected.h"

namespace tessera {

inline constexpr std::string_view kSensorPartitionPrefix = "tessera.sensor.";
// Fusion's reader (and its grant) take every sensor partition.
inline constexpr const char* kAnySensorPartition = "tessera.sensor.*";

// The partition of the writer of sensor `sensor_id`. Refused for an empty id and an
// id holding a partition wildcard character (* ? [ ] \), which would name several
// sensors' partitions at once.
Expected<std::string> SensorPartition(const std::string& sensor_id);

// The sensor id a writer with these partitions is bound to: exactly one partition,
// kSensorPartitionPrefix followed by an id that SensorPartition accepts. Anything
// else (no partition, several, a wildcard, another prefix) binds to no id.
std::optional<std::string> BoundSensorId(const std::vector<std::string>& partitions);

enum class IdentityCheck {
  kMatch,          // the sample's id is the writer's bound id
  kUnknownWriter,  // no discovery data for the writer
  kUnbound,        // the writer's partitions bind it to no id, or changed after it matched
  kMismatch,       // the writer is bound to another id
};

struct IdentityVerdict {
  IdentityCheck check = IdentityCheck::kUnknownWriter;
  std::string bound_id;  // kMismatch: the writer's id
};

// Why a sample was refused, for the log and fusion's last error ("" for kMatch).
std::string DescribeRefusal(const IdentityVerdict& verdict, const std::string& sample_sensor_id);

// Each discovered writer's binding, written by discovery (a DDS thread) and read by
// the fusion loop: the one lock is held only to store or look up one entry.
class WriterBindings {
 public:
  using Key = std::array<uint8_t, 16>;  // the writer's GUID (fusion/SensorHealth.h WriterKey)

  void onDiscovered(const Key& writer, const std::vector<std::string>& partitions);
  // A partition changed after matching unbinds the writer for good: the grant was
  // checked against the partition it matched with, and a writer must not move into
  // another sensor's id. An announcement with the same partition changes nothing.
  void onQosChanged(const Key& writer, const std::vector<std::string>& partitions);
  // The writer left. Its samples may still wait in the reader, so its binding is
  // kept until kRemovedKept writers have left after it.
  void onRemoved(const Key& writer);
  IdentityVerdict check(const Key& writer, const std::string& sample_sensor_id) const;
  size_t size() const;

  static constexpr size_t kRemovedKept = 1024;

 private:
  mutable std::mutex mu_;
  std::map<Key, std::optional<std::string>> bound_;
  std::deque<Key> removed_;  // oldest first
};

}  // namespace tessera
