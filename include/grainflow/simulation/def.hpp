#pragma once
// SimulationDef: the run parameters shared by every scene (the study's Table 1
// by default), checked by detail::check_def (include/grainflow/simulation/scene_checks.hpp).
#include <cstdint>

namespace grainflow {

/// Run parameters shared by every scene. Defaults: the study's (Table 1).
struct SimulationDef {
    double dt = 1e-4;        ///< time step [sqrt(d/g)]
    double gravity = 1.0;    ///< |g| along -y [g]
    double skin = 0.3;       ///< Verlet skin [d]
    std::uint64_t seed = 1;  ///< reinsertion positions
    /// Impact speed for the time-step check [sqrt(g d)]; 0: the free-fall speed
    /// from the top of the container, sqrt(2 g h).
    double impact_speed = 0;
    /// dt must resolve a contact with at least this many steps: fewer warns,
    /// fewer than a quarter of it is an error.
    double min_steps_per_contact = 20;
    bool sort_bodies = true;  ///< spatially sort the bodies at each rebuild (cache locality)
    /// Largest overlap of two circles of different bodies in the initial state,
    /// as a fraction of the smaller radius; more is an error naming the two
    /// bodies, and coincident centres always are. 0.1: a settled bed of the
    /// study's size overlaps by at most about 0.01 of a radius (Hertz, K_n =
    /// 2e6, 280 d deep), an impact at 10 sqrt(g d) by 0.03 to 0.05; 0.1 is
    /// also the wall tolerance of the container check. In [0, 1].
    double max_initial_overlap = 0.1;
    /// Guard (every neighbour-list rebuild, docs/accuracy.md "Stability"): the
    /// largest overlap of two circles of different bodies, or of a circle and a
    /// wall, as a fraction of the smaller radius; more stops the run with a
    /// numerical_error naming the contact. 0.25: three times the deepest
    /// impact of the study's silo (free fall from its top, 24 sqrt(g d):
    /// 0.076 disc-disc, 0.088 disc-wall, Hertz) and 25 times a settled bed's.
    /// The guard uses the larger of this and max_initial_overlap. > 0 (inf: off).
    double max_overlap = 0.25;
    /// Guard: the total energy (kinetic + gravitational + the law's elastic
    /// energy, laws with normal_energy), checked at the end of every step with
    /// a rebuild, may exceed the lowest value it had at such a check plus what
    /// reinsertion added since by this fraction of the kinetic + elastic
    /// energy in play; more stops the run (energy from nowhere: an unstable
    /// step). 0.25: velocity Verlet's energy error at the coarsest step the
    /// time-step check accepts (5 steps per contact) is about 0.1 of a
    /// collision's energy. > 0 (inf: off).
    double energy_tolerance = 0.25;
};

}  // namespace grainflow
