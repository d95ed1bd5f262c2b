#include "app/TesseraApp.h"

#include "TesseraVersion.h"
#include "app/CliHelp.h"
#include "app/Commands.h"
#include "app/ModelCommand.h"
#include "core/Clock.h"

namespace tessera {

int64_t NowNs() { return WallClockNs(); }
int64_t MonotonicNs() { return MonotonicClockNs(); }

void AddTesseraCommands(CLI::App& app, ShutdownSignal& shutdown) {
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("tessera ") + TESSERA_VERSION + " (commit " + TESSERA_COMMIT + ")",
                       "print the version and the commit it was built from, and exit");
  ShowDefaults(app);  // before the subcommands, which take it over
  AddDemoCommand(app, shutdown);
  AddLaserCommand(app, shutdown);
  AddFusionCommand(app, shutdown);
  AddGatewayCommand(app, shutdown);
  AddModelCommand(app);
  AddDepthCommand(app, shutdown);
  AddBenchCommand(app);
}

}  // namespace tessera
