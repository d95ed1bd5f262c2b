# Fails unless every external code symbol the objects define matches ALLOWED (a regex
# of demangled names). Data a sanitizer adds (UBSan's type descriptors of function
# pointer types, weak objects) is not code and cannot run, so it is not held to it.
# Run by ctest: cmake -DOBJECTS=a.o;b.o -DALLOWED=regex -P this file.
find_program(NM nm REQUIRED)
set(found 0)
foreach(object IN LISTS OBJECTS)
  execute_process(COMMAND ${NM} -C --defined-only --extern-only ${object}
    OUTPUT_VARIABLE listing RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "nm failed on ${object}")
  endif()
  string(REPLACE "\n" ";" lines "${listing}")
  foreach(line IN LISTS lines)
    # "ADDRESS TYPE NAME": T text, W weak (text), i indirect function; the rest is data.
    if(NOT line MATCHES "^[0-9a-fA-F]* ([A-Za-z]) (.*)$")
      continue()
    endif()
    set(type "${CMAKE_MATCH_1}")
    set(name "${CMAKE_MATCH_2}")
    if(NOT type MATCHES "^[TWi]$")
      continue()
    endif()
    math(EXPR found "${found} + 1")
    if(NOT name MATCHES "${ALLOWED}")
      message(FATAL_ERROR "${object} exports code other than its entry point: ${line}")
    endif()
  endforeach()
endforeach()
if(found EQUAL 0)
  message(FATAL_ERROR "no code symbol found in ${OBJECTS}")
endif()
message(STATUS "${found} exported code symbols, all entry points")
