find_package(Boost 1.74 REQUIRED COMPONENTS unit_test_framework)

# One executable per area; each registers with CTest under its own name.
function(grainflow_test name)
    add_executable(test_${name} ${ARGN})
    target_link_libraries(test_${name} PRIVATE grainflow::grainflow grainflow_project_options
                          Boost::unit_test_framework)
    target_compile_definitions(test_${name} PRIVATE BOOST_TEST_DYN_LINK)
    target_include_directories(test_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    add_test(NAME ${name} COMMAND test_${name} --log_level=test_suite --report_level=short)
endfunction()

grainflow_test(contact contact/hertz_history.cpp)
