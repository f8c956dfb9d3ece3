# The examples' command lines (issue 12, section 4): every bad argument is an
# error (exit code 1) whose message names the option and the value, given
# before any work (each case has a 60 s timeout: a program that started a
# simulation instead would hit it and fail); --help prints the usage (exit 0).
#
#   cmake -DSETTLE_BOX=... -DLATERAL_ORIFICE=... -DTWO_ORIFICES=... -DHOPPER=... -DFIT_EVENTS=... -DTRIMER=...
#         -P examples_cli.cmake
set(failures 0)

# expect(<program> <exit code> <stdout|stderr> <fragment> ARGS <arguments>...)
function(expect program code stream fragment)
    cmake_parse_arguments(E "" "" "ARGS" ${ARGN})
    execute_process(COMMAND ${program} ${E_ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                    TIMEOUT 60)
    get_filename_component(name ${program} NAME)
    if(stream STREQUAL "stdout")
        set(text "${out}")
    else()
        set(text "${err}")
    endif()
    string(FIND "${text}" "${fragment}" at)
    if(NOT rc STREQUAL "${code}" OR at EQUAL -1)
        message(SEND_ERROR "${name} ${E_ARGS}: expected exit code ${code} and '${fragment}' on ${stream}; "
                           "got exit code ${rc}\n  stdout: ${out}\n  stderr: ${err}")
        math(EXPR n "${failures} + 1")
        set(failures ${n} PARENT_SCOPE)
    else()
        message(STATUS "ok: ${name} ${E_ARGS} -> ${rc}, '${fragment}'")
    endif()
endfunction()

foreach(p SETTLE_BOX LATERAL_ORIFICE TWO_ORIFICES HOPPER FIT_EVENTS TRIMER)
    if(NOT EXISTS "${${p}}")
        message(FATAL_ERROR "example program ${p} = '${${p}}' does not exist (build the examples)")
    endif()
endforeach()

# settle_box: positional N, width, seed
expect(${SETTLE_BOX} 0 stdout "usage: settle_box [N] [width] [seed]" ARGS --help)
expect(${SETTLE_BOX} 0 stdout "number of discs" ARGS -h)
expect(${SETTLE_BOX} 1 stderr "settle_box: N must be a whole number (digits only), got '-1'" ARGS -1)
expect(${SETTLE_BOX} 1 stderr "N must be a whole number (digits only), got 'abc'" ARGS abc)
expect(${SETTLE_BOX} 1 stderr "N must be in [1, 10000000] (10 million discs take 0.3 s a step), got 99999999999"
       ARGS 99999999999)
expect(${SETTLE_BOX} 1 stderr "N must be in [1, 10000000]" ARGS 0)
expect(${SETTLE_BOX} 1 stderr "N must be in [1, 10000000]" ARGS 99999999999999999999999)
expect(${SETTLE_BOX} 1 stderr "width must be a finite number, got 'inf'" ARGS 100 inf)
expect(${SETTLE_BOX} 1 stderr "width must be a finite number, got 'nan'" ARGS 100 nan)
expect(${SETTLE_BOX} 1 stderr "width must be a finite number, got '40x'" ARGS 100 40x)
expect(${SETTLE_BOX} 1 stderr "width must be in [2, 100000] (more than a disc diameter), got 1e9" ARGS 100 1e9)
expect(${SETTLE_BOX} 1 stderr "seed must be a whole number (digits only), got '-3'" ARGS 100 40 -3)
# a width inside its range that N cannot fill (issue 31, hole 21): named, not "a disc does not fit"
expect(${SETTLE_BOX} 1 stderr "width 100000 is too wide for N = 2000: the loose fill across it is " ARGS 2000 100000)
expect(${SETTLE_BOX} 1 stderr "at most three arguments (N, width, seed), got 4" ARGS 1 2 3 4)

# the silo examples: --key value
# --time 7.5 is honoured exactly: the last report is at t = 7.5 (a small scene:
# 200 discs, about 2 s)
set(events "${CMAKE_CURRENT_BINARY_DIR}/examples_cli_events.csv")
file(REMOVE "${events}")
expect(${LATERAL_ORIFICE} 0 stdout "t =   7.5  discharged" ARGS --N 200 --half_width 10 --W 5 --xdb 0 --time 7.5
       --cache none --events "${events}")
# fit_events refits those events (the same window as the run's own fit: the
# transient rule gives t = 2 .. 7.5 for a run of 7.5)
expect(${FIT_EVENTS} 0 stdout "window t = 2.00 .. 7.50" ARGS "${events}" --from 2 --to 7.5)
expect(${FIT_EVENTS} 1 stderr "cannot open the events file 'no/such.csv'" ARGS no/such.csv)
expect(${FIT_EVENTS} 1 stderr "is not a discharge-events file" ARGS ${CMAKE_CURRENT_LIST_FILE})
expect(${FIT_EVENTS} 1 stderr "unknown option --form" ARGS "${events}" --form 2)
file(REMOVE "${events}")
# fit_events on hostile rows (issue 31, hole 21): each was fitted with exit 0
# (mass 1e308: Q = -nan; a repeated row: Q doubled; t = 1e308: Q = 0)
set(bad "${CMAKE_CURRENT_BINARY_DIR}/examples_cli_bad_events.csv")
set(head "time,body,kind,mass,orifice,x,y,vx,vy\n")
set(ok1 "1.5,7,disc,0.785,0,10,2,1,0\n")
set(ok2 "2.5,8,dumbbell,1.57,0,10,2,1,0\n")
foreach(case
        "2.5,8,disc,1e308,0,10,2,1,0|line 3 mass = 1e+308: must be in (0, 1e6]"
        "2.5,8,disc,-1,0,10,2,1,0|line 3 mass = -1: must be in (0, 1e6]"
        "1.5,7,disc,0.785,0,10,2,1,0|line 3 repeats body 7 at t = 1.5 (a row given twice)"
        "1e308,8,disc,0.785,0,10,2,1,0|line 3 time = 1e+308: must be in [0, 1e9]"
        "2.5,8,disc,0.785,-1,10,2,1,0|line 3 orifice = '-1': must be a whole number >= 0"
        "2.5,8,disc,0.785,0.5,10,2,1,0|line 3 orifice = '0.5': must be a whole number >= 0"
        "2.5,8,,0.785,0,10,2,1,0|line 3 kind = '': not a kind's name"
        "2.5,8,Disc!,0.785,0,10,2,1,0|line 3 kind = 'Disc!': not a kind's name"
        "1.0,8,disc,0.785,0,10,2,1,0|line 3 time = 1: before the line above's 1.5"
        "2.5,8,disc,0.785,0,nan,2,1,0|line 3 x, y, vx or vy = 'nan': not a finite number")
    string(REPLACE "|" ";" parts "${case}")
    list(GET parts 0 row)
    list(GET parts 1 said)
    file(WRITE "${bad}" "${head}${ok1}${row}\n")
    expect(${FIT_EVENTS} 1 stderr "${said}" ARGS "${bad}" --from 0 --to 3)
endforeach()
file(WRITE "${bad}" "${head}${ok1}${ok2}")
expect(${FIT_EVENTS} 0 stdout "2 events" ARGS "${bad}" --from 0 --to 3)
file(REMOVE "${bad}")
# the examples' values that made no sense (issue 31, holes 6 and 21): refused before any work
expect(${LATERAL_ORIFICE} 1 stderr "--settle must be at most 1e-2 M g d" ARGS --settle 1e308)
expect(${LATERAL_ORIFICE} 1 stderr "--half_width must be at most 1e5 d, got 1.8e19" ARGS --half_width 1.8e19)
expect(${LATERAL_ORIFICE} 1 stderr "--events /proc/no/events.csv: cannot write a file in '/proc/no'"
       ARGS --events /proc/no/events.csv)
foreach(program ${LATERAL_ORIFICE} ${TWO_ORIFICES} ${HOPPER})
    expect(${program} 0 stdout "options (defaults):" ARGS --help)
    expect(${program} 0 stdout "--time 20" ARGS --help)
    expect(${program} 1 stderr "option --time must be a finite number, got 'inf'" ARGS --time inf)
    expect(${program} 1 stderr "option --time must be a finite number, got 'nan'" ARGS --time nan)
    expect(${program} 1 stderr "got 1e7" ARGS --time 1e7)
    expect(${program} 1 stderr
           "option --N must be a whole number in [1, 10000000] (10 million bodies take 0.3 s a step; the study's largest bed is 33750), got 99999999999"
           ARGS --N 99999999999)
    expect(${program} 1 stderr "option --N must be a whole number in [1, 10000000]" ARGS --N 1e30)
    expect(${program} 1 stderr "option --N must be a whole number in [1, 10000000]" ARGS --N 2.5)
    expect(${program} 1 stderr "option --N must be a whole number in [1, 10000000]" ARGS --N -1)
    expect(${program} 1 stderr "option --W needs a value; try --help" ARGS --W)
    expect(${program} 1 stderr "option --W needs a value, got the option '--N'" ARGS --W --N 100)
    expect(${program} 1 stderr "option --W must be a finite number, got 'abc'" ARGS --W abc)
    expect(${program} 1 stderr "unknown option --Q" ARGS --Q 1)
    expect(${program} 1 stderr "--settle must be > 0, got -1" ARGS --settle -1)
    expect(${program} 1 stderr "X_db must be in [0, 1], got 1.5" ARGS --xdb 1.5)
endforeach()

# the hopper's own geometry: errors naming the quantity and the value
expect(${HOPPER} 1 stderr "hopper half_angle (95 degrees from the vertical) must lie in (0, 90) degrees" ARGS
       --half_angle 95)
expect(${HOPPER} 1 stderr "hopper half_angle (0 degrees" ARGS --half_angle 0)
expect(${HOPPER} 1 stderr "hopper orifice width W (60) must be less than the hopper's width 2 half_width (50)" ARGS
       --W 60)
expect(${HOPPER} 1 stderr "--N 100 bodies cannot fill the hopper's cone" ARGS --N 100)

# trimer: a user-defined shape; its own options, and --xdb is not one of them
expect(${TRIMER} 0 stdout "--bend 180" ARGS --help)
expect(${TRIMER} 1 stderr "trimer bend [degrees] must be in [60, 180], got 50" ARGS --bend 50)
expect(${TRIMER} 1 stderr "--xtr must be in [0, 1], got 1.5" ARGS --xtr 1.5)
expect(${TRIMER} 1 stderr "unknown option --xdb" ARGS --xdb 0.5)
expect(${TRIMER} 1 stderr "option --time must be a finite number, got 'nan'" ARGS --time nan)

if(failures GREATER 0)
    message(FATAL_ERROR "${failures} command-line checks failed")
endif()
