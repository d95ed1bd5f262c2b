// `tessera`: one command with a subcommand per role, so users learn one thing on
// every host and container. `demo` starts the other roles as separate processes.
#include <cstdio>

#include "app/Commands.h"
#include "app/ModelCommand.h"
#include "app/ShutdownSignal.h"
#include "core/Clock.h"

namespace tessera {
int64_t NowNs() { return WallClockNs(); }
int64_t MonotonicNs() { return MonotonicClockNs(); }
}  // namespace tessera

int main(int argc, char** argv) {
  tessera::ShutdownSignal shutdown;  // first: every later thread inherits the signal mask
  CLI::App app{"Tessera: occupancy grids from many range sensors over DDS"};
  app.require_subcommand(1);
  tessera::AddDemoCommand(app, shutdown);
  tessera::AddLaserCommand(app, shutdown);
  tessera::AddFusionCommand(app, shutdown);
  tessera::AddGatewayCommand(app, shutdown);
  tessera::AddModelCommand(app);
  tessera::AddDepthCommand(app, shutdown);
  tessera::AddBenchCommand(app);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
