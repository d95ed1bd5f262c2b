#pragma once
// A `tessera` process: the binary under test (TESSERA_BIN, set by tests/CMakeLists.txt),
// its arguments beginning with the command ("fusion", "laser", ...).
#include <string>
#include <utility>
#include <vector>

#include "support/TestProcess.h"

namespace tessera {

class TesseraProcess : public TestProcess {
 public:
  TesseraProcess(const std::string& name, std::vector<std::string> args, const fs::path& log_dir)
      : TestProcess(name, TESSERA_BIN, std::move(args), log_dir) {}
};

}  // namespace tessera
