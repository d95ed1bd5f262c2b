#pragma once
// Options every DDS role shares, and how a command adapter exits on an environment failure.
#include <CLI/CLI.hpp>
#include <string>

#include "app/CliHelp.h"
#include "app/OptionChecks.h"
#include "dds/DdsContext.h"

namespace tessera {

inline void AddDdsOptions(CLI::App& cmd, DdsOptions& o) {
  cmd.add_option("--domain", o.domain_id, "DDS domain id")->check(FiniteIn(0, 232));
  AddChoiceOption(cmd, "--transport", o.transport,
                  Choices<TransportKind>{{"udp", TransportKind::kUdp}, {"shm", TransportKind::kSharedMemory}},
                  "udp (hosts and containers) or shm (shared memory on one host)");
  cmd.add_option("--profile", o.profile_file,
                 "Fast DDS XML profile file (deploy/profiles/): transports and discovery; replaces --transport "
                 "(default: $FASTRTPS_DEFAULT_PROFILES_FILE if set)")
      ->check(CLI::ExistingFile);
  cmd.add_option("--profile-name", o.profile_name,
                 "participant profile in that file (default: its is_default_profile=\"true\" one)");
  cmd.add_option("--security-dir", o.security.dir,
                 "DDS Security: directory with identity_ca.pem, permissions_ca.pem, governance.p7s, permissions.p7s "
                 "and NAME.cert.pem/NAME.key.pem (deploy/security/make-test-ca.sh; SECURITY.md); needs --security-name (default: none, no DDS Security)")
      ->check(CLI::ExistingDirectory);
  cmd.add_option("--security-name", o.security.name,
                 "DDS Security: this participant's identity in --security-dir (e.g. sensor, fusion, gateway) (default: none)");
}

// Exit with a message for an environment failure (used by the command adapters only).
[[noreturn]] inline void Fail(const std::string& role, const Error& e) {
  std::fprintf(stderr, "tessera %s: %s\n", role.c_str(), e.ToString().c_str());
  throw CLI::RuntimeError(2);
}

}  // namespace tessera
