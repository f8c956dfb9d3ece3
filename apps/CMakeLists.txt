# The grainflow program (apps/grainflow.cpp): scenes, run folders, resume.

# the library's version and the commit it was built from ("unknown" outside git)
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE grainflow_git_hash OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE grainflow_git_rc ERROR_QUIET)
if(NOT grainflow_git_rc EQUAL 0 OR grainflow_git_hash STREQUAL "")
    set(grainflow_git_hash "unknown")
endif()

add_executable(grainflow_app grainflow.cpp run_lateral.cpp run_base_orifices.cpp run_hopper.cpp)
set_target_properties(grainflow_app PROPERTIES OUTPUT_NAME grainflow)
target_link_libraries(grainflow_app PRIVATE grainflow::grainflow grainflow_project_options grainflow_cli)
target_compile_definitions(grainflow_app PRIVATE GRAINFLOW_VERSION="${PROJECT_VERSION}"
                           GRAINFLOW_GIT_HASH="${grainflow_git_hash}")
