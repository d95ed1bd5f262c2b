#include "app/Commands.h"
namespace tessera { void AddBenchWaveletCommand(CLI::App&) {} }  // placeholder
