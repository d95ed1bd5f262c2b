#include "app/Commands.h"
namespace tessera { void AddBenchWireCommand(CLI::App&) {} }  // placeholder
