// The persisted world map: round trip, atomic replacement (a crash mid-write leaves
// the old file loadable), corrupt and oversized files refused with a clear error.
#include "gateway/MapStore.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include <zlib.h>

#include "core/MapUpdate.h"

namespace tessera {
namespace {
namespace fs = std::filesystem;

class MapStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tessera-mapstore-" + std::to_string(getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A world map with a few chunks from one session.
  static WorldMapSnapshot Snapshot(float value, uint64_t sequence) {
    WorldMap m(WorldMapOptions{});
    MapUpdate u;
    u.session_id = 77;
    u.sequence = sequence;
    u.cell_m = 0.05;
    ChunkDelta d;
    d.key = {-2, 3};
    d.revision = 1;
    d.delta.assign(ChunkDelta::kCells, 0.0f);
    for (int i = 0; i < 500; ++i) d.delta[static_cast<size_t>(i * 7)] = value;
    u.chunks.push_back(d);
    EXPECT_TRUE(m.apply(u).ok());
    return m.snapshot();
  }
  static std::vector<uint8_t> Slurp(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), {}};
  }
  static void Spit(const fs::path& p, const std::vector<uint8_t>& b) {
    std::ofstream f(p, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  }
  // The temporary files of saves in dir_ (none once a save returned).
  std::vector<std::string> Temps(const MapStore& store) const {
    std::vector<std::string> temps;
    for (const auto& e : fs::directory_iterator(dir_))
      if (e.path().string().rfind(store.tempPrefix(), 0) == 0 || e.path().string() == store.path() + ".tmp")
        temps.push_back(e.path().string());
    return temps;
  }
  fs::path dir_;
};

TEST_F(MapStoreTest, RoundTrip) {
  const WorldMapSnapshot s = Snapshot(1.5f, 12);
  MapStore store({(dir_ / "map.twmf").string()});
  ASSERT_TRUE(store.save(EncodeMapFile(s, 1234567890)).ok());
  EXPECT_TRUE(Temps(store).empty());
  auto bytes = store.read();
  ASSERT_TRUE(bytes.ok()) << bytes.error().ToString();
  auto c = DecodeMapFile(*bytes);
  ASSERT_TRUE(c.ok()) << c.error().ToString();
  EXPECT_EQ(c->saved_unix_ns, 1234567890);
  ASSERT_EQ(c->sessions.size(), 1u);
  EXPECT_EQ(c->sessions[0].session_id, 77u);
  EXPECT_EQ(c->sessions[0].last_sequence, 12u);
  EXPECT_EQ(c->bounds.min_x, s.bounds.min_x);
  EXPECT_EQ(c->bounds.max_y, s.bounds.max_y);
  EXPECT_EQ(c->map.serialize(), s.wavelet);
  WorldMap m(WorldMapOptions{});
  ASSERT_TRUE(m.restore(std::move(c->map), c->sessions, c->bounds, c->chunk_revisions).ok());
  EXPECT_NEAR(m.cell(-128, 192), 1.5f, 1e-6f);
  EXPECT_TRUE(m.observed(-128, 192));
  EXPECT_FALSE(m.observed(-127, 192));
}

// A map saved while seeding keeps its chunk revisions (WorldMap.h ChunkRevisions).
TEST_F(MapStoreTest, RoundTripKeepsTheChunkRevisionsOfASeedingMap) {
  WorldMap m(WorldMapOptions{}, SeedMode::kFromGrid);
  std::vector<float> values(ChunkDelta::kCells, 0.5f);
  ASSERT_TRUE(m.seedChunk({3, -1}, 40, values.data()));
  ASSERT_TRUE(m.seedChunk({-2, 5}, 41, values.data()));
  const WorldMapSnapshot s = m.snapshot();
  auto c = DecodeMapFile(EncodeMapFile(s, 1));
  ASSERT_TRUE(c.ok()) << c.error().ToString();
  EXPECT_EQ(c->chunk_revisions.tracking, RevisionTracking::kTracking);
  EXPECT_EQ(c->chunk_revisions.session_id, 0u);  // no delta yet: the first session seen adopts them
  const std::vector<std::pair<ChunkKey, uint64_t>> expected = {{{3, -1}, 40}, {{-2, 5}, 41}};  // by (cy, cx)
  EXPECT_EQ(c->chunk_revisions.revisions, expected);
  WorldMap r(WorldMapOptions{});
  ASSERT_TRUE(r.restore(std::move(c->map), c->sessions, c->bounds, c->chunk_revisions).ok());
  EXPECT_EQ(r.snapshot().chunk_revisions.revisions, expected);
}

// The same bytes as EncodeMapFile, in format version 1 (no revision section): what
// gateways before version 2 saved.
std::vector<uint8_t> AsVersion1(std::vector<uint8_t> v2, size_t sessions) {
  const size_t revisions_at = 4 + 4 + 8 + 4 * 8 + 4 + sessions * 16;
  v2.erase(v2.begin() + static_cast<std::ptrdiff_t>(revisions_at),
           v2.begin() + static_cast<std::ptrdiff_t>(revisions_at + 4 + 8 + 4));  // tracking off, no chunks
  v2[4] = 1;
  v2.resize(v2.size() - 4);
  const uint32_t crc = static_cast<uint32_t>(crc32_z(0, v2.data(), v2.size()));
  for (int i = 0; i < 4; ++i) v2.push_back(static_cast<uint8_t>(crc >> (8 * i)));
  return v2;
}

// Rewrites the CRC after an edit, so that the decoder reaches the edited field.
void Reseal(std::vector<uint8_t>& b) {
  const uint32_t crc = static_cast<uint32_t>(crc32_z(0, b.data(), b.size() - 4));
  for (int i = 0; i < 4; ++i) b[b.size() - 4 + static_cast<size_t>(i)] = static_cast<uint8_t>(crc >> (8 * i));
}

TEST_F(MapStoreTest, AVersion1FileStillLoads) {
  const WorldMapSnapshot s = Snapshot(1.5f, 12);
  ASSERT_EQ(s.chunk_revisions.tracking, RevisionTracking::kOff);
  auto c = DecodeMapFile(AsVersion1(EncodeMapFile(s, 7), 1));
  ASSERT_TRUE(c.ok()) << c.error().ToString();
  ASSERT_EQ(c->sessions.size(), 1u);
  EXPECT_EQ(c->sessions[0].last_sequence, 12u);
  EXPECT_EQ(c->chunk_revisions.tracking, RevisionTracking::kOff);
  EXPECT_EQ(c->map.serialize(), s.wavelet);
}

TEST_F(MapStoreTest, MalformedChunkRevisionsAreRefused) {
  WorldMap m(WorldMapOptions{}, SeedMode::kFromGrid);
  std::vector<float> values(ChunkDelta::kCells, 0.5f);
  ASSERT_TRUE(m.seedChunk({0, 0}, 1, values.data()));
  ASSERT_TRUE(m.seedChunk({1, 0}, 2, values.data()));
  const std::vector<uint8_t> good = EncodeMapFile(m.snapshot(), 1);
  ASSERT_TRUE(DecodeMapFile(good).ok());
  const size_t at = 4 + 4 + 8 + 4 * 8 + 4;  // no sessions: the revision section follows
  auto expect_refused = [&](std::vector<uint8_t> b, const std::string& why) {
    Reseal(b);
    auto r = DecodeMapFile(b);
    ASSERT_FALSE(r.ok()) << why;
    EXPECT_NE(r.error().message.find(why), std::string::npos) << r.error().ToString();
  };
  auto b = good;
  b[at] = 2;  // tracking neither 0 nor 1
  expect_refused(b, "revision tracking 2");
  b = good;
  b[at + 12] = 0xff;  // a count beyond the file
  b[at + 13] = 0xff;
  expect_refused(b, "chunk revisions");
  b = good;
  b[at + 16 + 16] = 0;  // the second chunk's cx: 1 -> 0, a chunk twice
  expect_refused(b, "not sorted");
}

TEST_F(MapStoreTest, ACrashMidWriteLeavesTheOldFile) {
  MapStore store({(dir_ / "map.twmf").string()});
  const auto old_bytes = EncodeMapFile(Snapshot(1.0f, 5), 1);
  ASSERT_TRUE(store.save(old_bytes).ok());
  // The crash: the next save got as far as a partial temp file and died (and one of
  // a version that saved through PATH.tmp).
  auto new_bytes = EncodeMapFile(Snapshot(2.0f, 9), 2);
  new_bytes.resize(new_bytes.size() / 2);
  Spit(store.tempPrefix() + "0123456789abcdef", new_bytes);
  Spit(store.path() + ".tmp", new_bytes);
  auto c = DecodeMapFile(*store.read());
  ASSERT_TRUE(c.ok()) << c.error().ToString();
  EXPECT_EQ(c->sessions[0].last_sequence, 5u);
  // The restart loads the old file and removes the leftovers; the next save replaces
  // the file whole.
  WorldMap m(WorldMapOptions{});
  const nlohmann::json r = LoadMapFile(store, m, 1700000000);
  EXPECT_EQ(r.value("result", ""), "loaded") << r.dump();
  EXPECT_EQ(r.value("leftovers_removed", 0), 2) << r.dump();
  EXPECT_TRUE(Temps(store).empty());
  ASSERT_TRUE(store.save(EncodeMapFile(Snapshot(2.0f, 9), 2)).ok());
  c = DecodeMapFile(*store.read());
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->sessions[0].last_sequence, 9u);
  EXPECT_TRUE(Temps(store).empty());
}

TEST_F(MapStoreTest, CorruptFilesAreRefusedWithAClearErrorAndSetAside) {
  const auto good = EncodeMapFile(Snapshot(1.0f, 5), 1);
  ASSERT_TRUE(DecodeMapFile(good).ok());
  // Truncated at every length: an error, never a crash or a half map.
  for (size_t n = 0; n < good.size(); n += 97) {
    auto r = DecodeMapFile(std::span<const uint8_t>(good.data(), n));
    ASSERT_FALSE(r.ok()) << n;
  }
  auto flipped = good;
  flipped[flipped.size() / 2] ^= 0x10;
  auto r = DecodeMapFile(flipped);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("checksum"), std::string::npos) << r.error().ToString();
  auto magic = good;
  magic[0] = 'X';
  r = DecodeMapFile(magic);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("magic"), std::string::npos);

  MapStore store({(dir_ / "map.twmf").string()});
  Spit(store.path(), flipped);
  auto bytes = store.read();
  ASSERT_TRUE(bytes.ok());
  EXPECT_FALSE(DecodeMapFile(*bytes).ok());
  auto aside = store.setAside(1700000000);
  ASSERT_TRUE(aside.ok()) << aside.error().ToString();
  EXPECT_EQ(*aside, store.path() + ".corrupt-1700000000");
  EXPECT_TRUE(fs::exists(*aside));
  EXPECT_FALSE(fs::exists(store.path()));
  EXPECT_EQ(Slurp(*aside), flipped);
  // No file: "not found", told apart from other errors.
  auto missing = store.read();
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(MapStore::NotFound(missing.error()));
}

TEST_F(MapStoreTest, AFileLargerThanTheLimitIsRefusedUnread) {
  MapStoreOptions o;
  o.path = (dir_ / "map.twmf").string();
  o.max_file_bytes = 2048;
  MapStore store(o);
  Spit(o.path, std::vector<uint8_t>(4096, 0));
  auto r = store.read();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::kOutOfRange);
  EXPECT_FALSE(MapStore::NotFound(r.error()));
  EXPECT_FALSE(store.save(std::vector<uint8_t>(4096, 0)).ok());
  EXPECT_FALSE(MapStoreOptions{}.validate().ok());  // no path
}

TEST_F(MapStoreTest, SaveIntoAMissingDirectoryIsAnIoError) {
  MapStore store({(dir_ / "no-such-dir" / "map.twmf").string()});
  auto s = store.save(EncodeMapFile(Snapshot(1.0f, 1), 1));
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::kIo);
}

TEST_F(MapStoreTest, TheSaverWritesAChangedMapAndOnceMoreAtStop) {
  MapStore store({(dir_ / "map.twmf").string()});
  WorldMap m(WorldMapOptions{});
  MapUpdate u;
  u.session_id = 5;
  u.sequence = 1;
  u.cell_m = 0.05;
  ChunkDelta d;
  d.delta.assign(ChunkDelta::kCells, 0.0f);
  d.delta[0] = 1.0f;
  u.chunks.push_back(d);
  {
    // A long period: only stop() saves, and only because the map changed.
    MapSaver saver(m, store, 3600.0, m.version());
    EXPECT_TRUE(saver.saveIfChanged().ok());
    EXPECT_FALSE(std::filesystem::exists(store.path()));  // unchanged: nothing written
    ASSERT_TRUE(m.apply(u).ok());
    saver.stop();
  }
  auto c = DecodeMapFile(*store.read());
  ASSERT_TRUE(c.ok()) << c.error().ToString();
  ASSERT_EQ(c->sessions.size(), 1u);
  EXPECT_EQ(c->sessions[0].last_sequence, 1u);
  const auto st = m.status()["map"]["last_save"];
  EXPECT_EQ(st["ok"], true);
  EXPECT_EQ(st["version"], m.version());
  // The periodic thread: a short period saves the next change without stop().
  MapSaver saver(m, store, 0.05, m.version());
  u.sequence = 2;
  ASSERT_TRUE(m.apply(u).ok());
  for (int i = 0; i < 200; ++i) {
    c = DecodeMapFile(*store.read());
    if (c.ok() && c->sessions[0].last_sequence == 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->sessions[0].last_sequence, 2u);
}

TEST_F(MapStoreTest, AFailedSaveIsReportedAndKeepsTheOldFile) {
  MapStore store({(dir_ / "sub" / "map.twmf").string()});
  WorldMap m(WorldMapOptions{});
  MapUpdate u;
  u.session_id = 5;
  u.sequence = 1;
  u.cell_m = 0.05;
  ChunkDelta d;
  d.delta.assign(ChunkDelta::kCells, 0.0f);
  d.delta[0] = 1.0f;
  u.chunks.push_back(d);
  ASSERT_TRUE(m.apply(u).ok());
  MapSaver saver(m, store, 3600.0, 0);
  EXPECT_FALSE(saver.saveIfChanged().ok());  // the directory does not exist
  const auto st = m.status()["map"]["last_save"];
  EXPECT_EQ(st["ok"], false);
  EXPECT_NE(st["error"].get<std::string>().find("cannot create"), std::string::npos) << st.dump();
  std::filesystem::create_directories(dir_ / "sub");
  EXPECT_TRUE(saver.saveIfChanged().ok());  // retried: the map is still unsaved
  EXPECT_EQ(m.status()["map"]["last_save"]["ok"], true);
}

}  // namespace
}  // namespace tessera
