// Bad-input matrix, row "persisted map file" (gateway/MapStore, docs/reliability.md):
// what the gateway does at start with the file it finds (LoadMapFile, the path
// app/GatewayCommand.cc runs). Per cell: the file is refused with a clear error
// (kind and reason, in the load report that /api/status shows under
// map.load), set aside as PATH.corrupt-<time> with its bytes intact, and the
// map stays empty: nothing of a bad file is half-loaded.
//
// The file carries a CRC-32 over everything (and the wavelet payload one of its
// own), so a damaged field is reported as a checksum mismatch first. To reach the
// checks behind the checksum (sizes, NaN, versions, sessions), the tests rewrite a
// field and reseal the file, as a buggy or hostile writer would.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "core/MapUpdate.h"
#include "gateway/MapStore.h"
#include "gateway/WorldMap.h"
#include "support/TempDir.h"
#include "tests/reliability/BadInputSupport.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

constexpr int64_t kNowS = 1'800'000'000;  // the load's "now" (2027)

// Byte offsets of the map file's fields (gateway/MapStore.h).
constexpr size_t kVersionAt = 4, kSavedAt = 8, kBoundsAt = 16, kSessionCountAt = 48, kSessionsAt = 52;
// ... and of the wavelet payload's (wavelet/WaveletMapCodec.h), from its start.
constexpr size_t kWvVersionAt = 4, kWvCellAt = 8, kWvScalingAt = 20;

// A map of two sessions with a few cells, as the gateway saves it.
std::vector<uint8_t> GoodFile() {
  WorldMap m(WorldMapOptions{});
  for (uint64_t session : {11u, 12u}) {
    MapUpdate u;
    u.session_id = session;
    u.sequence = 5;
    u.cell_m = 0.05;
    ChunkDelta d;
    d.key = {static_cast<int32_t>(session) - 12, 1};
    d.revision = 1;
    d.delta.assign(ChunkDelta::kCells, 0.0f);
    for (int i = 0; i < 300; ++i) d.delta[static_cast<size_t>(i * 13)] = session == 11 ? 1.5f : -2.0f;
    u.chunks.push_back(d);
    EXPECT_TRUE(m.apply(u).ok());
  }
  return EncodeMapFile(m.snapshot(), (kNowS - 60) * 1'000'000'000);
}

template <class T>
void Put(std::vector<uint8_t>& b, size_t at, T v) {
  ASSERT_LE(at + sizeof v, b.size());
  std::memcpy(b.data() + at, &v, sizeof v);  // little-endian host (x86-64, aarch64)
}
template <class T>
T Get(const std::vector<uint8_t>& b, size_t at) {
  T v{};
  std::memcpy(&v, b.data() + at, sizeof v);
  return v;
}
uint32_t Crc(const uint8_t* p, size_t n) { return static_cast<uint32_t>(crc32_z(0, p, n)); }

// The chunk revision section (format version 2): u32 tracking, u64 session, u32
// count, 16 bytes a chunk.
size_t RevisionsAt(const std::vector<uint8_t>& b) {
  return kSessionsAt + 16 * static_cast<size_t>(Get<uint32_t>(b, kSessionCountAt));
}
size_t WaveletAt(const std::vector<uint8_t>& b) {
  const size_t at = RevisionsAt(b);
  return at + 16 + 16 * static_cast<size_t>(Get<uint32_t>(b, at + 12)) + 8;
}
// Recomputes the wavelet payload's CRC (its last 4 bytes) and the file's.
void Reseal(std::vector<uint8_t>& b) {
  const size_t wv = WaveletAt(b), wv_end = b.size() - 4;
  if (wv + 8 <= wv_end && std::memcmp(b.data() + wv, "TWVM", 4) == 0)
    Put<uint32_t>(b, wv_end - 4, Crc(b.data() + wv, wv_end - 4 - wv));
  Put<uint32_t>(b, b.size() - 4, Crc(b.data(), b.size() - 4));
}

class BadInputMapFile : public ::testing::Test {
 protected:
  // `bytes` as the gateway's map file at start: refused with a reason containing
  // `what`, set aside intact, the map empty, and the report in the map's status.
  void ExpectRefused(const std::vector<uint8_t>& bytes, const std::string& what) {
    {
      std::ofstream f(store.path(), std::ios::binary | std::ios::trunc);
      f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    }
    WorldMap map(WorldMapOptions{});
    const WorldMapSnapshot empty = map.snapshot();
    const nlohmann::json r = LoadMapFile(store, map, kNowS);
    EXPECT_EQ(r.value("result", ""), "refused") << what << ": " << r.dump();
    EXPECT_NE(r.value("error", "").find(what), std::string::npos) << r.dump();
    EXPECT_EQ(map.status()["map"]["load"], r) << "the load is not reported in /api/status";
    const std::string aside = store.path() + ".corrupt-" + std::to_string(kNowS);
    EXPECT_EQ(r.value("set_aside_as", ""), aside);
    EXPECT_FALSE(fs::exists(store.path())) << "a refused file must not be loaded again or overwritten";
    std::ifstream in(aside, std::ios::binary);
    const std::vector<uint8_t> kept{std::istreambuf_iterator<char>(in), {}};
    EXPECT_EQ(kept, bytes) << "the refused file is not kept as it was";
    fs::remove(aside);
    const WorldMapSnapshot after = map.snapshot();
    EXPECT_EQ(after.wavelet, empty.wavelet) << what << ": something of the file reached the map";
    EXPECT_TRUE(after.sessions.empty());
    EXPECT_TRUE(after.bounds.empty());
  }
  static std::vector<uint8_t> Spoiled(const std::function<void(std::vector<uint8_t>&)>& spoil) {
    std::vector<uint8_t> b = GoodFile();
    spoil(b);
    Reseal(b);
    return b;
  }

  TempDir dir;
  MapStore store{MapStoreOptions{dir.file("map.twmf")}};
};

TEST_F(BadInputMapFile, GoodFileLoads) {  // the reference every cell below spoils
  const std::vector<uint8_t> good = GoodFile();
  dir.write("map.twmf", std::string(good.begin(), good.end()));
  WorldMap map(WorldMapOptions{});
  const nlohmann::json r = LoadMapFile(store, map, kNowS);
  ASSERT_EQ(r.value("result", ""), "loaded") << r.dump();
  EXPECT_EQ(map.sessions().size(), 2u);
  EXPECT_FLOAT_EQ(map.cell(-64, 64), 1.5f);
  EXPECT_FALSE(r.contains("saved_in_future"));
}

TEST_F(BadInputMapFile, MapFile_Truncated) {
  const std::vector<uint8_t> good = GoodFile();
  for (size_t n : {size_t{0}, size_t{3}, size_t{20}, kSessionsAt + 8, WaveletAt(good) + 30, good.size() - 1}) {
    const std::vector<uint8_t> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
    ExpectRefused(cut, n < 64 ? "truncated" : "checksum");
  }
  // Cut, then resealed (a writer that stopped early and still wrote a checksum).
  std::vector<uint8_t> short_wavelet(good.begin(), good.end() - 40);
  short_wavelet.resize(short_wavelet.size() + 4);
  Put<uint64_t>(short_wavelet, WaveletAt(short_wavelet) - 8, short_wavelet.size() - 4 - WaveletAt(short_wavelet));
  Reseal(short_wavelet);
  ExpectRefused(short_wavelet, "wavelet map");
}

TEST_F(BadInputMapFile, MapFile_Oversized) {
  MapStore small{MapStoreOptions{dir.file("small.twmf"), 4096}};
  dir.sparse("small.twmf", 1 << 20);
  WorldMap map(WorldMapOptions{});
  const nlohmann::json r = LoadMapFile(small, map, kNowS);
  EXPECT_EQ(r.value("result", ""), "refused");
  EXPECT_NE(r.value("error", "").find("limit"), std::string::npos) << r.dump();
  EXPECT_TRUE(map.snapshot().sessions.empty());
  ExpectRefused(Spoiled([](auto& b) { Put<uint32_t>(b, kSessionCountAt, 65); }), "65 sessions, at most 64");
  ExpectRefused(Spoiled([](auto& b) { Put<uint64_t>(b, WaveletAt(b) - 8, Get<uint64_t>(b, WaveletAt(b) - 8) + 1000); }),
                "the map is said to be");
  ExpectRefused(Spoiled([](auto& b) { Put<uint32_t>(b, RevisionsAt(b) + 12, uint32_t{1} << 25); }),
                "chunk revisions, at most");
}

TEST_F(BadInputMapFile, MapFile_NaN) {
  ExpectRefused(Spoiled([](auto& b) { Put<float>(b, WaveletAt(b) + kWvScalingAt, std::nanf("")); }),
                "root scaling not finite");
  ExpectRefused(Spoiled([](auto& b) {
                  Put<float>(b, WaveletAt(b) + kWvScalingAt, std::numeric_limits<float>::infinity());
                }),
                "root scaling not finite");
  ExpectRefused(Spoiled([](auto& b) { Put<double>(b, WaveletAt(b) + kWvCellAt, std::nan("")); }),
                "cell size out of range");
}

TEST_F(BadInputMapFile, MapFile_Negative) {
  ExpectRefused(Spoiled([](auto& b) { Put<double>(b, WaveletAt(b) + kWvCellAt, -0.05); }), "cell size out of range");
  ExpectRefused(Spoiled([](auto& b) { Put<int64_t>(b, kSavedAt, -1); }), "negative saved_unix_ns");
  // Bounds whose max lies below their min: not the bounds of the map's cells.
  ExpectRefused(Spoiled([](auto& b) {
                  Put<int64_t>(b, kBoundsAt + 16, Get<int64_t>(b, kBoundsAt) - 10);
                }),
                "bounds");
}

TEST_F(BadInputMapFile, MapFile_InconsistentSizes) {
  ExpectRefused(Spoiled([](auto& b) { Put<uint64_t>(b, WaveletAt(b) - 8, Get<uint64_t>(b, WaveletAt(b) - 8) - 1); }),
                "the map is said to be");
  // More chunk revisions than the bytes that follow hold.
  ExpectRefused(Spoiled([](auto& b) { Put<uint32_t>(b, RevisionsAt(b) + 12, uint32_t{1} << 20); }),
                "truncated in the chunk revisions");
  // A seed session without revision tracking (restore's check).
  ExpectRefused(Spoiled([](auto& b) { Put<uint64_t>(b, RevisionsAt(b) + 4, 42); }),
                "chunk revisions without revision tracking");
  // Bounds that do not hold every observed cell (restore's check: wider bounds
  // than the cells are accepted, WorldMap.cc, since bounds only ever grow).
  ExpectRefused(Spoiled([](auto& b) { Put<int64_t>(b, kBoundsAt + 16, Get<int64_t>(b, kBoundsAt) + 1); }), "bounds");
  // A map of another cell size than the gateway's (0.05 m).
  ExpectRefused(Spoiled([](auto& b) { Put<double>(b, WaveletAt(b) + kWvCellAt, 0.1); }), "cell");
  // The wavelet payload's node counts against its size.
  ExpectRefused(Spoiled([](auto& b) { Put<uint64_t>(b, WaveletAt(b) + 24, Get<uint64_t>(b, WaveletAt(b) + 24) + 1); }),
                "node counts do not match the size");
}

TEST_F(BadInputMapFile, MapFile_UnknownEnum) {
  ExpectRefused(Spoiled([](auto& b) { Put<uint32_t>(b, kVersionAt, 3); }), "format version 3, expected 1 or 2");
  ExpectRefused(Spoiled([](auto& b) { Put<uint32_t>(b, RevisionsAt(b), 2); }), "revision tracking 2, not 0 or 1");
  ExpectRefused(Spoiled([](auto& b) { Put<uint32_t>(b, WaveletAt(b) + kWvVersionAt, 9); }), "unsupported version 9");
  ExpectRefused(Spoiled([](auto& b) { b[0] = 'X'; }), "magic");
}

TEST_F(BadInputMapFile, MapFile_DuplicateOrOutOfOrder) {
  // The sessions are the file's sequence state: one twice, or id 0, is refused.
  ExpectRefused(Spoiled([](auto& b) {
                  for (size_t k = 0; k < 16; ++k) b[kSessionsAt + 16 + k] = b[kSessionsAt + k];
                }),
                "a session appears twice");
  ExpectRefused(Spoiled([](auto& b) { Put<uint64_t>(b, kSessionsAt, 0); }), "session id 0");
  // A good file's sequences make the history fusion re-delivers after a gateway
  // restart duplicates: skipped and counted, the loaded map unchanged.
  const std::vector<uint8_t> good = GoodFile();
  dir.write("map.twmf", std::string(good.begin(), good.end()));
  WorldMap map(WorldMapOptions{});
  ASSERT_EQ(LoadMapFile(store, map, kNowS).value("result", ""), "loaded");
  const std::vector<uint8_t> loaded = map.snapshot().wavelet;
  MapUpdate again;
  again.session_id = 11;
  again.sequence = 4;  // older than the file's 5
  again.cell_m = 0.05;
  ChunkDelta d;
  d.key = {-1, 1};
  d.revision = 1;
  d.delta.assign(ChunkDelta::kCells, 1.0f);
  again.chunks.push_back(d);
  auto r = map.apply(again);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r, ApplyOutcome::kDuplicate);
  EXPECT_EQ(map.status()["map"]["duplicates"].get<uint64_t>(), 1u);
  EXPECT_EQ(map.snapshot().wavelet, loaded);
}

TEST_F(BadInputMapFile, MapFile_FarTimestamps) {
  ExpectRefused(Spoiled([](auto& b) { Put<int64_t>(b, kSavedAt, std::numeric_limits<int64_t>::min()); }),
                "negative saved_unix_ns");
  // Saved "in the future" (this host's clock went back, or the file came from another
  // host): what was saved is still the map, so it loads, and the report says so.
  std::vector<uint8_t> future = Spoiled([](auto& b) { Put<int64_t>(b, kSavedAt, (kNowS + 30 * 86400) * 1'000'000'000); });
  dir.write("map.twmf", std::string(future.begin(), future.end()));
  WorldMap map(WorldMapOptions{});
  const nlohmann::json r = LoadMapFile(store, map, kNowS);
  EXPECT_EQ(r.value("result", ""), "loaded") << r.dump();
  EXPECT_TRUE(r.value("saved_in_future", false));
  EXPECT_EQ(map.status()["map"]["load"]["saved_in_future"], true);
  EXPECT_EQ(map.sessions().size(), 2u);
}

}  // namespace
}  // namespace tessera
