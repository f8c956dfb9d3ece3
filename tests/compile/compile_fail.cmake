# A shape that lacks a member fails to compile with a message that names it
# (shape::check_shape's static_asserts), and a complete one compiles.
# Bug it catches: a check_shape requirement dropped or reworded (a shape that
# lacks the member compiles, or fails with the compiler's generic message), or
# a constraint on Simulation's parameters that fires before the static_asserts.
#   cmake -DCXX=<compiler> -DINCLUDE=<include dir> -DSRC=bad_shape.cpp -DOUT=<dir> -P compile_fail.cmake
set(cases
    "1|needs `static constexpr std::string_view name`"
    "2|needs `static constexpr bool one_circle_per_body`"
    "3|needs `bool accepts(BodyKind) const`"
    "4|needs `BodyGeometry geometry(BodyKind) const`")
file(MAKE_DIRECTORY ${OUT})
execute_process(COMMAND ${CXX} -std=c++20 -fsyntax-only -DCASE=0 -I${INCLUDE} ${SRC}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
    message(FATAL_ERROR "the complete shape (CASE 0) does not compile:\n${err}")
endif()
foreach(c IN LISTS cases)
    string(REPLACE "|" ";" parts "${c}")
    list(GET parts 0 n)
    list(GET parts 1 expect)
    execute_process(COMMAND ${CXX} -std=c++20 -fsyntax-only -DCASE=${n} -I${INCLUDE} ${SRC}
                    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    if(rc EQUAL 0)
        message(FATAL_ERROR "CASE ${n}: a shape without what '${expect}' asks for compiled")
    endif()
    string(FIND "${err}" "shape policy: ${expect}" at)
    if(at EQUAL -1)
        message(FATAL_ERROR "CASE ${n}: the compiler's message does not say 'shape policy: ${expect}':\n${err}")
    endif()
    message(STATUS "CASE ${n}: fails with 'shape policy: ${expect}'")
endforeach()
