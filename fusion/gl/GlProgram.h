#pragma once
// A linked GLSL program from vertex and fragment source; the compiler's or linker's log
// in the error (kEnvironment) when it fails.
#include <string>

#include "core/Expected.h"
#include "fusion/gl/GlName.h"

namespace tessera::gl {

Expected<GlName> LinkProgram(const std::string& vertex, const std::string& fragment);
// A linked compute program (GL 4.3).
Expected<GlName> LinkComputeProgram(const std::string& compute);

}  // namespace tessera::gl
