#pragma once
// Threads. grainflow uses OpenMP when the including program is compiled with
// it (-fopenmp; the CMake target grainflow::grainflow adds it when OpenMP is
// found), and runs on one thread otherwise. Every parallel loop in the library
// gives the same bits on any number of threads: work is split only where each
// output element is written by one iteration, and every sum is taken in an
// order that does not depend on the split (docs/architecture.md, "Threads").
#include "error.hpp"

#if defined(_OPENMP)
#include <omp.h>
#endif

namespace grainflow {

/// True when the library was compiled with OpenMP.
inline constexpr bool has_threads =
#if defined(_OPENMP)
    true;
#else
    false;
#endif

/// The number of threads the library's parallel loops use (OpenMP's
/// omp_get_max_threads(): OMP_NUM_THREADS, or the cores); 1 without OpenMP.
inline int threads() {
#if defined(_OPENMP)
    return omp_get_max_threads();
#else
    return 1;
#endif
}

/// Sets the number of threads for the library's parallel loops. n must be >= 1;
/// without OpenMP only n = 1 is accepted, and asking for more is an error that
/// says so, never a silent single-threaded run.
inline void set_threads(int n) {
    require(n >= 1, "threads must be >= 1, got ", n);
#if defined(_OPENMP)
    omp_set_num_threads(n);
#else
    require(n == 1, "threads = ", n, " asked for, but grainflow was compiled without OpenMP (one thread only)");
#endif
}

}  // namespace grainflow
