#!/usr/bin/env bash
# build_native.sh: a LAMMPS built for this CPU, the second reference of discharge.sh
# (benchmarks/README.md, "discharge.sh").
#
#   benchmarks/lammps/build_native.sh [DEST] [--jobs J] [--no-omp] [--no-apt]
#
# DEST (default /work/lammps-native; keep it outside the repository) gets
#   DEST/src/lammps-<version>/   Debian's source of its `lammps` package
#                                (`apt-get source lammps`: the same release as /usr/bin/lmp)
#   DEST/build/                  the CMake build tree
#   DEST/bin/lmp                 the binary (discharge.sh looks here by default)
#   DEST/build.log               configure and build output, with the elapsed time
# What it does, as root (apt):
#   1. adds deb-src to /etc/apt/sources.list.d/debian.sources (Types: deb deb-src;
#      once), apt-get update, installs libopenmpi-dev, dpkg-dev, python3-dev and
#      python3-lammps (the reinsertion of discharge.in is a Python function that
#      LAMMPS' PYTHON package runs between runs);
#   2. apt-get source lammps (about 80 MB; no build-dependencies are installed:
#      only the packages below are built, and they need none);
#   3. configures LAMMPS' own CMake project (the source's cmake/ directory), Release with
#      CMAKE_CXX_FLAGS_RELEASE="-O3 -march=native -DNDEBUG", MPI on (BUILD_MPI), the
#      packages GRANULAR, RIGID, MOLECULE, PYTHON and OPENMP (--no-omp: without
#      OPENMP), nothing else (no JPEG/PNG/FFmpeg/gzip, no tools); a shared
#      liblammps.so, as Debian's, so that the embedded Python's `lammps(ptr=...)`
#      finds the library's symbols in the process;
#   4. builds with `nice -n 10 make -j J` (default 2; about 12 minutes on 2 idle
#      cores) and prints `lmp -h`'s package list.
# --no-apt skips step 1 (the sources and packages are there already).
set -euo pipefail

dest=/work/lammps-native
jobs=2
omp=on
apt=1
while [[ $# -gt 0 ]]; do
    case $1 in
        --jobs) jobs=$2; shift ;;
        --no-omp) omp=off ;;
        --no-apt) apt=0 ;;
        -h | --help) awk 'NR > 1 && /^#/{sub(/^# ?/, ""); print; next} NR > 1{exit}' "${BASH_SOURCE[0]}"; exit 0 ;;
        -*) echo "build_native.sh: unknown option $1" >&2; exit 2 ;;
        *) dest=$(realpath -m "$1") ;;
    esac
    shift
done
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
case $dest/ in
    "$root"/*) echo "build_native.sh: DEST $dest is inside the repository $root; pick a directory outside it" >&2; exit 2 ;;
esac
mkdir -p "$dest/src" "$dest/bin"
log=$dest/build.log
: > "$log"
start=$(date +%s)

# 1. deb-src and the build's packages
if ((apt)); then
    sources=/etc/apt/sources.list.d/debian.sources
    if [[ -f $sources ]] && ! grep -q '^Types:.*deb-src' "$sources"; then
        sed -i 's/^Types: deb$/Types: deb deb-src/' "$sources"
        echo "build_native.sh: enabled deb-src in $sources" >&2
    elif [[ ! -f $sources ]] && ! grep -rqs '^deb-src' /etc/apt/sources.list /etc/apt/sources.list.d/; then
        echo "build_native.sh: no $sources and no deb-src line; add one by hand" >&2
        exit 1
    fi
    apt-get update >> "$log" 2>&1
    DEBIAN_FRONTEND=noninteractive apt-get install -y libopenmpi-dev dpkg-dev cmake python3-dev python3-lammps >> "$log" 2>&1
fi

# 2. the source of the installed package's release
cd "$dest/src"
srcdir=$(find . -maxdepth 1 -type d -name 'lammps-*' | sort | tail -1)
if [[ -z $srcdir ]]; then
    apt-get source lammps >> "$log" 2>&1
    srcdir=$(find . -maxdepth 1 -type d -name 'lammps-*' | sort | tail -1)
fi
[[ -n $srcdir && -d $srcdir/cmake ]] || { echo "build_native.sh: no LAMMPS source with a cmake/ directory in $dest/src" >&2; exit 1; }
srcdir=$(realpath "$srcdir")
echo "build_native.sh: source $srcdir" | tee -a "$log" >&2

# 3. configure: only what the discharges use
cmake -S "$srcdir/cmake" -B "$dest/build" \
    -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_FLAGS_RELEASE="-O3 -march=native -DNDEBUG" \
    -DCMAKE_C_FLAGS_RELEASE="-O3 -march=native -DNDEBUG" \
    -DBUILD_MPI=on -DBUILD_OMP="$omp" -DPKG_OPENMP="$omp" \
    -DPKG_GRANULAR=on -DPKG_RIGID=on -DPKG_MOLECULE=on -DPKG_PYTHON=on \
    -DPython_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 \
    -DBUILD_SHARED_LIBS=on -DBUILD_TOOLS=off -DBUILD_DOC=off -DBUILD_LAMMPS_SHELL=off \
    -DWITH_JPEG=off -DWITH_PNG=off -DWITH_FFMPEG=off -DWITH_GZIP=off \
    -DLAMMPS_EXCEPTIONS=off >> "$log" 2>&1

# 4. build
nice -n 10 cmake --build "$dest/build" -j "$jobs" >> "$log" 2>&1
ln -sf "$dest/build/lmp" "$dest/bin/lmp"  # the build tree holds liblammps.so (its RPATH)
elapsed=$(($(date +%s) - start))
{
    echo "build_native.sh: built $dest/bin/lmp in ${elapsed} s ($(nproc) cores, -j $jobs, load at the end: $(cut -d' ' -f1-3 /proc/loadavg))"
    "$dest/bin/lmp" -h | sed -n '/^Installed packages:/,/^List of individual style/p' | sed '$d'
} | tee -a "$log"
