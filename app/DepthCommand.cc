#include "app/Commands.h"
namespace tessera { void AddDepthCommand(CLI::App&, ShutdownSignal&) {} }  // placeholder
