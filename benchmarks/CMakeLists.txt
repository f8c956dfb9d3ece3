# bench_step: body-steps per second of Simulation::step on the study's scenes
# (benchmarks/README.md). Settled beds are cached under build/bench-cache.
add_executable(bench_step bench_step.cpp)
target_link_libraries(bench_step PRIVATE grainflow::grainflow grainflow_cli nlohmann_json::nlohmann_json grainflow_project_options)

# bench_observers: the cost of observe::CoarseGrain per frame and per simulated
# time unit against the step's (docs/performance.md, "Coarse-graining").
add_executable(bench_observers bench_observers.cpp)
target_link_libraries(bench_observers PRIVATE grainflow::grainflow grainflow_cli grainflow_project_options)

# work_precision: error against run time over a sweep of time steps (issue 17;
# benchmarks/README.md). CSV under runs/work_precision by default.
add_executable(work_precision work_precision.cpp)
target_link_libraries(work_precision PRIVATE grainflow::grainflow grainflow_cli nlohmann_json::nlohmann_json grainflow_project_options)

# momentum_balance: the steady momentum balance of the coarse-grained fields of
# a lateral discharge (docs/accuracy.md, "Momentum balance of the coarse-grained fields").
add_executable(momentum_balance momentum_balance.cpp)
target_link_libraries(momentum_balance PRIVATE grainflow::grainflow grainflow_cli grainflow_project_options)

# guard_cost: the run's guard (overlap and energy checks at rebuilds) on and off
add_executable(guard_cost guard_cost.cpp)
target_link_libraries(guard_cost PRIVATE grainflow::grainflow grainflow_cli grainflow_project_options)
# bench_skip: disc path against Mixture path, friction on against off (contact::Hertz),
# observers none / FlowRate / CoarseGrain + RegionStats, and peak memory per body
# (docs/performance.md, "Skip what a scene does not need").
add_executable(bench_skip bench_skip.cpp)
target_link_libraries(bench_skip PRIVATE grainflow::grainflow grainflow_cli grainflow_project_options)

# barrier_cost: a fork-join, OpenMP's barrier and the step's spin barrier on 2
# threads (docs/performance.md, "Threads")
add_executable(barrier_cost barrier_cost.cpp)
target_link_libraries(barrier_cost PRIVATE grainflow::grainflow grainflow_cli grainflow_project_options)

# sampling_interval: the autocorrelation of the coarse-grained fields' frames and
# the statistical error of their averages against the interval between frames
# (docs/accuracy.md, "How often to sample the fields").
add_executable(sampling_interval sampling_interval.cpp)
target_link_libraries(sampling_interval PRIVATE grainflow::grainflow grainflow_cli grainflow_project_options)

# lammps_export: a scene's settled bed (grainflow's bed cache) or its fill as
# LAMMPS input, for benchmarks/lammps/study_q.sh (benchmarks/README.md)
add_executable(lammps_export lammps_export.cpp)
target_link_libraries(lammps_export PRIVATE grainflow::grainflow grainflow_cli nlohmann_json::nlohmann_json grainflow_project_options)

# stage_unstage: the pair kernel's staging and unstaging written with Highway
# and xsimd beside the library's own, checked bit for bit and timed (issue 33's
# prototype; docs/architecture.md, "SIMD: one source per kernel"). Not built by
# default: -DGRAINFLOW_BUILD_SIMD_PROTOTYPES=ON, with libhwy-dev and libxsimd-dev.
if(GRAINFLOW_BUILD_SIMD_PROTOTYPES)
    find_package(hwy CONFIG REQUIRED)
    # xsimd's headers alone (Debian's xsimd target also links xtl, which is not installed)
    find_path(GRAINFLOW_XSIMD_INCLUDE xsimd/xsimd.hpp REQUIRED)
    add_executable(stage_unstage simd_libraries/stage_unstage.cpp)
    target_include_directories(stage_unstage SYSTEM PRIVATE ${GRAINFLOW_XSIMD_INCLUDE})
    target_link_libraries(stage_unstage PRIVATE grainflow::grainflow hwy::hwy grainflow_project_options)
    # static dispatch: the target the compile flags give (Highway 1.0.3's
    # dynamic targets stop at a configuration error on Zen 5)
    target_compile_definitions(stage_unstage PRIVATE HWY_COMPILE_ONLY_STATIC=1)
    if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
        # Highway's AVX2 target also needs AES and CLMUL (every AVX2 CPU has them)
        target_compile_options(stage_unstage PRIVATE -maes -mpclmul)
    endif()
endif()
