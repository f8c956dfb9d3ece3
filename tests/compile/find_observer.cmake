# observe::find_observer<T>(sim) (observe/observer.hpp) compiles where the
# simulation has one observer of type T, and fails with its own message where
# it has none or more than one.
# Bug it catches: a lookup that returns the wrong observer, or fails with the
# compiler's generic message (std::get's) instead of saying what is wrong.
#   cmake -DCXX=<compiler> -DINCLUDE=<include dir> -DEIGEN=<Eigen's include dir> -DSRC=find_observer.cpp -P find_observer.cmake
set(cases
    "1|the simulation has no observer of type T"
    "2|the simulation has more than one observer of type T")
set(flags -std=c++20 -fsyntax-only -I${INCLUDE})
foreach(d IN LISTS EIGEN)
    list(APPEND flags -I${d})
endforeach()
execute_process(COMMAND ${CXX} ${flags} -DCASE=0 ${SRC} RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
    message(FATAL_ERROR "CASE 0 (each observer type once) does not compile:\n${err}")
endif()
foreach(c IN LISTS cases)
    string(REPLACE "|" ";" parts "${c}")
    list(GET parts 0 n)
    list(GET parts 1 expect)
    execute_process(COMMAND ${CXX} ${flags} -DCASE=${n} ${SRC} RESULT_VARIABLE rc ERROR_VARIABLE err)
    if(rc EQUAL 0)
        message(FATAL_ERROR "CASE ${n}: compiled; expected '${expect}'")
    endif()
    string(FIND "${err}" "find_observer<T>(sim): ${expect}" at)
    if(at EQUAL -1)
        message(FATAL_ERROR "CASE ${n}: the compiler's message does not say 'find_observer<T>(sim): ${expect}':\n${err}")
    endif()
    message(STATUS "CASE ${n}: fails with '${expect}'")
endforeach()
