#pragma once
// For the corpus writers (tests/fuzz/make_<what>_corpus.cc): a sample serialized as a
// writer sends it (encapsulation first), written to a seed file after an optional
// text prefix (a target that reads more than the payload).
#include <fstream>
#include <string>
#include <string_view>

#include <fastdds/rtps/common/SerializedPayload.h>

namespace tessera::fuzz {

template <class PubSubType>
bool WriteCdr(const std::string& path, typename PubSubType::type& sample, std::string_view prefix = {}) {
  PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&sample)());
  if (!type.serialize(&sample, &payload)) return false;
  std::ofstream out(path, std::ios::binary);
  out << prefix;
  out.write(reinterpret_cast<const char*>(payload.data), payload.length);
  return static_cast<bool>(out);
}

}  // namespace tessera::fuzz
