# One case of a compile-fail test: the source SRC compiled with -DCASE=<CASE>
# (-fsyntax-only). CASE 0 must compile (so that a failure of the other cases is
# theirs and not the harness's); CASE n > 0 must fail, and the compiler's
# message must hold the text that SRC's line
#   // CASE <n> fails with: <text>
# gives (a static_assert's sentence that names what is missing). One
# parameterised driver for every such test: tests/CMakeLists.txt registers a
# test per case with grainflow_compile_fail().
# Bug it catches: a requirement's static_assert dropped or reworded (a type
# that lacks the member compiles, or fails with the compiler's generic
# message), a constraint on Simulation's parameters that fires before the
# static_asserts, a complete type that no longer compiles.
#   cmake -DCXX=<compiler> -DINCLUDE=<include dir> [-DEXTRA_INCLUDE=<dirs>] -DSRC=<source> -DCASE=<n>
#         -P compile_fail.cmake
foreach(v CXX INCLUDE SRC CASE)
    if(NOT DEFINED ${v})
        message(FATAL_ERROR "compile_fail.cmake needs -D${v}=...")
    endif()
endforeach()
set(flags -std=c++20 -fsyntax-only -DCASE=${CASE} -I${INCLUDE})
foreach(d IN LISTS EXTRA_INCLUDE)
    list(APPEND flags -I${d})
endforeach()
get_filename_component(name ${SRC} NAME)
if(CASE EQUAL 0)
    execute_process(COMMAND ${CXX} ${flags} ${SRC} RESULT_VARIABLE rc ERROR_VARIABLE err)
    if(NOT rc EQUAL 0)
        message(FATAL_ERROR "${name} CASE 0 (complete) does not compile:\n${err}")
    endif()
    message(STATUS "${name} CASE 0 compiles")
    return()
endif()
file(STRINGS ${SRC} marks REGEX "^// CASE ${CASE} fails with: ")
list(LENGTH marks n_marks)
if(NOT n_marks EQUAL 1)
    message(FATAL_ERROR "${name} has ${n_marks} lines '// CASE ${CASE} fails with: ...' (one expected)")
endif()
string(REGEX REPLACE "^// CASE ${CASE} fails with: " "" expect "${marks}")
execute_process(COMMAND ${CXX} ${flags} ${SRC} RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0)
    message(FATAL_ERROR "${name} CASE ${CASE} compiled; expected it to fail with '${expect}'")
endif()
string(FIND "${err}" "${expect}" at)
if(at EQUAL -1)
    message(FATAL_ERROR "${name} CASE ${CASE}: the compiler's message does not say '${expect}':\n${err}")
endif()
message(STATUS "${name} CASE ${CASE} fails with '${expect}'")
