// barrier_cost: what a fork-join, OpenMP's barrier and grainflow's spin
// barrier (detail::SpinBarrier, the step's) cost on this machine, on 2 threads
// (docs/performance.md, "Threads"; docs/architecture.md, "One parallel region
// a step"). Each figure is the median of 5 rounds of R repetitions, in us per
// repetition; the loop is a 15000-element update split in two halves, as the
// step's elementwise phases are.
//
//   barrier_cost [--reps R]    (default 20000)
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <grainflow/parallel.hpp>

#if defined(_OPENMP)
#include <omp.h>
#endif

namespace {

double now() { return grainflow::detail::seconds_now(); }

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    int reps = 20000;
    for (int a = 1; a < argc; ++a) {
        const std::string s = argv[a];
        if (s == "--reps" && a + 1 < argc) {
            reps = std::atoi(argv[++a]);
        } else {
            std::fprintf(stderr, "usage: barrier_cost [--reps R]\n");
            return 2;
        }
    }
    if (reps < 1) {
        std::fprintf(stderr, "barrier_cost: --reps must be >= 1, got %d\n", reps);
        return 2;
    }
#if !defined(_OPENMP)
    std::fprintf(stderr, "barrier_cost: compiled without OpenMP, nothing to measure\n");
    return 0;
#else
    constexpr std::size_t n = 15000;
    std::vector<double> a(n, 1.0), b(n, 2.0);
    auto half = [&](int t) {
        const std::size_t lo = t == 0 ? 0 : n / 2, hi = t == 0 ? n / 2 : n;
        for (std::size_t k = lo; k < hi; ++k) a[k] += 1e-9 * b[k];
    };
    std::vector<double> serial, region, omp_barrier, spin_barrier, spin_bare;
    for (int round = 0; round < 5; ++round) {
        double t0 = now();
        for (int r = 0; r < reps; ++r) {
            half(0);
            half(1);
        }
        serial.push_back((now() - t0) / reps * 1e6);
        t0 = now();
        for (int r = 0; r < reps; ++r) {
#pragma omp parallel num_threads(2)
            half(omp_get_thread_num());
        }
        region.push_back((now() - t0) / reps * 1e6);
        t0 = now();
#pragma omp parallel num_threads(2)
        for (int r = 0; r < reps; ++r) {
            half(omp_get_thread_num());
#pragma omp barrier
        }
        omp_barrier.push_back((now() - t0) / reps * 1e6);
        grainflow::detail::SpinBarrier bar;
        t0 = now();
#pragma omp parallel num_threads(2)
        {
            const int nt = omp_get_num_threads();
            for (int r = 0; r < reps; ++r) {
                half(omp_get_thread_num());
                bar.wait(nt);
            }
        }
        spin_barrier.push_back((now() - t0) / reps * 1e6);
        t0 = now();
#pragma omp parallel num_threads(2)
        {
            const int nt = omp_get_num_threads();
            for (int r = 0; r < reps; ++r) bar.wait(nt);
        }
        spin_bare.push_back((now() - t0) / reps * 1e6);
    }
    std::printf("barrier_cost: 2 threads, %d repetitions x 5 rounds, us per repetition (median of the rounds)\n", reps);
    std::printf("  the loop on one thread                 %7.2f\n", median(serial));
    std::printf("  a parallel region over its two halves  %7.2f\n", median(region));
    std::printf("  halves + OpenMP barrier, one region    %7.2f\n", median(omp_barrier));
    std::printf("  halves + SpinBarrier, one region       %7.2f\n", median(spin_barrier));
    std::printf("  SpinBarrier alone                      %7.3f\n", median(spin_bare));
    return 0;
#endif
}
