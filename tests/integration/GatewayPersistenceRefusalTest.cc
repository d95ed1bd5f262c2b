// `tessera gateway --map-file` given something it must not save over: a FIFO or a
// directory (not a regular file), or a corrupt file on a read-only filesystem (it
// cannot be set aside). The gateway does not start: it exits 2 at once with a message
// that says why, and leaves the thing where it was (docs/persistence.md).
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "integration/IntegrationTest.h"
#include "integration/TesseraProcess.h"

namespace tessera {
namespace {

class GatewayPersistenceRefusal : public IntegrationTest {
 protected:
  GatewayPersistenceRefusal() : IntegrationTest("mapfile-refusal") {}
  // Starts the gateway on `map_file` and expects it to stop within a few seconds
  // with exit status 2 and `what` in its message; returns the message.
  std::string ExpectRefusedStart(const std::string& map_file, const std::vector<std::string>& what) {
    TesseraProcess gateway("gateway", {"gateway", "--domain", domain_, "--port", "0", "--map-file", map_file}, dir_);
    const int status = gateway.waitExit(15.0);
    EXPECT_EQ(status, 2) << (status < 0 ? "the gateway did not stop: " : "") << gateway.err();
    if (status < 0) gateway.kill9();
    const std::string err = gateway.err();
    for (const std::string& w : what) EXPECT_NE(err.find(w), std::string::npos) << "no \"" << w << "\" in: " << err;
    EXPECT_NE(err.find("not starting"), std::string::npos) << err;
    return err;
  }
};

TEST_F(GatewayPersistenceRefusal, AFifoStopsTheStartWithAClearError) {
  const std::string fifo = (dir_ / "world.twmf").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0) << std::strerror(errno);
  ExpectRefusedStart(fifo, {"not a regular file", "FIFO"});
  EXPECT_EQ(fs::symlink_status(fifo).type(), fs::file_type::fifo) << "the FIFO was moved";
}

TEST_F(GatewayPersistenceRefusal, ADirectoryStopsTheStartWithAClearError) {
  const std::string dir = (dir_ / "world.twmf").string();
  fs::create_directory(dir);
  ExpectRefusedStart(dir, {"not a regular file", "directory"});
  EXPECT_TRUE(fs::is_directory(dir)) << "the directory was moved";
}

// The filesystem read-only (a read-only bind mount: root only, skipped elsewhere):
// the corrupt file cannot be renamed aside. Once it is writable again, the file is
// still the one that was refused.
TEST_F(GatewayPersistenceRefusal, ACorruptFileThatCannotBeSetAsideStopsTheStart) {
  const fs::path ro = dir_ / "ro";
  fs::create_directory(ro);
  const std::string map_file = (ro / "world.twmf").string();
  const std::string corrupt = "TWMF not a map file, and on a filesystem that cannot rename it";
  std::ofstream(map_file, std::ios::binary) << corrupt;
  if (::mount(ro.c_str(), ro.c_str(), nullptr, MS_BIND, nullptr) != 0)
    GTEST_SKIP() << "cannot bind-mount (" << std::strerror(errno) << "; needs root)";
  struct Unmount {
    std::string at;
    ~Unmount() { ::umount2(at.c_str(), MNT_DETACH); }
  } unmount{ro.string()};
  ASSERT_EQ(::mount(nullptr, ro.c_str(), nullptr, MS_REMOUNT | MS_BIND | MS_RDONLY, nullptr), 0) << std::strerror(errno);
  ExpectRefusedStart(map_file, {"cannot use map file", "could not set it aside", std::strerror(EROFS)});
  ::umount2(ro.c_str(), MNT_DETACH);
  std::ifstream in(map_file, std::ios::binary);
  const std::string after{std::istreambuf_iterator<char>(in), {}};
  EXPECT_EQ(after, corrupt) << "the refused file was replaced";
}

}  // namespace
}  // namespace tessera
