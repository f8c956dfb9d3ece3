# Boost.Test as its compiled library, or in its header-only form where that
# library is not at hand (the aarch64 cross build: CMakePresets.json)
option(GRAINFLOW_BOOST_TEST_HEADER_ONLY "Boost.Test in its header-only form (no library to link)" OFF)
if(GRAINFLOW_BOOST_TEST_HEADER_ONLY)
    # its implementation and main() compiled once, linked into every module
    find_path(GRAINFLOW_BOOST_INCLUDE boost/test/included/unit_test.hpp REQUIRED)
    add_library(grainflow_boost_test STATIC boost_test_included.cpp)
    target_include_directories(grainflow_boost_test SYSTEM PUBLIC ${GRAINFLOW_BOOST_INCLUDE})
    target_compile_features(grainflow_boost_test PUBLIC cxx_std_20)
else()
    find_package(Boost 1.74 REQUIRED COMPONENTS unit_test_framework)
endif()

# One executable per area; each registers with CTest under its own name.
function(grainflow_test name)
    foreach(src IN LISTS ARGN)
        if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
            message(FATAL_ERROR "test source ${src} of test ${name} is missing")
        endif()
    endforeach()
    if(GRAINFLOW_BOOST_TEST_HEADER_ONLY)
        add_executable(test_${name} ${ARGN})
        target_link_libraries(test_${name} PRIVATE grainflow::grainflow grainflow_project_options grainflow_boost_test)
    else()
        add_executable(test_${name} ${ARGN})
        target_link_libraries(test_${name} PRIVATE grainflow::grainflow grainflow_project_options
                              Boost::unit_test_framework)
        target_compile_definitions(test_${name} PRIVATE BOOST_TEST_DYN_LINK)
    endif()
    target_include_directories(test_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    add_test(NAME ${name} COMMAND test_${name} --log_level=test_suite --report_level=short)
    # CTest runs two tests at a time on the 2-core machines: one thread each,
    # or four threads would share two cores and wait on each other at every
    # parallel loop (tests/parallel sets its own threads and runs alone)
    set_tests_properties(${name} PROPERTIES ENVIRONMENT OMP_NUM_THREADS=1)
endfunction()

grainflow_test(contact contact/hertz_history.cpp contact/contact_records.cpp contact/time_step_convergence.cpp
               contact/hertz_frictionless.cpp contact/pair_kernel_rows.cpp contact/simd_primitives.cpp
               contact/limit_damping.cpp contact/hooke_tangential.cpp)
# the row pair kernel's checks and detail/simd.hpp's primitives on the other
# backends this build can run (detail/simd.hpp): AVX2 (GRAINFLOW_NO_AVX512;
# on an AVX-512 build, the code an AVX2 CPU runs) and the plain loops
# (GRAINFLOW_NO_SIMD, the code of a CPU with none of AVX-512, AVX2, NEON)
grainflow_test(pair_rows_avx2 contact/pair_kernel_rows.cpp contact/simd_primitives.cpp)
target_compile_definitions(test_pair_rows_avx2 PRIVATE GRAINFLOW_NO_AVX512 GRAINFLOW_PAIR_ROWS_MODULE)
grainflow_test(pair_rows_scalar contact/pair_kernel_rows.cpp contact/simd_primitives.cpp)
target_compile_definitions(test_pair_rows_scalar PRIVATE GRAINFLOW_NO_SIMD GRAINFLOW_PAIR_ROWS_MODULE)
grainflow_test(neighbor neighbor/verlet_list.cpp)
# Simulation's parts alone (include/grainflow/simulation/*.hpp): the contact geometry and
# the diagnostics, the clock, the body store, the neighbour manager, the thread plan, the scene checks
grainflow_test(sim_parts simulation/parts.cpp)
grainflow_test(shape shape/shapes.cpp shape/dumbbell_dynamics.cpp shape/polydisperse.cpp)
grainflow_test(settle settle/settle_box.cpp)
grainflow_test(silo silo/silos.cpp silo/reinsertion.cpp silo/hopper.cpp)
grainflow_test(flow_rate observe/flow_rate.cpp observe/flow_drift.cpp observe/flow_magnitude.cpp)
# observe/cg_derived_fields.cpp: the fields with no numeric check before
# (kinetic_stress_yy, speed, shear_stress, mu, the per-frame means) against
# values worked out in the test (issue 30)
grainflow_test(coarse_grain observe/coarse_grain.cpp observe/cg_derived_fields.cpp)
# the same checks on CoarseGrain's scalar loops (GRAINFLOW_NO_SIMD: the
# vector kernels' reference, and the code of a CPU without SIMD) and on the
# AVX2 backend of its vector kernels (GRAINFLOW_NO_AVX512; on an AVX-512
# build, the code an AVX2 CPU runs)
grainflow_test(coarse_grain_scalar observe/coarse_grain.cpp observe/cg_derived_fields.cpp)
target_compile_definitions(test_coarse_grain_scalar PRIVATE GRAINFLOW_NO_SIMD)
grainflow_test(coarse_grain_avx2 observe/coarse_grain.cpp observe/cg_derived_fields.cpp)
target_compile_definitions(test_coarse_grain_avx2 PRIVATE GRAINFLOW_NO_AVX512)
# CoarseGrain's parts alone (observe/cg_*.hpp): the grid, and the leg integrals
# against the kernel's line integral (cg_kernel.hpp); again on the scalar
# loops and on the AVX2 backend
grainflow_test(cg_parts observe/cg_grid.cpp observe/cg_leg_integrals.cpp)
grainflow_test(cg_parts_scalar observe/cg_grid.cpp observe/cg_leg_integrals.cpp)
target_compile_definitions(test_cg_parts_scalar PRIVATE GRAINFLOW_NO_SIMD)
grainflow_test(cg_parts_avx2 observe/cg_grid.cpp observe/cg_leg_integrals.cpp)
target_compile_definitions(test_cg_parts_avx2 PRIVATE GRAINFLOW_NO_AVX512)
grainflow_test(fill fill/fill.cpp)
grainflow_test(regions observe/region_stats.cpp observe/order_parameter.cpp)
grainflow_test(checkpoint io/checkpoint.cpp)
grainflow_test(dump io/dump.cpp)
grainflow_test(input_checks input/input_checks.cpp)
# grainflow collect's fits (apps/fits.hpp) against exact answers
grainflow_test(fits app/fits.cpp)
target_include_directories(test_fits PRIVATE ${PROJECT_SOURCE_DIR}/apps)
# the benchmarks' shared helpers: their command-line reader and the cache names of the beds
grainflow_test(bench_common bench/common.cpp)
target_include_directories(test_bench_common PRIVATE ${PROJECT_SOURCE_DIR}/benchmarks)
target_link_libraries(test_bench_common PRIVATE grainflow_cli)
# the run's sequence (grainflow/pipeline.hpp): settle, the bed cache, the discharge's chunks
grainflow_test(pipeline pipeline/pipeline.cpp)
grainflow_test(smoke smoke.cpp)
grainflow_test(scene scene/scene.cpp)
target_compile_definitions(test_scene PRIVATE GRAINFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# a user's test of a user's shape (examples/trimer_shape.hpp), its own module
grainflow_test(user_shape shape/user_shape.cpp)
# a user's test of a user's contact law (examples/linear_dashpot_law.hpp), its own module
grainflow_test(user_law user_law/linear_dashpot.cpp)
# 1, 2 and 4 threads must give the same bits; alone, so that its threads have the cores
grainflow_test(threads parallel/threads.cpp)
set_tests_properties(threads PROPERTIES RUN_SERIAL TRUE)
# the run's guard driven into each failure, the energy of a closed undamped box,
# the clog detector (tests/stability/, docs/accuracy.md "Stability")
grainflow_test(stability stability/guards.cpp stability/energy.cpp stability/clog.cpp)

# Compile-fail tests (tests/compile/compile_fail.cmake): a test a case of
# `source`, <name>_0 the complete case that must compile, <name>_<n> each case
# that must fail with the message of its `// CASE <n> fails with: ` line. The
# cases are read from the source at configure time (a new case re-runs CMake).
function(grainflow_compile_fail name source)
    cmake_parse_arguments(PARSE_ARGV 2 arg "" "" "EXTRA_INCLUDE")
    set(src ${CMAKE_CURRENT_SOURCE_DIR}/${source})
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${src})
    file(STRINGS ${src} marks REGEX "^// CASE [0-9]+ fails with: ")
    if(NOT marks)
        message(FATAL_ERROR "${source} has no line '// CASE <n> fails with: <message>'")
    endif()
    set(cases 0)
    foreach(m IN LISTS marks)
        string(REGEX REPLACE "^// CASE ([0-9]+) fails with: .*" "\\1" n "${m}")
        list(APPEND cases ${n})
    endforeach()
    foreach(n IN LISTS cases)
        add_test(NAME ${name}_${n}
                 COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DINCLUDE=${PROJECT_SOURCE_DIR}/include
                         "-DEXTRA_INCLUDE=${arg_EXTRA_INCLUDE}" -DSRC=${src} -DCASE=${n}
                         -P ${CMAKE_CURRENT_SOURCE_DIR}/compile/compile_fail.cmake)
        set_tests_properties(${name}_${n} PROPERTIES LABELS compile_fail)
    endforeach()
endfunction()
# A shape policy, a contact law or a boundary that lacks a member (or has it
# with the wrong signature) fails to compile, with the message of
# check_shape, check_contact_law or check_boundary that names it.
grainflow_compile_fail(shape_compile_fail compile/bad_shape.cpp)
grainflow_compile_fail(contact_law_compile_fail compile/bad_contact_law.cpp)
grainflow_compile_fail(boundary_compile_fail compile/bad_boundary.cpp)
# An observer reached by a type the simulation has none or two of fails to
# compile, with find_observer's message (observe/observer.hpp).
grainflow_compile_fail(find_observer_compile_fail compile/find_observer.cpp
                       EXTRA_INCLUDE "$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>")

# The contact loops vectorise with a user's flags (-O3 -fno-math-errno and a
# -march) on each SIMD target GCC can compile for here: AVX-512 (x86-64-v4),
# AVX2 (x86-64-v3) and, with Debian's cross compiler, NEON
# (tests/compile/vectorised.cmake). Compile only: they run on any host. GCC's
# report is what they read, so GCC only.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
    foreach(target IN ITEMS "avx512;-march=x86-64-v4" "avx2;-march=x86-64-v3")
        list(GET target 0 tag)
        list(GET target 1 march)
        add_test(NAME vectorised_${tag}
                 COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DINCLUDE=${PROJECT_SOURCE_DIR}/include
                         -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/compile/vector_loops.cpp -DMARCH=${march}
                         -P ${CMAKE_CURRENT_SOURCE_DIR}/compile/vectorised.cmake)
        set_tests_properties(vectorised_${tag} PROPERTIES LABELS compile)
    endforeach()
    find_program(GRAINFLOW_AARCH64_CXX aarch64-linux-gnu-g++)
    if(GRAINFLOW_AARCH64_CXX)
        add_test(NAME vectorised_neon
                 COMMAND ${CMAKE_COMMAND} -DCXX=${GRAINFLOW_AARCH64_CXX} -DINCLUDE=${PROJECT_SOURCE_DIR}/include
                         -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/compile/vector_loops.cpp -DMARCH=-march=armv8-a
                         -P ${CMAKE_CURRENT_SOURCE_DIR}/compile/vectorised.cmake)
        set_tests_properties(vectorised_neon PROPERTIES LABELS compile)
    endif()
endif()

# The examples' command lines: bad arguments are clear errors before any work,
# --help works. Runs the built example programs (a CMake script, not Boost.Test).
if(GRAINFLOW_BUILD_EXAMPLES)
    add_test(NAME examples_cli
             COMMAND ${CMAKE_COMMAND} -DSETTLE_BOX=$<TARGET_FILE:settle_box>
                     -DLATERAL_ORIFICE=$<TARGET_FILE:lateral_orifice> -DTWO_ORIFICES=$<TARGET_FILE:two_orifices>
                     -DHOPPER=$<TARGET_FILE:hopper>
                     -DFIT_EVENTS=$<TARGET_FILE:fit_events> -DTRIMER=$<TARGET_FILE:trimer>
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/examples_cli.cmake)
    set_tests_properties(examples_cli PROPERTIES ENVIRONMENT OMP_NUM_THREADS=1)
endif()

# The figures script (scripts/plot_run.py) on a tiny run folder that
# make_tiny_run writes: each PNG is checked for what it shows (pixel
# statistics, tests/scripts/check_figures.py), and a missing or empty run
# folder is a clear error. Needs Debian's python3-matplotlib, which serves
# Debian's /usr/bin/python3 (preferred over a python3 first on PATH); without
# it the test fails with a message saying to install it.
add_executable(make_tiny_run scripts/make_tiny_run.cpp)
target_link_libraries(make_tiny_run PRIVATE grainflow::grainflow grainflow_project_options)
find_program(GRAINFLOW_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(GRAINFLOW_PYTHON3 python3)
add_test(NAME plot_run
         COMMAND ${CMAKE_COMMAND} -DPYTHON=${GRAINFLOW_PYTHON3} -DFIXTURE=$<TARGET_FILE:make_tiny_run>
                 -DSCRIPT=${PROJECT_SOURCE_DIR}/scripts/plot_run.py
                 -DCHECK=${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_figures.py
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/plot_run
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/scripts/plot_run.cmake)
# scripts/claims.py's verdict rules on synthetic results whose verdicts are
# known (tests/scripts/check_claims.py): agree, disagree, inconclusive,
# "so far", widened errors, and --update's marked blocks
add_test(NAME claims
         COMMAND ${GRAINFLOW_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_claims.py
                 ${PROJECT_SOURCE_DIR}/scripts/claims.py ${CMAKE_CURRENT_BINARY_DIR}/claims)
# The statistics of Q (scripts/q_statistics.py) on a Poisson and a clockwork
# discharge stream whose block errors, Fano factors and autocorrelation time
# are known (tests/scripts/check_q_statistics.py); no plotting.
add_test(NAME q_statistics
         COMMAND ${GRAINFLOW_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_q_statistics.py ${GRAINFLOW_PYTHON3}
                 ${PROJECT_SOURCE_DIR}/scripts/q_statistics.py ${CMAKE_CURRENT_BINARY_DIR}/q_statistics)
# The fabric of a run against its flow rate (scripts/fabric.py) on a hand-made
# run folder whose area fractions, dumbbell order, reinserted fractions and Q
# are known (tests/scripts/check_fabric.py)
add_test(NAME fabric
         COMMAND ${GRAINFLOW_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_fabric.py
                 ${PROJECT_SOURCE_DIR}/scripts/fabric.py ${CMAKE_CURRENT_BINARY_DIR}/fabric)
# The collect step of benchmarks/lammps/study_q.sh (benchmarks/lammps/study_q.py)
# on clockwork discharge streams and hand-made beds whose Q, errors (seeds,
# blocks, paired), transient, per-kind rates and bed order are known
# (tests/scripts/check_study_q.py); no LAMMPS.
add_test(NAME study_q
         COMMAND ${GRAINFLOW_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_study_q.py ${GRAINFLOW_PYTHON3}
                 ${PROJECT_SOURCE_DIR}/benchmarks/lammps/study_q.py ${CMAKE_CURRENT_BINARY_DIR}/study_q)
# The study's figures (scripts/plot_study.py) on a results folder written by
# the test with known values, failed, missing, incomplete and foreign rows:
# each PNG checked by its pixels, every row that is not a result named, the
# script's Q/Q_0, y/W, fields and V_y row checked against the fixture's
# (tests/scripts/check_plot_study.py).
add_test(NAME plot_study
         COMMAND ${GRAINFLOW_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_plot_study.py ${GRAINFLOW_PYTHON3}
                 ${PROJECT_SOURCE_DIR}/scripts/plot_study.py ${CMAKE_CURRENT_BINARY_DIR}/plot_study)
# The grainflow program end to end (a C++ test that spawns it: exit statuses,
# outputs, SIGINT/SIGTERM and resume).
if(GRAINFLOW_BUILD_APPS)
    grainflow_test(app_run app/app_run.cpp)
    target_compile_definitions(test_app_run PRIVATE GRAINFLOW_APP="$<TARGET_FILE:grainflow_app>"
                               GRAINFLOW_TEST_SOURCE="${CMAKE_CURRENT_SOURCE_DIR}"
                               GRAINFLOW_TEST_BINARY="${CMAKE_CURRENT_BINARY_DIR}")
    add_dependencies(test_app_run grainflow_app)
    # the program's report of a fallback to one thread (apps/run.hpp), driven
    # in this process so that the library's test hook can make a thread late:
    # three runs of the 300-body scene, one of them on 2 threads
    grainflow_test(app_threads app/app_threads.cpp)
    target_include_directories(test_app_threads PRIVATE ${PROJECT_SOURCE_DIR}/apps)
    target_compile_definitions(test_app_threads PRIVATE GRAINFLOW_TEST_SOURCE="${CMAKE_CURRENT_SOURCE_DIR}"
                               GRAINFLOW_TEST_BINARY="${CMAKE_CURRENT_BINARY_DIR}")
    set_tests_properties(app_threads PROPERTIES LABELS slow RUN_SERIAL TRUE)
    # four runs of a 300-body scene: 11 s in Release, many minutes under the sanitizers
    set_tests_properties(app_run PROPERTIES LABELS slow)
    # grainflow sweep, the manifests under GNU parallel, grainflow collect and
    # its fits redone by other means, bad grids, collect's states, one bed
    # made by one of two processes (tests/sweep/check_sweep.py): 20 runs of
    # 400 to 500 bodies, two at a time
    add_test(NAME sweep_tools
             COMMAND ${GRAINFLOW_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/check_sweep.py $<TARGET_FILE:grainflow_app>
                     ${CMAKE_CURRENT_SOURCE_DIR}/sweep ${CMAKE_CURRENT_BINARY_DIR}/sweep_tools)
    set_tests_properties(sweep_tools PROPERTIES LABELS slow ENVIRONMENT OMP_NUM_THREADS=1 PROCESSORS 2)
    # the reduced sweep: the study's three main trends at a small scale (12
    # runs of 2500 and 3500 bodies, 30 time units each), label long
    # (`ctest --preset long`), under 20 minutes on 2 cores
    add_test(NAME reduced_sweep
             COMMAND ${GRAINFLOW_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/check_reduced.py $<TARGET_FILE:grainflow_app>
                     ${CMAKE_CURRENT_SOURCE_DIR}/sweep ${CMAKE_CURRENT_BINARY_DIR}/reduced_sweep)
    set_tests_properties(reduced_sweep PROPERTIES LABELS long ENVIRONMENT OMP_NUM_THREADS=1 PROCESSORS 2 TIMEOUT 1800)
    # the program's command lines against hostile scenes and folders: each
    # refused before any work (a CMake script, tests/cli/grainflow_cli.cmake)
    add_test(NAME grainflow_cli
             COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow_app> -DTINY=${CMAKE_CURRENT_SOURCE_DIR}/app/tiny.json
                     -DWORK=${CMAKE_CURRENT_BINARY_DIR}/grainflow_cli -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/grainflow_cli.cmake)
    set_tests_properties(grainflow_cli PROPERTIES ENVIRONMENT OMP_NUM_THREADS=1)
    # every key of docs/scenes.md's tables, read from them: a value outside each
    # condition of its range (and of the wrong type) exits 2 naming the key and
    # the value, from validate and run; the default is what validate fills in;
    # every key validate fills in is a row (tests/scene/keys_table.py): about 600
    # runs of the program that stop before any work
    add_test(NAME scene_keys
             COMMAND ${GRAINFLOW_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scene/keys_table.py $<TARGET_FILE:grainflow_app>
                     ${PROJECT_SOURCE_DIR}/docs/scenes.md ${CMAKE_CURRENT_SOURCE_DIR}/app/tiny.json
                     ${CMAKE_CURRENT_BINARY_DIR}/scene_keys)
    set_tests_properties(scene_keys PROPERTIES ENVIRONMENT OMP_NUM_THREADS=1)
    # each silo through the program (lateral, right and left wall; two base
    # orifices; a hopper; polydisperse discs): run, and run --stop-at then
    # resume, bit for bit against the uninterrupted run (tests/app/silos_run.py):
    # 17 runs of 300 bodies
    add_test(NAME app_silos
             COMMAND ${GRAINFLOW_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/app/silos_run.py $<TARGET_FILE:grainflow_app>
                     ${CMAKE_CURRENT_SOURCE_DIR}/app/tiny.json ${CMAKE_CURRENT_BINARY_DIR}/app_silos)
    set_tests_properties(app_silos PROPERTIES LABELS slow ENVIRONMENT OMP_NUM_THREADS=1)
    # the bed cache: each input changed alone settles a new bed, the rest reuse
    # it (and a fresh settle gives its bytes); damaged beds are never used but
    # settled again; two processes on one bed (tests/app/bed_cache.py): about
    # 70 settles of 120 bodies, at times two at once
    add_test(NAME bed_cache
             COMMAND ${GRAINFLOW_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/app/bed_cache.py $<TARGET_FILE:grainflow_app>
                     ${CMAKE_CURRENT_SOURCE_DIR}/app/tiny.json ${CMAKE_CURRENT_BINARY_DIR}/bed_cache)
    set_tests_properties(bed_cache PROPERTIES LABELS slow ENVIRONMENT OMP_NUM_THREADS=1 PROCESSORS 2)
endif()

# The two tests that run long scenes (a 2000-disc pour, silo discharges) take
# 1.5 min in Release and far longer under the sanitizers: labelled `slow`, so
# that the debug test preset can leave them out (CMakePresets.json). So is
# plot_run: 22 s in Release, but its fixture's 140000 steps take 1 min of CPU
# under the sanitizers (2.5 min wall on the shared 2-core VM), for a test
# whose subject is the Python script.
set_tests_properties(settle silo plot_run PROPERTIES LABELS slow)
# The tests of the Python scripts alone (no grainflow code runs in them):
# label `script`, left out of the sanitized run (CMakePresets.json's debug
# test preset), whose subject is the C++ code under ASan and UBSan.
set_tests_properties(claims q_statistics fabric study_q plot_study PROPERTIES LABELS script)

# Hard scenes with the guard on (high and zero friction, all dumbbells, a column
# 130 d deep, bodies dropped from high up): settles and discharges, slow under
# the sanitizers.
grainflow_test(stability_scenes stability/hard_scenes.cpp)
set_tests_properties(stability_scenes PROPERTIES LABELS slow)

# Long runs with the energy measured from the state (a settled bed, a damped
# discharge against its budget, an undamped one conserving its energy):
# stability_run, 2 x 10^5 steps of each, in the default set; stability_long,
# the same with 10^6 steps, label `long`, left out of the release and debug
# test presets (CMakePresets.json); `ctest --preset long` runs it.
# stability_run is also `slow`: seconds in Release, many times that under the
# sanitizers, which the guards and energy tests of `stability` cover.
grainflow_test(stability_run stability/long_run.cpp)
set_tests_properties(stability_run PROPERTIES LABELS slow)
add_test(NAME stability_long COMMAND test_stability_run --log_level=test_suite --report_level=short -- 1000000)
set_tests_properties(stability_long PROPERTIES LABELS long ENVIRONMENT OMP_NUM_THREADS=1)

# LAMMPS as a test oracle (tests/lammps/oracle.cpp): grainflow and Debian's
# LAMMPS (`lmp`, the `lammps` package: a test-only dependency, the library
# never links it) run from the same exported state, with the benchmarks' input
# benchmarks/lammps/bed.in. Label `lammps`, in the default release test preset.
# GRAINFLOW_TEST_LAMMPS: AUTO (default) registers them when an lmp with the
# GRANULAR and RIGID packages is found and says loudly that they are off when
# not; ON makes a missing lmp a configure error (CI); OFF leaves them out.
set(GRAINFLOW_TEST_LAMMPS AUTO CACHE STRING "the LAMMPS oracle tests: AUTO, ON (lmp required) or OFF")
set_property(CACHE GRAINFLOW_TEST_LAMMPS PROPERTY STRINGS AUTO ON OFF)
if(NOT GRAINFLOW_TEST_LAMMPS STREQUAL "OFF")
    find_program(GRAINFLOW_LMP lmp)
    set(lammps_missing "")
    if(NOT GRAINFLOW_LMP OR NOT EXISTS "${GRAINFLOW_LMP}")
        set(lammps_missing "no lmp (GRAINFLOW_LMP: '${GRAINFLOW_LMP}')")
    else()
        execute_process(COMMAND ${GRAINFLOW_LMP} -h OUTPUT_VARIABLE lmp_help ERROR_QUIET RESULT_VARIABLE lmp_rc)
        foreach(pkg GRANULAR RIGID)
            if(NOT lmp_help MATCHES "Installed packages:[^*]* ${pkg}[ \n]")
                string(APPEND lammps_missing "${GRAINFLOW_LMP} lacks the ${pkg} package; ")
            endif()
        endforeach()
    endif()
    if(lammps_missing)
        if(GRAINFLOW_TEST_LAMMPS STREQUAL "ON")
            message(FATAL_ERROR "GRAINFLOW_TEST_LAMMPS=ON but ${lammps_missing} (apt-get install lammps)")
        endif()
        message(WARNING "the `lammps` tests are OFF: ${lammps_missing} (apt-get install lammps; "
                        "-DGRAINFLOW_TEST_LAMMPS=ON makes this an error)")
    else()
        message(STATUS "the `lammps` tests are on: ${GRAINFLOW_LMP}")
        add_executable(test_lammps lammps/oracle.cpp)
        target_link_libraries(test_lammps PRIVATE grainflow::grainflow grainflow_project_options
                              Boost::unit_test_framework)
        target_compile_definitions(test_lammps PRIVATE BOOST_TEST_DYN_LINK GRAINFLOW_LMP="${GRAINFLOW_LMP}"
                                   GRAINFLOW_LAMMPS_INPUTS="${PROJECT_SOURCE_DIR}/benchmarks/lammps"
                                   GRAINFLOW_LAMMPS_WORK="${CMAKE_CURRENT_BINARY_DIR}/lammps")
        # the beds first (fixtures), then the comparisons that load them
        foreach(t IN ITEMS bed_disc:beds/disc bed_disc_hooke:beds/disc_hooke bed_dumbbell:beds/dumbbell
                           hertz_discs:hertz_discs
                           hooke_discs:hooke_discs dumbbells_short:dumbbells_short
                           dumbbells_averages:dumbbells_averages)
            string(REPLACE ":" ";" t ${t})
            list(GET t 0 name)
            list(GET t 1 case)
            add_test(NAME lammps_${name} COMMAND test_lammps --run_test=${case} --log_level=message
                     --report_level=short)
            set_tests_properties(lammps_${name} PROPERTIES LABELS lammps ENVIRONMENT OMP_NUM_THREADS=1 TIMEOUT 300)
        endforeach()
        set_tests_properties(lammps_bed_disc PROPERTIES FIXTURES_SETUP lammps_disc_bed)
        set_tests_properties(lammps_bed_disc_hooke PROPERTIES FIXTURES_SETUP lammps_disc_hooke_bed)
        set_tests_properties(lammps_bed_dumbbell PROPERTIES FIXTURES_SETUP lammps_dumbbell_bed)
        set_tests_properties(lammps_hertz_discs PROPERTIES FIXTURES_REQUIRED lammps_disc_bed)
        set_tests_properties(lammps_hooke_discs PROPERTIES FIXTURES_REQUIRED lammps_disc_hooke_bed)
        set_tests_properties(lammps_dumbbells_short lammps_dumbbells_averages PROPERTIES
                             FIXTURES_REQUIRED lammps_dumbbell_bed)
        set_tests_properties(lammps_dumbbells_averages PROPERTIES LABELS "lammps;slow")  # 30000 steps
        # the lateral discharge: one test a seed (both codes, a realisation each),
        # then the comparison of the discharged counts. LAMMPS reinserts with
        # benchmarks/lammps/reinsert.py through its PYTHON package, which imports
        # the `lammps` module (Debian's python3-lammps)
        execute_process(COMMAND ${GRAINFLOW_PYTHON3} -c "import lammps" RESULT_VARIABLE lammps_py_rc
                        OUTPUT_QUIET ERROR_QUIET)
        if(NOT lmp_help MATCHES "Installed packages:[^*]* PYTHON[ \n]" OR NOT lammps_py_rc EQUAL 0)
            if(GRAINFLOW_TEST_LAMMPS STREQUAL "ON")
                message(FATAL_ERROR "GRAINFLOW_TEST_LAMMPS=ON but ${GRAINFLOW_PYTHON3} cannot import lammps or lmp "
                                    "lacks the PYTHON package (apt-get install python3-lammps)")
            endif()
            message(WARNING "the `lammps` discharge tests are OFF: ${GRAINFLOW_PYTHON3} cannot import lammps or lmp "
                            "lacks the PYTHON package (apt-get install python3-lammps)")
        else()
            set(lammps_discharge_seeds 1 2 3 4)
            foreach(s IN LISTS lammps_discharge_seeds)
                add_test(NAME lammps_discharge_${s} COMMAND test_lammps --run_test=discharge_run --log_level=message
                         --report_level=short -- ${s})
                # also `slow` (out of the sanitizers' preset): LAMMPS' 3000 discs x 60000 steps
                set_tests_properties(lammps_discharge_${s} PROPERTIES LABELS "lammps;slow"
                                     ENVIRONMENT OMP_NUM_THREADS=1 TIMEOUT 300 FIXTURES_REQUIRED lammps_disc_bed
                                     FIXTURES_SETUP lammps_discharges)
            endforeach()
            string(REPLACE ";" "," lammps_discharge_seeds "${lammps_discharge_seeds}")
            add_test(NAME lammps_discharge_compare COMMAND test_lammps --run_test=discharge_compare --log_level=message
                     --report_level=short -- ${lammps_discharge_seeds})
            set_tests_properties(lammps_discharge_compare PROPERTIES LABELS "lammps;slow"
                                 FIXTURES_REQUIRED lammps_discharges)
            # the dumbbells' exact 2D inertia between runs (discharge.in -var rigid2d,
            # settle.in): fix rigid/small infile reinit yes, the file rewritten by
            # reinsert.py (tests/lammps/rigid_infile.py); four bodies, a second
            add_test(NAME lammps_rigid_infile
                     COMMAND ${GRAINFLOW_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/lammps/rigid_infile.py ${GRAINFLOW_LMP}
                             ${PROJECT_SOURCE_DIR}/benchmarks/lammps ${CMAKE_CURRENT_BINARY_DIR}/lammps/rigid_infile)
            set_tests_properties(lammps_rigid_infile PROPERTIES LABELS lammps ENVIRONMENT OMP_NUM_THREADS=1 TIMEOUT 120)
        endif()
    endif()
endif()
