# Usage: cmake -DTEMPLATE=index.html -DLEAFLET_JS=... -DLEAFLET_CSS=... -DVIEWER_JS=...
#              -DVIEWER_CSS=... -DOUT=page.html -P InlineViewer.cmake
# Replaces the markers /*INLINE leaflet.css*/, /*INLINE viewer.css*/ (inside <style>) and
# /*INLINE leaflet.js*/, /*INLINE viewer.js*/ (inside <script>) of the template by those files.
cmake_minimum_required(VERSION 3.22)
function(inline_into page_var marker file closing_tag)
  if(NOT EXISTS "${file}")
    message(FATAL_ERROR "InlineViewer: ${file} is missing (did npm ci run?)")
  endif()
  file(READ "${file}" text)
  # Source maps are not shipped; the comment would make devtools ask for one.
  string(REGEX REPLACE "\n//# sourceMappingURL=[^\n]*" "\n" text "${text}")
  string(REGEX REPLACE "/\\*# sourceMappingURL=[^*]*\\*/" "" text "${text}")
  # Inlined text must not end its own element early.
  string(TOLOWER "${text}" lower)
  string(FIND "${lower}" "</${closing_tag}" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "InlineViewer: ${file} contains </${closing_tag}: cannot inline it")
  endif()
  string(FIND "${${page_var}}" "${marker}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "InlineViewer: marker ${marker} not in ${TEMPLATE}")
  endif()
  string(REPLACE "${marker}" "${text}" page "${${page_var}}")
  set(${page_var} "${page}" PARENT_SCOPE)
endfunction()

file(READ "${TEMPLATE}" page)
inline_into(page "/*INLINE leaflet.css*/" "${LEAFLET_CSS}" style)
inline_into(page "/*INLINE viewer.css*/" "${VIEWER_CSS}" style)
inline_into(page "/*INLINE leaflet.js*/" "${LEAFLET_JS}" script)
inline_into(page "/*INLINE viewer.js*/" "${VIEWER_JS}" script)
file(WRITE "${OUT}" "${page}")
