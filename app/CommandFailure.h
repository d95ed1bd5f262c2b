#pragma once
// How a command that cannot go on says why: CLI11 prints its ValidationErrors but not a
// RuntimeError's message, so the message is printed here first, then the RuntimeError
// ends the command with exit status 2.
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

namespace tessera {

[[noreturn]] inline void FailCommand(const std::string& program, const std::string& message) {
  std::fprintf(stderr, "%s: %s\n", program.c_str(), message.c_str());
  throw CLI::RuntimeError(2);
}

}  // namespace tessera
