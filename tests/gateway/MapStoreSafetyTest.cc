// The map file against what may lie in its directory (gateway/MapStore.h): a save
// never writes through a link or into a FIFO someone planted, a load never blocks on
// or moves what is not a regular file, a failed save leaves no temporary file behind,
// and a file that was refused and could not be set aside is never overwritten.
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/MapUpdate.h"
#include "gateway/MapStore.h"
#include "gateway/WorldMap.h"
#include "support/TempDir.h"

namespace tessera {
namespace {
namespace fs = std::filesystem;

constexpr int64_t kNowS = 1'800'000'000;
constexpr auto kHangLimit = std::chrono::seconds(5);

// Runs `fn` on a thread of its own and says whether it returned within `limit`. A
// call that never returns (blocked opening a FIFO) is left behind detached: it holds
// only what `fn` owns, and the end of the process ends it.
bool ReturnsWithin(std::chrono::seconds limit, std::function<void()> fn) {
  auto done = std::make_shared<std::promise<void>>();
  std::future<void> returned = done->get_future();
  std::thread([done, fn = std::move(fn)] {
    fn();
    done->set_value();
  }).detach();
  return returned.wait_for(limit) == std::future_status::ready;
}

std::vector<uint8_t> GoodMap(uint64_t sequence) {
  WorldMap m(WorldMapOptions{});
  MapUpdate u;
  u.session_id = 9;
  u.sequence = sequence;
  u.cell_m = 0.05;
  ChunkDelta d;
  d.key = {1, -1};
  d.revision = 1;
  d.delta.assign(ChunkDelta::kCells, 0.0f);
  for (int i = 0; i < 200; ++i) d.delta[static_cast<size_t>(i * 11)] = 1.25f;
  u.chunks.push_back(d);
  EXPECT_TRUE(m.apply(u).ok());
  return EncodeMapFile(m.snapshot(), (kNowS - 10) * 1'000'000'000);
}

std::vector<uint8_t> Slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}
void Spit(const std::string& p, const std::vector<uint8_t>& b) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}
// The names in `dir`, sorted: what a save left behind.
std::vector<std::string> Names(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}
uint64_t SequenceIn(const std::string& path) {
  auto c = DecodeMapFile(Slurp(path));
  if (!c.ok() || c->sessions.empty()) return 0;
  return c->sessions[0].last_sequence;
}
bool HasText(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

class MapStoreSafety : public ::testing::Test {
 protected:
  TempDir dir{"tessera-mapstore-safety"};
  std::string path = dir.file("map.twmf");
};

TEST_F(MapStoreSafety, ASymlinkAtTheOldTempPathIsNotFollowed) {
  TempDir elsewhere{"tessera-mapstore-victim"};
  const std::string victim = elsewhere.write("precious", "not yours to overwrite");
  fs::create_symlink(victim, path + ".tmp");
  MapStore store({path});
  const Status s = store.save(GoodMap(3));
  ASSERT_TRUE(s.ok()) << s.error().ToString();
  const std::vector<uint8_t> after = Slurp(victim);
  EXPECT_TRUE(std::string(after.begin(), after.end()) == "not yours to overwrite")
      << "the save wrote through the link (" << after.size() << " bytes now)";
  EXPECT_FALSE(fs::is_symlink(path)) << "the map file became the planted link";
  EXPECT_EQ(SequenceIn(path), 3u);
}

TEST_F(MapStoreSafety, AFifoAtTheOldTempPathDoesNotBlockTheSave) {
  ASSERT_EQ(::mkfifo((path + ".tmp").c_str(), 0600), 0) << std::strerror(errno);
  auto store = std::make_shared<MapStore>(MapStoreOptions{path});
  auto result = std::make_shared<std::optional<Status>>();
  auto bytes = std::make_shared<std::vector<uint8_t>>(GoodMap(4));
  ASSERT_TRUE(ReturnsWithin(kHangLimit, [store, result, bytes] { *result = store->save(*bytes); }))
      << "the save blocked on the FIFO";
  ASSERT_TRUE(result->has_value());
  EXPECT_TRUE((*result)->ok()) << (*result)->error().ToString();
  EXPECT_EQ(SequenceIn(path), 4u);
}

// What a load says about `path` when it is not a regular file: refused at once with
// `kind` named, left where it is (not moved aside), and not saved over afterwards.
void ExpectRefusedInPlace(const std::string& path, const std::string& kind, fs::file_type type) {
  auto store = std::make_shared<MapStore>(MapStoreOptions{path});
  auto map = std::make_shared<WorldMap>(WorldMapOptions{});
  auto report = std::make_shared<nlohmann::json>();
  ASSERT_TRUE(ReturnsWithin(kHangLimit, [store, map, report] { *report = LoadMapFile(*store, *map, kNowS); }))
      << "loading a " << kind << " blocked";
  const nlohmann::json& r = *report;
  EXPECT_EQ(r.value("result", ""), "refused") << r.dump();
  EXPECT_TRUE(HasText(r.value("error", ""), "not a regular file")) << r.dump();
  EXPECT_TRUE(HasText(r.value("error", ""), kind)) << r.dump();
  EXPECT_FALSE(r.contains("set_aside_as")) << "a " << kind << " was moved: " << r.dump();
  EXPECT_TRUE(r.value("left_in_place", false)) << r.dump();
  EXPECT_EQ(fs::symlink_status(path).type(), type) << "the " << kind << " is no longer there";
  auto saved = std::make_shared<std::optional<Status>>();
  auto bytes = std::make_shared<std::vector<uint8_t>>(GoodMap(1));
  ASSERT_TRUE(ReturnsWithin(kHangLimit, [store, saved, bytes] { *saved = store->save(*bytes); }));
  ASSERT_TRUE(saved->has_value());
  EXPECT_FALSE((*saved)->ok()) << "saved over a " << kind;
  EXPECT_EQ(fs::symlink_status(path).type(), type) << "a save replaced the " << kind;
}

TEST_F(MapStoreSafety, AFifoAsTheMapFileIsRefusedWithoutBlocking) {
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0) << std::strerror(errno);
  ExpectRefusedInPlace(path, "FIFO", fs::file_type::fifo);
}

TEST_F(MapStoreSafety, ADirectoryAsTheMapFileIsRefusedAndLeftWhereItIs) {
  fs::create_directory(path);
  ExpectRefusedInPlace(path, "directory", fs::file_type::directory);
}

TEST_F(MapStoreSafety, ADeviceAsTheMapFileIsRefusedAndLeftWhereItIs) {
  // /dev/null's numbers: opening it would succeed, moving it aside would take it away.
  if (::mknod(path.c_str(), S_IFCHR | 0600, makedev(1, 3)) != 0)
    GTEST_SKIP() << "cannot create a device node here (" << std::strerror(errno) << "; needs root)";
  ExpectRefusedInPlace(path, "character device", fs::file_type::character);
}

TEST_F(MapStoreSafety, ASymlinkAsTheMapFileIsRefusedAndLeftWhereItIs) {
  // A save would replace the link with a file of its own: what is loaded would not
  // be what is saved. The refusal asks for the real path.
  const std::string real = dir.file("real.twmf");
  Spit(real, GoodMap(2));
  fs::create_symlink(real, path);
  ExpectRefusedInPlace(path, "symbolic link", fs::file_type::symlink);
  EXPECT_EQ(SequenceIn(real), 2u);
}

TEST_F(MapStoreSafety, AFailedWriteRemovesItsTemporaryFile) {
  // A full disk: the first write goes half through, the next one fails.
  MapStoreOptions o{path};
  auto calls = std::make_shared<int>(0);
  o.file_ops.write = [calls](int fd, const void* data, size_t n) -> ssize_t {
    if ((*calls)++ == 0) return ::write(fd, data, n / 2);
    errno = ENOSPC;
    return -1;
  };
  Spit(path, GoodMap(1));
  MapStore store(o);
  const Status s = store.save(GoodMap(2));
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(HasText(s.error().message, std::strerror(ENOSPC))) << s.error().ToString();
  EXPECT_EQ(Names(dir.path()), std::vector<std::string>{"map.twmf"}) << "a partial temporary file was left";
  EXPECT_EQ(SequenceIn(path), 1u) << "the old file is not intact";
}

TEST_F(MapStoreSafety, AFailedRenameRemovesItsTemporaryFile) {
  MapStoreOptions o{path};
  o.file_ops.rename = [](const char*, const char*) {
    errno = EROFS;
    return -1;
  };
  MapStore store(o);
  const Status s = store.save(GoodMap(2));
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(HasText(s.error().message, std::strerror(EROFS))) << s.error().ToString();
  EXPECT_TRUE(Names(dir.path()).empty()) << "a temporary file was left";
}

// A real full disk: a tmpfs smaller than the map (root only; skipped elsewhere). The
// space the failed save took is given back.
TEST_F(MapStoreSafety, ASaveOnAFullFilesystemGivesItsSpaceBack) {
  const std::string mnt = dir.file("small");
  fs::create_directory(mnt);
  if (::mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=64k") != 0)
    GTEST_SKIP() << "cannot mount a tmpfs (" << std::strerror(errno) << "; needs root)";
  struct Unmount {
    std::string at;
    ~Unmount() { ::umount2(at.c_str(), MNT_DETACH); }
  } unmount{mnt};
  auto free_bytes = [&] {
    struct statvfs v{};
    ::statvfs(mnt.c_str(), &v);
    return static_cast<uint64_t>(v.f_bavail) * v.f_frsize;
  };
  const uint64_t free_before = free_bytes();
  MapStore store({mnt + "/map.twmf"});
  const Status s = store.save(std::vector<uint8_t>(256 * 1024, 0x5a));
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(HasText(s.error().message, std::strerror(ENOSPC))) << s.error().ToString();
  EXPECT_TRUE(Names(mnt).empty()) << "a partial temporary file was left";
  EXPECT_EQ(free_bytes(), free_before) << "the disk stays full";
}

TEST_F(MapStoreSafety, ACorruptMapThatCannotBeSetAsideIsNeverOverwritten) {
  // A read-only directory, as a seam (tests run as root, which chmod does not stop):
  // every rename fails with EROFS until the filesystem "becomes writable".
  auto read_only = std::make_shared<bool>(true);
  MapStoreOptions o{path};
  o.file_ops.rename = [read_only](const char* from, const char* to) {
    if (*read_only) {
      errno = EROFS;
      return -1;
    }
    return ::rename(from, to);
  };
  const std::vector<uint8_t> corrupt = {'T', 'W', 'M', 'F', 'n', 'o', 't', ' ', 'a', ' ', 'm', 'a', 'p'};
  Spit(path, corrupt);
  MapStore store(o);
  WorldMap map(WorldMapOptions{});
  const nlohmann::json r = LoadMapFile(store, map, kNowS);
  EXPECT_EQ(r.value("result", ""), "refused") << r.dump();
  EXPECT_TRUE(HasText(r.value("set_aside_error", ""), std::strerror(EROFS))) << r.dump();
  EXPECT_TRUE(r.value("left_in_place", false)) << r.dump();
  *read_only = false;
  MapUpdate u;
  u.session_id = 5;
  u.sequence = 1;
  u.cell_m = 0.05;
  ChunkDelta d;
  d.delta.assign(ChunkDelta::kCells, 0.0f);
  d.delta[0] = 1.0f;
  u.chunks.push_back(d);
  ASSERT_TRUE(map.apply(u).ok());
  MapSaver saver(map, store, 3600.0, 0);
  const Status s = saver.saveIfChanged();
  ASSERT_FALSE(s.ok()) << "saved over the refused file";
  EXPECT_TRUE(HasText(s.error().message, "could not be set aside")) << s.error().ToString();
  EXPECT_EQ(map.status()["map"]["last_save"]["ok"], false);
  saver.stop();
  EXPECT_TRUE(Slurp(path) == corrupt) << "the refused file was overwritten";
  EXPECT_EQ(Names(dir.path()), std::vector<std::string>{"map.twmf"});
}

}  // namespace
}  // namespace tessera
