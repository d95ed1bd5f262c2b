#pragma once
// What a benchmark report says about where it ran.
#include <string>

namespace tessera {

// "<CPU model name>, nproc <CPUs this process may run on>".
std::string MachineDescription();
// `git rev-parse --short HEAD` in the working directory, or "unknown".
std::string CommitDescription();

}  // namespace tessera
