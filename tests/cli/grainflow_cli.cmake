# The grainflow program's command lines against hostile input (issue 31):
# every scene or folder it cannot use exits 2 with a message naming the key
# (or the folder) and the value, before anything is written; `validate` makes
# every check `run` makes. Each case has a 60 s timeout: a program that
# started a simulation instead would hit it and fail.
#
#   cmake -DGRAINFLOW=<the program> -DTINY=tests/app/tiny.json -DWORK=<scratch folder> -P grainflow_cli.cmake
set(failures 0)

# expect(<exit code> <fragment of stderr> ARGS <arguments>... [OUTPUT <file for stdout>])
function(expect code fragment)
    cmake_parse_arguments(E "" "OUTPUT" "ARGS" ${ARGN})
    if(E_OUTPUT)
        execute_process(COMMAND ${GRAINFLOW} ${E_ARGS} RESULT_VARIABLE rc OUTPUT_FILE ${E_OUTPUT} ERROR_VARIABLE err
                        TIMEOUT 60)
    else()
        execute_process(COMMAND ${GRAINFLOW} ${E_ARGS} RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err TIMEOUT 60)
    endif()
    string(FIND "${err}" "${fragment}" at)
    if(NOT rc STREQUAL "${code}" OR at EQUAL -1)
        message(SEND_ERROR "grainflow ${E_ARGS}: expected exit code ${code} and '${fragment}' on stderr; "
                           "got exit code ${rc}\n  stderr: ${err}")
        math(EXPR n "${failures} + 1")
        set(failures ${n} PARENT_SCOPE)
    else()
        message(STATUS "ok: grainflow ${E_ARGS} -> ${rc}, '${fragment}'")
    endif()
endfunction()

# nothing(<path>): the case wrote nothing there
function(nothing path)
    if(EXISTS "${path}" OR IS_SYMLINK "${path}")
        message(SEND_ERROR "${path} was written by a refused command")
        math(EXPR n "${failures} + 1")
        set(failures ${n} PARENT_SCOPE)
    endif()
endfunction()

if(NOT EXISTS "${GRAINFLOW}")
    message(FATAL_ERROR "the program GRAINFLOW = '${GRAINFLOW}' does not exist (build grainflow_app)")
endif()
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")
set(small [=["geometry": {"half_width": 8, "W": 4}, "particles": {"N": 100}]=])

# ---- validate makes every check run makes (hole 9) -------------------------------
# each was valid to `validate` and refused by `run` (the fall's step after
# scene.json was written: exit 1, and a folder a new run refused)
file(WRITE "${WORK}/fill_dt.json" "{${small}, \"phases\": {\"settle\": {\"fill_dt\": 0.01, \"cache\": \"\"}}}")
file(WRITE "${WORK}/dt.json" "{${small}, \"dt\": 0.01, \"phases\": {\"settle\": {\"cache\": \"\"}}}")
file(WRITE "${WORK}/wide.json" [=[{"geometry": {"half_width": 1e6, "W": 4}, "particles": {"N": 100}, "phases": {"settle": {"cache": ""}}}]=])
foreach(cmd validate run)
    if(cmd STREQUAL "run")
        set(out --out "${WORK}/out")
    else()
        set(out)
    endif()
    expect(2 "phases.settle.fill_dt = 0.01: time step dt = 0.01 resolves the shortest contact" ARGS ${cmd} "${WORK}/fill_dt.json" ${out})
    expect(2 "time step dt = 0.01 resolves the shortest contact" ARGS ${cmd} "${WORK}/dt.json" ${out})
    expect(2 "geometry.half_width = 1000000: the loose fill of 100 bodies across the silo is" ARGS ${cmd} "${WORK}/wide.json" ${out})
endforeach()
nothing("${WORK}/out")
expect(0 "is a valid scene" ARGS validate "${TINY}")

# ---- validate's output on a full disk (hole 10) ------------------------------------
if(EXISTS /dev/full)
    expect(1 "cannot write the scene to the standard output: No space left on device" ARGS validate "${TINY}" OUTPUT /dev/full)
endif()

# ---- the memory estimate in the program (hole 1) -----------------------------------
file(WRITE "${WORK}/fine.json" [=[{"observers": {"coarse_grain": {"spacing": 0.0028}}, "phases": {"settle": {"cache": ""}}}]=])
expect(2 "observers.coarse_grain.spacing = 0.0028: the run would need an estimated" ARGS validate "${WORK}/fine.json")

# ---- the disk a run folder needs (hole 13: dump_every 5e-5 wrote 5.8 GB in 34 s) -------
# tiny.json's 450 circles dumped every step for 1e5 time units: 1e9 dumps of
# 76.5 kB (170 bytes a circle), 76500 GB, beyond any disk here
file(READ "${TINY}" tiny_text)
string(REGEX REPLACE "\"region_stats\"[^\n]*\n" "" dumpy "${tiny_text}")
string(REGEX REPLACE "\"order_parameter\"[^\n]*\n" "" dumpy "${dumpy}")
string(REPLACE "\"time\": 6" "\"time\": 1e5" dumpy "${dumpy}")
string(REPLACE "\"dump_every\": 1" "\"dump_every\": 1e-4" dumpy "${dumpy}")
file(WRITE "${WORK}/dumpy.json" "${dumpy}")
expect(0 "is a valid scene" ARGS validate "${WORK}/dumpy.json")
expect(2 "outputs.dump_every = 0.0001: the run folder would take an estimated 76500" ARGS run "${WORK}/dumpy.json" --out "${WORK}/dumpy")
expect(2 "1000000001 dumps of 0.08 MB" ARGS run "${WORK}/dumpy.json" --out "${WORK}/dumpy")
nothing("${WORK}/dumpy")

# ---- --out that cannot be a run folder (hole 16) -----------------------------------
# (an empty argument, --out "", is refused with `--out is "": name a folder`: tests/app/app_run.cpp; CMake drops it)
expect(2 "--out: 1 required TEXT missing" ARGS run "${TINY}" --out=)
expect(2 "cannot make the run folder '/proc/grainflow_cli_out'" ARGS run "${TINY}" --out /proc/grainflow_cli_out)
file(CREATE_LINK "${WORK}/nowhere" "${WORK}/dangling" SYMBOLIC)
expect(2 "cannot make the run folder '${WORK}/dangling'" ARGS run "${TINY}" --out "${WORK}/dangling")
nothing("${WORK}/nowhere")
file(WRITE "${WORK}/afile" "x")
expect(2 "--out '${WORK}/afile' is a file, not a folder: choose another --out" ARGS run "${TINY}" --out "${WORK}/afile")

# ---- a run folder in use (hole 14) -------------------------------------------------
# held by process 1 of this host (alive whoever runs the test): run and resume say who holds it
cmake_host_system_information(RESULT host QUERY HOSTNAME)
file(MAKE_DIRECTORY "${WORK}/busy")
file(COPY "${TINY}" DESTINATION "${WORK}/busy")
file(RENAME "${WORK}/busy/tiny.json" "${WORK}/busy/scene.json")
file(WRITE "${WORK}/busy/grainflow.lock" "1 ${host}\n")
expect(2 "'${WORK}/busy' is in use by process 1 on ${host} (${WORK}/busy/grainflow.lock)" ARGS resume "${WORK}/busy")
expect(2 "'${WORK}/busy' is in use by process 1 on ${host}" ARGS run "${TINY}" --out "${WORK}/busy" --continue)
expect(2 "'${WORK}/busy' is in use by process 1 on ${host}" ARGS run "${TINY}" --out "${WORK}/busy")
nothing("${WORK}/busy/checkpoint.state")

# ---- a checkpoint without its state (hole 15) --------------------------------------
file(MAKE_DIRECTORY "${WORK}/stateless")
file(COPY "${TINY}" DESTINATION "${WORK}/stateless")
file(RENAME "${WORK}/stateless/tiny.json" "${WORK}/stateless/scene.json")
file(WRITE "${WORK}/stateless/checkpoint.ckpt" "a checkpoint whose checkpoint.state was deleted")
expect(2 "has a checkpoint.ckpt but no checkpoint.state" ARGS resume "${WORK}/stateless")
nothing("${WORK}/stateless/summary.json")

# ---- a bed cache that cannot take the bed (hole 17) --------------------------------
string(REPLACE "\"cache\": \"\"" "\"cache\": \"/proc/grainflow_beds\"" ro_tiny "${tiny_text}")
file(WRITE "${WORK}/ro_cache.json" "${ro_tiny}")
expect(2 "phases.settle.cache = \"/proc/grainflow_beds\": '/proc' is not a folder this process can write in"
       ARGS validate "${WORK}/ro_cache.json")
expect(2 "is not a folder this process can write in" ARGS run "${WORK}/ro_cache.json" --out "${WORK}/ro_out")
nothing("${WORK}/ro_out")

if(failures GREATER 0)
    message(FATAL_ERROR "${failures} case(s) failed")
endif()
