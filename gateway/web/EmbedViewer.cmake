# Usage: cmake -DIN=<file> -DOUT=<file.cc> -P EmbedViewer.cmake
# The page as a byte array (kViewerHtml, kViewerHtmlSize; gateway/http/ViewerEndpoint.cc).
cmake_minimum_required(VERSION 3.22)
file(READ "${IN}" hex HEX)
string(LENGTH "${hex}" hex_len)
math(EXPR size "${hex_len} / 2")
string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
# One source line per line of the page keeps the generated file readable.
string(REPLACE "0x0a," "0x0a,\n" bytes "${bytes}")
file(WRITE "${OUT}" "// Generated from ${IN}; do not edit.\n#include <cstddef>\n\nnamespace tessera::detail {\nextern const unsigned char kViewerHtml[] = {\n${bytes}0x00};\nextern const std::size_t kViewerHtmlSize = ${size};\n}  // namespace tessera::detail\n")
