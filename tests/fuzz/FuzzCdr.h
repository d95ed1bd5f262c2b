#pragma once
// A fuzz input as a DDS sample: the bytes as one serialized payload (encapsulation
// first), deserialized by the generated type as a reader does. Fast CDR throws for
// some malformed payloads; the readers catch that (dds/DdsContext.h TakeNext), so
// this does too and reports the input as unreadable.
#include <cstdint>
#include <cstring>
#include <exception>

#include <fastdds/rtps/common/SerializedPayload.h>

namespace tessera::fuzz {

// PubSubType: a generated FooPubSubType; its ::type is the sample. False when the
// bytes are not a sample of it (or more than max_bytes).
template <class PubSubType>
bool FromCdr(const uint8_t* data, size_t size, typename PubSubType::type& out, size_t max_bytes = 1u << 20) {
  if (size == 0 || size > max_bytes) return false;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
  std::memcpy(payload.data, data, size);
  payload.length = static_cast<uint32_t>(size);
  PubSubType type;
  try {
    return type.deserialize(&payload, &out);
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace tessera::fuzz
