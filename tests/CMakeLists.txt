find_package(Boost 1.74 REQUIRED COMPONENTS unit_test_framework)

# One executable per area; each registers with CTest under its own name.
function(grainflow_test name)
    foreach(src IN LISTS ARGN)
        if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
            message(FATAL_ERROR "test source ${src} of test ${name} is missing")
        endif()
    endforeach()
    add_executable(test_${name} ${ARGN})
    target_link_libraries(test_${name} PRIVATE grainflow::grainflow grainflow_project_options
                          Boost::unit_test_framework)
    target_compile_definitions(test_${name} PRIVATE BOOST_TEST_DYN_LINK)
    target_include_directories(test_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    add_test(NAME ${name} COMMAND test_${name} --log_level=test_suite --report_level=short)
endfunction()

grainflow_test(contact contact/hertz_history.cpp contact/contact_records.cpp contact/time_step_convergence.cpp
               contact/hertz_frictionless.cpp)
grainflow_test(neighbor neighbor/verlet_list.cpp)
grainflow_test(shape shape/shapes.cpp shape/dumbbell_dynamics.cpp shape/polydisperse.cpp)
grainflow_test(settle settle/settle_box.cpp)
grainflow_test(silo silo/silos.cpp silo/reinsertion.cpp silo/hopper.cpp)
grainflow_test(flow_rate observe/flow_rate.cpp observe/flow_drift.cpp)
grainflow_test(coarse_grain observe/coarse_grain.cpp)
grainflow_test(fill fill/fill.cpp)
grainflow_test(regions observe/region_stats.cpp observe/order_parameter.cpp)
grainflow_test(checkpoint io/checkpoint.cpp)
grainflow_test(input_checks input/input_checks.cpp)
grainflow_test(smoke smoke.cpp)
# a user's test of a user's shape (examples/trimer_shape.hpp), its own module
grainflow_test(user_shape shape/user_shape.cpp)

# A shape policy that lacks a member fails to compile, with a message naming it.
add_test(NAME shape_compile_fail
         COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DINCLUDE=${PROJECT_SOURCE_DIR}/include
                 -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/compile/bad_shape.cpp -DOUT=${CMAKE_CURRENT_BINARY_DIR}/compile
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/compile/compile_fail.cmake)

# The examples' command lines: bad arguments are clear errors before any work,
# --help works. Runs the built example programs (a CMake script, not Boost.Test).
if(GRAINFLOW_BUILD_EXAMPLES)
    add_test(NAME examples_cli
             COMMAND ${CMAKE_COMMAND} -DSETTLE_BOX=$<TARGET_FILE:settle_box>
                     -DLATERAL_ORIFICE=$<TARGET_FILE:lateral_orifice> -DTWO_ORIFICES=$<TARGET_FILE:two_orifices>
                     -DHOPPER=$<TARGET_FILE:hopper>
                     -DFIT_EVENTS=$<TARGET_FILE:fit_events> -DTRIMER=$<TARGET_FILE:trimer>
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/examples_cli.cmake)
endif()

# The two tests that run long scenes (a 2000-disc pour, silo discharges) take
# 1.5 min in Release and far longer under the sanitizers: labelled `slow`, so
# that the debug test preset can leave them out (CMakePresets.json).
set_tests_properties(settle silo PROPERTIES LABELS slow)
