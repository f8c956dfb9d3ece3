# bench_step: body-steps per second of Simulation::step on the study's scenes
# (benchmarks/README.md). Settled beds are cached under build/bench-cache.
add_executable(bench_step bench_step.cpp)
target_link_libraries(bench_step PRIVATE grainflow::grainflow nlohmann_json::nlohmann_json grainflow_project_options)
