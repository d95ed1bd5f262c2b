#pragma once
// Helpers of the bad-input matrix (docs/reliability.md): a cell-by-cell snapshot of
// the fused world grid, so every test can say "the map is unchanged" exactly (bit for
// bit, NaN for never observed included), and errors of a given kind and message.
// A test's temporary files: support/TempDir.h.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>
#include <initializer_list>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "core/Expected.h"
#include "core/WorldGrid.h"

namespace tessera::reliability {

// Every chunk of a grid, copied.
using GridSnapshot = std::map<ChunkKey, std::vector<float>>;

inline GridSnapshot Snapshot(const WorldGrid& grid) {
  GridSnapshot s;
  grid.forEachChunk([&](const ChunkKey& k, const WorldGrid::Chunk& c) { s.emplace(k, c); });
  return s;
}

// Bitwise equality, so NaN (never observed) equals NaN and -0 differs from +0.
inline ::testing::AssertionResult SameGrid(const GridSnapshot& before, const WorldGrid& grid) {
  const GridSnapshot after = Snapshot(grid);
  if (after.size() != before.size())
    return ::testing::AssertionFailure() << "chunk count changed: " << before.size() << " -> " << after.size();
  for (const auto& [k, cells] : before) {
    auto it = after.find(k);
    if (it == after.end()) return ::testing::AssertionFailure() << "chunk (" << k.cx << ", " << k.cy << ") is gone";
    if (std::memcmp(cells.data(), it->second.data(), cells.size() * sizeof(float)) != 0)
      return ::testing::AssertionFailure() << "chunk (" << k.cx << ", " << k.cy << ") changed";
  }
  return ::testing::AssertionSuccess();
}

// An error of the given kind whose message contains `what`.
template <class T>
::testing::AssertionResult FailsWith(const Expected<T>& result, ErrorKind kind, std::string_view what) {
  if (result.ok()) return ::testing::AssertionFailure() << "accepted, expected an error containing '" << what << "'";
  const Error& e = result.error();
  if (e.kind != kind)
    return ::testing::AssertionFailure() << "kind " << ToString(e.kind) << ", expected " << ToString(kind) << ": "
                                         << e.message;
  if (e.message.find(what) == std::string::npos)
    return ::testing::AssertionFailure() << "message '" << e.message << "' does not contain '" << what << "'";
  return ::testing::AssertionSuccess();
}

// Serializes m with its generated DDS type, then offers the type each prefix of
// `cut_bytes` bytes as a payload cut on the wire; a prefix the type accepts (Fast
// CDR throwing counts as refused, as dds/DdsContext.h TakeNext treats it) fails
// the test. Cuts beyond the payload are clamped to its length minus one.
template <class Type, class Msg>
void ExpectTruncatedPayloadsRefused(Msg m, std::initializer_list<uint32_t> cut_bytes) {
  Type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&m)());
  ASSERT_TRUE(type.serialize(&m, &payload));
  std::vector<uint32_t> cuts(cut_bytes);
  cuts.push_back(payload.length / 2);
  cuts.push_back(payload.length - 3);
  for (uint32_t cut : cuts) {
    cut = std::min(cut, payload.length - 1);
    eprosima::fastrtps::rtps::SerializedPayload_t part(payload.length);
    std::memcpy(part.data, payload.data, cut);
    part.length = cut;
    Msg out;
    bool ok = true;
    try {
      ok = type.deserialize(&part, &out);
    } catch (const std::exception&) {
      ok = false;
    }
    EXPECT_FALSE(ok) << "a payload cut to " << cut << " of " << payload.length << " bytes was accepted";
  }
}

}  // namespace tessera::reliability
