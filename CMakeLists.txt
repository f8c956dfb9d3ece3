cmake_minimum_required(VERSION 3.25)
project(grainflow VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only policy-based 2D DEM for granular silo discharge")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
option(GRAINFLOW_OPENMP "Run the library's loops on OpenMP threads (grainflow/parallel.hpp)" ON)
if(GRAINFLOW_OPENMP)
    find_package(OpenMP REQUIRED COMPONENTS CXX)
endif()

# ---- the library: headers only ------------------------------------------------
add_library(grainflow INTERFACE)
add_library(grainflow::grainflow ALIAS grainflow)
target_include_directories(grainflow INTERFACE
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(grainflow INTERFACE cxx_std_20)
# The contact loops take square roots, which GCC and Clang vectorise only
# without errno: the package asks for -fno-math-errno in its users' code too
# (tests/compile/vectorised.cmake checks the loops with it; docs/architecture.md,
# "SIMD: one source per kernel")
target_compile_options(grainflow INTERFACE $<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-fno-math-errno>)
target_link_libraries(grainflow INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json)
if(GRAINFLOW_OPENMP)
    target_link_libraries(grainflow INTERFACE OpenMP::OpenMP_CXX)
endif()

install(TARGETS grainflow EXPORT grainflowTargets)
install(DIRECTORY include/grainflow DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT grainflowTargets NAMESPACE grainflow:: FILE grainflowTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/grainflow)
configure_package_config_file(cmake/grainflowConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/grainflowConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/grainflow)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/grainflowConfigVersion.cmake
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/grainflowConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/grainflowConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/grainflow)

# ---- the project's own targets (not built when used via add_subdirectory) -----
if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
    set(grainflow_top_level ON)
else()
    set(grainflow_top_level OFF)
endif()
option(GRAINFLOW_BUILD_TESTS "Build the tests" ${grainflow_top_level})
option(GRAINFLOW_BUILD_EXAMPLES "Build the examples" ${grainflow_top_level})
option(GRAINFLOW_BUILD_BENCHMARKS "Build the benchmarks" ${grainflow_top_level})
option(GRAINFLOW_BUILD_APPS "Build the grainflow program (apps/; needs CLI11)" ${grainflow_top_level})
option(GRAINFLOW_NATIVE "Compile the project's own programs for this CPU (-march=native)" ON)
option(GRAINFLOW_SANITIZE "AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(GRAINFLOW_BUILD_SIMD_PROTOTYPES "Build benchmarks/simd_libraries (needs libhwy-dev and libxsimd-dev)" OFF)

# Flags of the project's own targets only: warnings as errors; no errno from
# sqrt so that the pair kernel vectorises; no FMA contraction so that two code
# paths of one build give the same bits (Disc vs Mixture, 1 vs 2 threads).
add_library(grainflow_project_options INTERFACE)
target_compile_options(grainflow_project_options INTERFACE
    -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror
    -fno-math-errno -ffp-contract=off)
if(GRAINFLOW_NATIVE)
    # 512-bit vectors where the CPU has them (GCC prefers 256 by default): the
    # vectorised step loops run 12 to 18 % faster on the test machines
    # (docs/performance.md); elementwise, so the results are the same bits
    target_compile_options(grainflow_project_options INTERFACE -march=native -mprefer-vector-width=512)
endif()
if(GRAINFLOW_SANITIZE)
    target_compile_options(grainflow_project_options INTERFACE
        -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
        # GCC 12 at -O1 under the sanitizers reports an uninitialised variable
        # inside its own AVX-512 intrinsics (avx512fintrin.h's
        # _mm256_undefined_pd, inlined into Eigen's reductions in apps/fits.hpp):
        # a false positive of the instrumented build; the release build keeps
        # the warning
        -Wno-maybe-uninitialized)
    target_link_options(grainflow_project_options INTERFACE -fsanitize=address,undefined)
endif()

# The command line of the examples and the benchmarks (cli/grainflow_cli/args.hpp),
# read by CLI11 as the grainflow program's is
if(GRAINFLOW_BUILD_TESTS OR GRAINFLOW_BUILD_EXAMPLES OR GRAINFLOW_BUILD_BENCHMARKS OR GRAINFLOW_BUILD_APPS)
    find_package(CLI11 CONFIG REQUIRED)
    add_library(grainflow_cli INTERFACE)
    target_include_directories(grainflow_cli INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/cli)
    target_link_libraries(grainflow_cli INTERFACE grainflow::grainflow CLI11::CLI11)
endif()

if(GRAINFLOW_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()
if(GRAINFLOW_BUILD_EXAMPLES)
    add_subdirectory(examples)
endif()
if(GRAINFLOW_BUILD_BENCHMARKS)
    add_subdirectory(benchmarks)
endif()
if(GRAINFLOW_BUILD_APPS)
    add_subdirectory(apps)
endif()

# The targets of the sanitized CI run's tests (CMakePresets.json: build preset
# "sanitize", test preset "debug"), as one target: make builds a build preset's
# list of targets one after another, each alone, where one target's
# dependencies are built two at a time.
if(GRAINFLOW_BUILD_TESTS AND GRAINFLOW_BUILD_EXAMPLES AND GRAINFLOW_BUILD_APPS)
    add_custom_target(sanitize_tests)
    add_dependencies(sanitize_tests
        test_contact test_neighbor test_sim_parts test_shape test_flow_rate test_coarse_grain test_cg_parts
        test_fill test_regions test_checkpoint test_dump test_input_checks test_fits test_bench_common
        test_pipeline test_smoke test_scene test_user_shape test_user_law test_threads test_stability
        settle_box lateral_orifice two_orifices hopper fit_events trimer grainflow_app)
endif()
