# Writes OUTPUT, the tessera(1) man page, from the built binary's own --help: the
# top-level help, then each command's (and each bench's), so that the page cannot
# drift from the options main() parses. Run at build time with TESSERA=<binary>.
function(tessera_help out_var)
  execute_process(COMMAND ${TESSERA} ${ARGN} --help OUTPUT_VARIABLE text RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "tessera ${ARGN} --help failed (${rc}): ${err}")
  endif()
  # The usage line names the binary as it was run; the page names the command.
  string(REPLACE "${TESSERA}" "tessera" text "${text}")
  set(${out_var} "${text}" PARENT_SCOPE)
endfunction()

# Lines of a "Subcommands:" section: two spaces, a name, then its description.
function(tessera_subcommands help out_var)
  string(REGEX MATCH "Subcommands:\n.*" section "${help}")
  string(REGEX MATCHALL "\n  [a-z][a-z0-9-]*" names "${section}")
  set(list "")
  foreach(n IN LISTS names)
    string(STRIP "${n}" n)
    list(APPEND list "${n}")
  endforeach()
  set(${out_var} "${list}" PARENT_SCOPE)
endfunction()

# Preformatted roff: backslashes escaped, hyphens as minus signs (so that options
# copied from the page work), a leading dot or quote neutralised.
function(tessera_roff_block text out_var)
  string(REPLACE "\\" "\\e" text "${text}")
  string(REPLACE "-" "\\-" text "${text}")
  string(REGEX REPLACE "(^|\n)([.'])" "\\1\\\\&\\2" text "${text}")
  set(${out_var} ".nf\n${text}\n.fi\n" PARENT_SCOPE)
endfunction()

tessera_help(top)
tessera_roff_block("${top}" top_roff)
string(CONCAT page
  ".\\\" Generated from tessera --help by app/WriteManPage.cmake.\n"
  ".TH TESSERA 1 \"\" \"tessera ${VERSION}\" \"User Commands\"\n"
  ".SH NAME\ntessera \\- occupancy grids from many range sensors over DDS\n"
  ".SH SYNOPSIS\n.B tessera\n.I command\n[\\fIoptions\\fR]\n"
  ".SH DESCRIPTION\nOne process per role: a sensor (\\fBlaser\\fR, \\fBdepth\\fR), "
  "\\fBfusion\\fR and the \\fBgateway\\fR, over Fast DDS; \\fBdemo\\fR runs them all on one host. "
  "Fast DDS profiles, DDS Security templates and service examples are installed in \\fIshare/tessera\\fR under the installation prefix (\\fI/usr/share/tessera\\fR from the Debian package); "
  "the services are \\fBtessera\\-fusion\\fR, \\fBtessera\\-gateway\\fR, "
  "\\fBtessera\\-laser@\\fR\\fIID\\fR and \\fBtessera\\-depth@\\fR\\fIID\\fR.\n"
  "${top_roff}")
tessera_subcommands("${top}" commands)
foreach(cmd IN LISTS commands)
  tessera_help(help ${cmd})
  tessera_roff_block("${help}" roff)
  string(APPEND page ".SH \"tessera ${cmd}\"\n${roff}")
  tessera_subcommands("${help}" subs)
  foreach(sub IN LISTS subs)
    tessera_help(help ${cmd} ${sub})
    tessera_roff_block("${help}" roff)
    string(APPEND page ".SS \"tessera ${cmd} ${sub}\"\n${roff}")
  endforeach()
endforeach()
string(APPEND page ".SH SEE ALSO\nREADME.md, deploy.md and SECURITY.md in \\fIshare/doc/tessera\\fR under the installation prefix.\n")
file(WRITE ${OUTPUT} "${page}")
