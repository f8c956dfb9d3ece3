# bench_step: body-steps per second of Simulation::step on the study's scenes
# (benchmarks/README.md). Settled beds are cached under build/bench-cache.
add_executable(bench_step bench_step.cpp)
target_link_libraries(bench_step PRIVATE grainflow::grainflow nlohmann_json::nlohmann_json grainflow_project_options)

# bench_observers: the cost of observe::CoarseGrain per frame and per simulated
# time unit against the step's (docs/performance.md, "Coarse-graining").
add_executable(bench_observers bench_observers.cpp)
target_link_libraries(bench_observers PRIVATE grainflow::grainflow grainflow_project_options)

# work_precision: error against run time over a sweep of time steps (issue 17;
# benchmarks/README.md). CSV under runs/work_precision by default.
add_executable(work_precision work_precision.cpp)
target_link_libraries(work_precision PRIVATE grainflow::grainflow nlohmann_json::nlohmann_json grainflow_project_options)
