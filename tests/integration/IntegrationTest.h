#pragma once
// The fixture of the tests that run real processes on DDS. A test that replays a data
// set is skipped, naming the file, when it is missing. Each test gets a folder of its
// own (tessera-NAME-PID under the temp folder: the processes' logs and files), removed
// when the test passed and kept, with the end of every log printed, when it failed;
// and a DDS domain no other test process holds (tests/support/TestIds.h), so that a
// parallel ctest run never mixes two deployments.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <utility>

#include "support/TestIds.h"
#include "support/TestProcess.h"

namespace tessera {

#ifdef TESSERA_DATA_DIR
// The Intel Research Lab log, corrected poses (under TESSERA_DATA_DIR).
inline std::string IntelLabLog() { return std::string(TESSERA_DATA_DIR) + "/intel-lab/intel-corrected.log.gz"; }
#endif

class IntegrationTest : public ::testing::Test {
 protected:
  // `name` names the folder; `dataset`, when not empty, is a file the test needs.
  explicit IntegrationTest(std::string name, std::string dataset = "")
      : name_(std::move(name)), dataset_(std::move(dataset)) {}

  void SetUp() override {
    if (!dataset_.empty() && !fs::exists(dataset_)) GTEST_SKIP() << "dataset missing: " << dataset_;
    dir_ = fs::temp_directory_path() / ("tessera-" + name_ + "-" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    domain_id_ = ClaimTestDomain();
    domain_ = std::to_string(domain_id_);
  }
  void TearDown() override {
    if (dir_.empty()) return;
    if (HasFailure()) {
      std::printf("logs and files kept in %s\n", dir_.c_str());
      PrintLogTails(dir_);
    } else {
      fs::remove_all(dir_);
    }
  }

  fs::path dir_;
  int domain_id_ = 0;
  std::string domain_;  // domain_id_ as a command-line argument

 private:
  std::string name_, dataset_;
};

}  // namespace tessera
