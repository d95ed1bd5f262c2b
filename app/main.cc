// `tessera`: one command with a subcommand per role, so users learn one thing on
// every host and container. `demo` starts the other roles as separate processes.
#include "app/ShutdownSignal.h"
#include "app/TesseraApp.h"

int main(int argc, char** argv) {
  tessera::ShutdownSignal shutdown;  // first: every later thread inherits the signal mask
  CLI::App app{"Tessera: occupancy grids from many range sensors over DDS"};
  tessera::AddTesseraCommands(app, shutdown);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
