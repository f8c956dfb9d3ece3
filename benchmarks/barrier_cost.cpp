// barrier_cost: what a fork-join, OpenMP's barrier and grainflow's barrier
// (detail::Barrier, the step's: a spin of detail::barrier_spin_seconds, then a
// sleep on a futex) cost on this machine, on 2 threads, and what the spin
// length buys (docs/performance.md, "Threads" and "Threads on a shared
// machine"; docs/architecture.md, "One parallel region a step"). Each figure
// is the median of 5 rounds of R repetitions, in us per repetition; the loop
// is a 15000-element update split in two halves, as the step's elementwise
// phases are.
//
//   barrier_cost [--reps R] [--spin LIST] [--late LIST] [--same-cpu]
//
//   --reps R      repetitions per round (default 20000; the rows with a late
//                 partner take R / 20, at least 1)
//   --spin LIST   the spin lengths in us to measure the barrier with
//                 (default 0,10,50,200; the step's is barrier_spin_seconds)
//   --late LIST   how late in us thread 1 arrives in the "partner late" rows
//                 (default 0,20,100,300; it busy-waits that long first)
//   --same-cpu    both threads pinned to one CPU (the first of the process's
//                 affinity mask): a partner that has no core of its own, as
//                 beside a busy process; R / 20 repetitions
//
// The spin is worth its length when a partner is late by less than it (the
// "late" rows: the cost over the lateness stays that of a spin), and costs
// its length when the partner has no core (--same-cpu: each barrier waits
// out the spin before the sleep lets the partner run). A spin of 0 sleeps at
// once: its "late" rows over their lateness are the sleep and wake-up's
// cost, what barrier_spin_seconds is chosen against (parallel.hpp).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include <grainflow/parallel.hpp>

#include "common.hpp"

#if defined(_OPENMP)
#include <omp.h>
#endif
#if defined(__linux__)
#include <sched.h>
#endif

namespace {

double now() { return grainflow::detail::seconds_now(); }

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

/// The step's barrier before detail::Barrier: 4096 pause rounds, then
/// sched_yield until the partner arrives (the comparison's baseline).
class SpinYieldBarrier {
public:
    void wait(int nt) {
        const unsigned g = generation_.load(std::memory_order_acquire);
        if (arrived_.fetch_add(1, std::memory_order_acq_rel) == nt - 1) {
            arrived_.store(0, std::memory_order_relaxed);
            generation_.store(g + 1, std::memory_order_release);
            return;
        }
        for (int spins = 0; generation_.load(std::memory_order_acquire) == g;) {
            if (++spins < 4096) {
#if defined(__x86_64__) || defined(__i386__)
                __builtin_ia32_pause();
#endif
            } else {
                std::this_thread::yield();
            }
        }
    }

private:
    alignas(64) std::atomic<int> arrived_{0};
    alignas(64) std::atomic<unsigned> generation_{0};
};

void busy_wait(double seconds) {
    if (seconds <= 0) return;
    const double until = now() + seconds;
    while (now() < until) {
    }
}

}  // namespace

int main(int argc, char** argv) {
    int reps = 20000;
    std::vector<double> spins, lates;
    bool same_cpu = false;
    try {
        const bench::Args a(argc, argv, {{"reps", "20000"}, {"spin", "0,10,50,200"}, {"late", "0,20,100,300"}},
                            {"same-cpu"}, "usage: barrier_cost [--reps R] [--spin LIST] [--late LIST] [--same-cpu]");
        reps = static_cast<int>(a.count("reps", 1e9));
        spins = a.list("spin", true);
        lates = a.list("late", true);
        same_cpu = a.flag("same-cpu");
    } catch (const std::exception& e) {
        std::fprintf(stderr, "barrier_cost: %s\n", e.what());
        return 2;
    }
#if !defined(_OPENMP)
    (void)same_cpu;
    std::fprintf(stderr, "barrier_cost: compiled without OpenMP, nothing to measure\n");
    return 0;
#else
    const int few = std::max(1, reps / 20);
    int cpu = -1;
#if defined(__linux__)
    if (same_cpu) {
        cpu_set_t mask;
        CPU_ZERO(&mask);
        if (sched_getaffinity(0, sizeof mask, &mask) == 0)
            for (int c = 0; c < CPU_SETSIZE && cpu < 0; ++c)
                if (CPU_ISSET(c, &mask)) cpu = c;
    }
#else
    if (same_cpu) std::fprintf(stderr, "barrier_cost: --same-cpu needs Linux; ignored\n");
#endif
    // each thread of a region pinned to `cpu` (with --same-cpu)
    auto pin = [&] {
#if defined(__linux__)
        if (cpu < 0) return;
        cpu_set_t one;
        CPU_ZERO(&one);
        CPU_SET(cpu, &one);
        sched_setaffinity(0, sizeof one, &one);
#endif
    };
    // the cost of one pause round (what 4096 of them were)
    double pause_ns = 0;
    {
        std::vector<double> r;
        for (int round = 0; round < 5; ++round) {
            const double t0 = now();
            for (int k = 0; k < 100000; ++k) {
#if defined(__x86_64__) || defined(__i386__)
                __builtin_ia32_pause();
#endif
            }
            r.push_back((now() - t0) / 100000 * 1e9);
        }
        pause_ns = median(r);
    }

    constexpr std::size_t n = 15000;
    std::vector<double> a(n, 1.0), b(n, 2.0);
    auto half = [&](int t) {
        const std::size_t lo = t == 0 ? 0 : n / 2, hi = t == 0 ? n / 2 : n;
        for (std::size_t k = lo; k < hi; ++k) a[k] += 1e-9 * b[k];
    };
    // us per repetition of R repetitions of `work(t)` then bar.wait, on 2
    // threads in one region, the median of 5 rounds
    auto timed = [&](auto make_barrier, int R, auto work) {
        std::vector<double> r;
        for (int round = 0; round < 5; ++round) {
            auto bar = make_barrier();
            const double t0 = now();
#pragma omp parallel num_threads(2)
            {
                pin();
                const int t = omp_get_thread_num(), nt = omp_get_num_threads();
                for (int k = 0; k < R; ++k) {
                    work(t);
                    bar.wait(nt);
                }
            }
            r.push_back((now() - t0) / R * 1e6);
        }
        return median(r);
    };
    auto old_barrier = [] { return SpinYieldBarrier{}; };
    auto step_barrier = [] { return grainflow::detail::Barrier{}; };
    auto nothing = [](int) {};
    const int R = same_cpu ? few : reps;

    std::vector<double> serial, region, omp_barrier;
    for (int round = 0; round < 5; ++round) {
        double t0 = now();
        for (int r = 0; r < R; ++r) {
            half(0);
            half(1);
        }
        serial.push_back((now() - t0) / R * 1e6);
        t0 = now();
        for (int r = 0; r < R; ++r) {
#pragma omp parallel num_threads(2)
            {
                pin();
                half(omp_get_thread_num());
            }
        }
        region.push_back((now() - t0) / R * 1e6);
        t0 = now();
#pragma omp parallel num_threads(2)
        {
            pin();
            for (int r = 0; r < R; ++r) {
                half(omp_get_thread_num());
#pragma omp barrier
            }
        }
        omp_barrier.push_back((now() - t0) / R * 1e6);
    }
    std::printf("barrier_cost: 2 threads%s, %d repetitions x 5 rounds, us per repetition (median of the rounds)\n",
                same_cpu ? " on one CPU (--same-cpu)" : "", R);
    std::printf("  a pause round: %.1f ns (4096 of them: %.0f us); the step's spin: %.0f us\n", pause_ns,
                4096 * pause_ns * 1e-3, grainflow::detail::barrier_spin_seconds * 1e6);
    std::printf("  the loop on one thread                       %9.2f\n", median(serial));
    std::printf("  a parallel region over its two halves        %9.2f\n", median(region));
    std::printf("  halves + OpenMP barrier, one region          %9.2f\n", median(omp_barrier));
    std::printf("  halves + the old spin-yield barrier          %9.2f\n", timed(old_barrier, R, half));
    std::printf("  halves + Barrier (the step's)                %9.2f\n", timed(step_barrier, R, half));
    std::printf("  the old spin-yield barrier alone             %9.3f\n", timed(old_barrier, R, nothing));
    std::printf("  Barrier alone                                %9.3f\n", timed(step_barrier, R, nothing));

    // a partner late by d us: thread 1 busy-waits d us before it arrives;
    // the figure is the cost over d (the repetition's time minus d)
    std::printf("  partner late by d us: us per repetition minus d (%d repetitions)\n", few);
    std::printf("    %-22s", "spin \\ d");
    for (const double d : lates) std::printf(" %9.0f", d);
    std::printf("\n");
    auto late_row = [&](const char* name, auto make_barrier) {
        std::printf("    %-22s", name);
        for (const double d : lates) {
            const double cost = timed(make_barrier, few, [&](int t) {
                if (t == 1) busy_wait(d * 1e-6);
            });
            std::printf(" %9.2f", cost - d);
        }
        std::printf("\n");
    };
    late_row("old spin-yield", old_barrier);
    for (const double s : spins) {
        char name[64];
        std::snprintf(name, sizeof name, "Barrier, spin %g us", s);
        late_row(name, [s] { return grainflow::detail::Barrier(s * 1e-6); });
    }
    return 0;
#endif
}
