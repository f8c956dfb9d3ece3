# The contact loops vectorise for each SIMD target with a user's flags:
# tests/compile/vector_loops.cpp compiled with -O3 -fno-math-errno and one
# -march (the flags a user of find_package(grainflow) has: the package adds
# -fno-math-errno; CMakeLists.txt), GCC's -fopt-info-vec-optimized naming
# each loop that carries the comment "// vectorised loop: <name>" on the line
# above it in include/grainflow/detail/ (circle_rows.hpp: staged_block;
# step_kernels.hpp: wall_kernel).
# Bug it catches: a `?:` whose branch holds a division or a root (GCC sinks
# the operation into the branch and will not if-convert it without masked
# operations or -fno-trapping-math: the AVX2 and NEON builds run the law loop
# scalar, 2 to 3 times slower), a branch in closest_point, an errno-setting
# call in the loop.
#   cmake -DCXX=<g++> -DINCLUDE=<include dir> -DSRC=<vector_loops.cpp> -DMARCH=<-march=...> -P vectorised.cmake
foreach(v CXX INCLUDE SRC MARCH)
    if(NOT DEFINED ${v})
        message(FATAL_ERROR "vectorised.cmake needs -D${v}=...")
    endif()
endforeach()
separate_arguments(march UNIX_COMMAND "${MARCH}")
execute_process(COMMAND ${CXX} -std=c++20 -O3 -fno-math-errno ${march} -I${INCLUDE} -fopt-info-vec-optimized
                        -c ${SRC} -o /dev/null
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
    message(FATAL_ERROR "vector_loops.cpp does not compile with ${MARCH}:\n${err}")
endif()
set(report "${out}${err}")
set(found 0)
foreach(header circle_rows.hpp step_kernels.hpp)
    # the marks' line numbers (grep -n: file(STRINGS) drops empty lines)
    execute_process(COMMAND grep -n "// vectorised loop: " ${INCLUDE}/grainflow/detail/${header}
                    OUTPUT_VARIABLE marks OUTPUT_STRIP_TRAILING_WHITESPACE)
    string(REPLACE "\n" ";" marks "${marks}")
    foreach(mark IN LISTS marks)
        if(NOT mark MATCHES "^([0-9]+):.*// vectorised loop: ([a-z_]+)")
            continue()
        endif()
        set(name ${CMAKE_MATCH_2})
        math(EXPR loop "${CMAKE_MATCH_1} + 1")
        math(EXPR found "${found} + 1")
        if(NOT report MATCHES "${header}:${loop}:[0-9]+: optimized: loop vectorized")
            message(FATAL_ERROR "${MARCH}: the loop of ${name} (${header}:${loop}) is not vectorised. "
                                "-fopt-info-vec-missed says why; GCC's report:\n${report}")
        endif()
        message(STATUS "${MARCH}: ${name} (${header}:${loop}) vectorised")
    endforeach()
endforeach()
if(NOT found EQUAL 2)
    message(FATAL_ERROR "expected 2 marked loops (staged_block, wall_kernel), found ${found}")
endif()
