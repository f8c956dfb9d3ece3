# Cross build for aarch64 (NEON) with Debian's cross compiler, its tests run
# under qemu-user (the aarch64 preset, CMakePresets.json):
#   apt-get install -y g++-aarch64-linux-gnu qemu-user
# Eigen, nlohmann_json, CLI11 and Boost.Test (in its header-only form,
# GRAINFLOW_BOOST_TEST_HEADER_ONLY) are the host's headers: they hold no
# architecture's code. They are reached through a folder of links to them
# only, so that the cross compiler never sees the host's /usr/include (whose
# C library headers are the host's).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64 -L /usr/aarch64-linux-gnu)

set(grainflow_host_headers ${CMAKE_BINARY_DIR}/host-headers)
foreach(link IN ITEMS usr/include/eigen3 usr/include/nlohmann usr/include/boost usr/include/CLI usr/share/eigen3
                      usr/share/cmake/nlohmann_json usr/share/cmake/CLI11)
    get_filename_component(parent ${grainflow_host_headers}/${link} DIRECTORY)
    file(MAKE_DIRECTORY ${parent})
    if(NOT EXISTS ${grainflow_host_headers}/${link})
        file(CREATE_LINK /${link} ${grainflow_host_headers}/${link} SYMBOLIC)
    endif()
endforeach()
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu ${grainflow_host_headers})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
