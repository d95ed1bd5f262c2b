#include "app/Commands.h"
namespace tessera { void AddBenchWarpCommand(CLI::App&) {} }  // placeholder
