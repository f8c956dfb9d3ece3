# CTest driver of the figures script's test (tests/CMakeLists.txt, plot_run):
#   cmake -DPYTHON=... -DFIXTURE=make_tiny_run -DSCRIPT=plot_run.py -DCHECK=check_figures.py -DOUT=dir -P plot_run.cmake
# 1. python3 with matplotlib must be there: a FAILURE otherwise, never a skip
#    (CI installs python3-matplotlib; a silent skip would hide that it stopped).
# 2. A missing and an empty RUN_DIR are errors (non-zero, a message naming them).
# 3. make_tiny_run writes a run folder, plot_run.py makes its figures, and
#    check_figures.py checks that each PNG shows what it should.
if(NOT PYTHON OR PYTHON MATCHES "NOTFOUND$")
    message(FATAL_ERROR "plot_run: no python3 found; install Debian's python3 and python3-matplotlib "
                        "(apt-get install python3-matplotlib), then re-run cmake")
endif()
execute_process(COMMAND ${PYTHON} -c "import matplotlib, numpy; print(matplotlib.__version__)"
                RESULT_VARIABLE rc OUTPUT_VARIABLE version ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
    message(FATAL_ERROR "plot_run: ${PYTHON} cannot import matplotlib: install python3-matplotlib "
                        "(apt-get install python3-matplotlib; CI does)\n${err}")
endif()
string(STRIP "${version}" version)
message(STATUS "matplotlib ${version} (${PYTHON})")

file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT}/empty)

# a RUN_DIR that does not exist, and one that holds no outputs: exit 1 with
# a message naming it (bug: a traceback, or exit 0 having drawn nothing)
foreach(case IN ITEMS missing empty)
    execute_process(COMMAND ${PYTHON} ${SCRIPT} ${OUT}/${case} RESULT_VARIABLE rc OUTPUT_VARIABLE out
                    ERROR_VARIABLE err)
    if(case STREQUAL "missing")
        set(expect "RUN_DIR '${OUT}/missing' does not exist")
    else()
        set(expect "RUN_DIR '${OUT}/empty' holds no run outputs")
    endif()
    string(FIND "${err}" "${expect}" at)
    if(rc EQUAL 0 OR at EQUAL -1 OR err MATCHES "Traceback")
        message(FATAL_ERROR "plot_run.py on a ${case} RUN_DIR: exit ${rc}, expected non-zero and '${expect}' on "
                            "stderr; got:\n${out}${err}")
    endif()
endforeach()

# a malformed file is an error naming the file, and the other figures are still made
file(MAKE_DIRECTORY ${OUT}/bad)
file(WRITE ${OUT}/bad/discharge.csv "time,body\n1,2\n")
file(WRITE ${OUT}/bad/summary.json "{\"Q\": ")
execute_process(COMMAND ${PYTHON} ${SCRIPT} ${OUT}/bad RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
foreach(expect IN ITEMS "summary.json: not readable JSON" "discharge.csv: needs columns 'time' and 'mass'")
    string(FIND "${err}" "${expect}" at)
    if(rc EQUAL 0 OR at EQUAL -1)
        message(FATAL_ERROR "plot_run.py on malformed files: exit ${rc}, expected non-zero and '${expect}'; got:\n"
                            "${out}${err}")
    endif()
endforeach()

execute_process(COMMAND ${FIXTURE} ${OUT}/run RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
    message(FATAL_ERROR "make_tiny_run failed (exit ${rc})")
endif()
execute_process(COMMAND ${PYTHON} ${SCRIPT} ${OUT}/run RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "plot_run.py:\n${out}${err}")
if(NOT rc EQUAL 0)
    message(FATAL_ERROR "plot_run.py on the tiny run failed (exit ${rc})")
endif()
execute_process(COMMAND ${PYTHON} ${CHECK} ${OUT}/run RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "check_figures.py:\n${out}${err}")
if(NOT rc EQUAL 0)
    message(FATAL_ERROR "the figures do not show what they should (check_figures.py exit ${rc})")
endif()
