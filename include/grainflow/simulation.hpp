#pragma once
// Simulation<Shape, Law, Boundary, Observers...>: a scene, composed at compile
// time from the policies and at run time from named parts (docs/architecture.md,
// "Files"), each a header that does not include this one: the run parameters
// (simulation/def.hpp), the scene checks (simulation/scene_checks.hpp), the
// bodies and circles (simulation/body_store.hpp), the contact lists and their
// rebuild (simulation/neighbor_manager.hpp), the force pass
// (simulation/force_pass.hpp), the thread split (simulation/thread_plan.hpp),
// the clock (simulation/clock.hpp), discharge and reinsertion
// (simulation/discharge.hpp), the diagnostics (simulation/diagnostics.hpp), the
// guard (detail/guard_checks.hpp), the observers' hooks
// (simulation/observer_dispatch.hpp) and the checkpoint (io/simulation_payload.hpp).
//
// One step (velocity Verlet, docs/physics.md, "Time integration"), as
// step_phases reads: 1. half kick (gravity in the kick) and drift of the
// bodies; 2. circle positions and velocities from the bodies (not for
// shape::Disc); 3. the neighbour lists rebuilt if some circle moved more than
// skin/2 since the last build (then: guard checks, spatial sort, histories
// carried over); 4. forces: the pairs, then the wall contacts, with the same
// kernel, reduced onto the bodies (not for shape::Disc); 5. the second half
// kick; 6. the observers that are due sample one instant (the forces were
// computed at these positions; nothing has moved since); 7. discharge: the
// bodies that left are recorded and reinserted on top.
// Forces are computed exactly once per step.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "boundary/boundary.hpp"
#include "contact/contact.hpp"
#include "contact/records.hpp"
#include "detail/guard.hpp"
#include "detail/guard_checks.hpp"
#include "detail/step_kernels.hpp"
#include "error.hpp"
#include "io/atomic_file.hpp"
#include "io/checkpoint.hpp"
#include "io/simulation_payload.hpp"
#include "observe/observer.hpp"
#include "parallel.hpp"
#include "reinsertion.hpp"
#include "shape/shape.hpp"
#include "simulation/body_store.hpp"
#include "simulation/clock.hpp"
#include "simulation/def.hpp"
#include "simulation/diagnostics.hpp"
#include "simulation/discharge.hpp"
#include "simulation/force_pass.hpp"
#include "simulation/neighbor_manager.hpp"
#include "simulation/observer_dispatch.hpp"
#include "simulation/scene_checks.hpp"
#include "simulation/thread_plan.hpp"
#include "state.hpp"

namespace grainflow {

// The policies are checked by static_asserts in the class (not by constraints
// on the parameters), so that a policy that lacks something fails with a
// message that says what it lacks.
template <class Shape, class Law, class Boundary, class... Observers>
class Simulation {
    static_assert(shape::check_shape<Shape>());
    static_assert(contact::check_contact_law<Law>());
    static_assert(boundary::check_boundary<Boundary>());

public:
    static constexpr int history_size = Law::history_size;
    static constexpr bool one_circle = Shape::one_circle_per_body;
    /// Most bodies a scene holds, and most circle keys (detail::max_bodies,
    /// simulation/scene_checks.hpp: 32-bit circle indices and keys).
    static constexpr std::size_t max_bodies = detail::max_bodies;
    static constexpr std::size_t max_circle_keys = detail::max_circle_keys;
    using shape_type = Shape;
    using law_type = Law;
    using boundary_type = Boundary;

    Simulation(const SimulationDef& def, Shape shape, Law law, Boundary boundary, std::span<const BodyInit> bodies,
               Observers... observers)
        : def_(def),
          shape_(std::move(shape)),
          law_(std::move(law)),
          boundary_(std::move(boundary)),
          observers_(std::move(observers)...),
          initial_observers_(observers_),
          reinserter_(def.seed) {
        detail::check_def(def_);
        law_.validate();
        detail::check_sample_every<Simulation>(observers_);
        add_bodies(bodies);
        boundary_.validate(2 * store_.sizes.max_circle_radius);
        detail::check_segments(boundary_);
        contact_time_ = detail::check_time_step(law_, def_, store_, boundary_.container());
        rebuild();
        detail::check_initial_overlaps(def_, store_, neighbors_.pairs);
        // the forces of the initial state; the histories (all zero) are not
        // advanced: history dt = 0, as LAMMPS skips the shear update at setup
        compute_forces(0.0);
    }

    // ---- running -------------------------------------------------------------

    void step() {
        // T threads when every range gets detail::min_per_thread circles; one
        // after a fallback (ThreadPlan::watch)
        const int asked = detail::threads_for(store_.circle_count());
        const int T = threads_.capped() ? 1 : asked;
        if (threads_.ranges() != T) threads_.reset(T, store_.bodies, store_.circle_count());
        forces_.size_for(store_.circle_count());
        forces_.store_outputs = keep_records_ || detail::sampling_due<Simulation>(observers_, clock_.step + 1);
        detail::run_team(T, [&](const detail::Team& team) { step_phases(team); });
        clock_.advance(def_.dt);
        threads_.watch(asked, T, clock_.step, clock_.time, store_.bodies.size());
        if (energy_check_due_) guard_energy();  // after a rebuild: at the step's end, where x, v and F agree
        // observers before the discharge: reinsertion moves bodies, and what
        // an observer sees (bodies, contacts()) must be of the force instant
        detail::sample_observers(observers_, *this, clock_.step);
        if constexpr (Boundary::has_exits) {
            if (boundary_.is_open() && threads_.exits() != 0) discharge_and_reinsert();
        }
    }

    void run(std::int64_t steps) {
        require(steps >= 0, "number of steps must be >= 0, got ", steps);
        for (std::int64_t s = 0; s < steps; ++s) step();
    }

    /// Runs until the kinetic energy per body, in units of M g d (M the mean body
    /// mass, d = 1), is below `threshold`, checked every `check_every` steps after
    /// at least `min_time` (a bed released at rest has no kinetic energy yet);
    /// returns the steps taken. Throws grainflow::error if `max_time` passes first.
    std::int64_t run_until_settled(double threshold, double max_time, std::int64_t check_every = 1000,
                                   double min_time = 1.0) {
        require_positive("settling threshold", threshold);
        require_positive("settling max_time", max_time);
        require_non_negative("settling min_time", min_time);
        require(check_every > 0, "check_every must be > 0, got ", check_every);
        const std::int64_t start = clock_.step;
        const double t_min = clock_.time + min_time, t_end = clock_.time + max_time;
        do {
            if (clock_.time >= t_end)
                throw error(detail::cat("bed did not settle within max_time = ", max_time,
                                        ": kinetic energy per body is ", kinetic_energy_per_body(),
                                        " M g d, threshold ", threshold));
            run(check_every);
        } while (clock_.time < t_min || kinetic_energy_per_body() >= threshold);
        return clock_.step - start;
    }

    /// Opens the orifices: the orifice segments are removed, the reinsertion
    /// band is fixed above the current bed, and the clock restarts: time() and
    /// step_count() are 0 at the opening (t = 0 of the discharge).
    void open_orifices() {
        require(!boundary_.is_open(), "the orifices are already open");
        boundary_.open();
        clock_.restart();
        reinserter_.fix_band(store_.bodies, boundary_.container());
        neighbors_.needs_rebuild = true;
        records_stale_ = true;  // the wall list holds the closed walls' segments until the next step
    }

    /// Changes the time step from the next step on (for example a coarser step
    /// while a fill falls and settles, then the production step; docs/physics.md,
    /// "Filling": allowed if the bed is relaxed at the production step). The
    /// clock continues: time() = time at the change + steps since * dt. The new
    /// step goes through the same contact-time check as at construction.
    void set_time_step(double dt) {
        require_positive("time step dt", dt);
        const double old = def_.dt;
        def_.dt = dt;
        try {
            contact_time_ = detail::check_time_step(law_, def_, store_, boundary_.container());
        } catch (...) {
            def_.dt = old;  // a rejected step changes nothing
            throw;
        }
        clock_.set_origin();
    }

    /// Reinsertion parameters (reinsertion.hpp), checked. Set them before
    /// open_orifices(): the band's bottom is fixed there, `gap` above the bed,
    /// and a gap set after the opening does not move it (the other keys take
    /// effect at the next reinsertion).
    void set_reinsertion(const ReinsertionDef& r) { reinserter_.set_def(r); }

    // ---- reading the state ----------------------------------------------------

    const SimulationDef& def() const { return def_; }
    const Shape& shape() const { return shape_; }
    const Law& law() const { return law_; }
    const Boundary& boundary() const { return boundary_; }
    const Bodies& bodies() const { return store_.bodies; }
    /// The circles the force loops see (for shape::Disc: the bodies themselves).
    CircleView circles() const { return store_.view(); }
    /// Dense index of the body circle c belongs to (c itself for shape::Disc).
    /// circles() gives each circle centre's own velocity, v + omega x (centre -
    /// body centre of mass), and the body's spin.
    std::size_t body_of_circle(std::size_t c) const { return store_.body_of_circle(c); }
    std::size_t size() const { return store_.bodies.size(); }
    double time() const { return clock_.time; }
    std::int64_t step_count() const { return clock_.step; }
    std::int64_t rebuild_count() const { return neighbors_.rebuilds; }
    const std::vector<DischargeEvent>& discharges() const { return discharge_.events; }
    double reinsertion_band_bottom() const { return reinserter_.band_bottom(); }
    /// The pair list as the step holds it. Its outputs (out_fx, out_fy,
    /// out_nxft) are of the last step only if that step stored its records
    /// (an observer sampled, or keep_contact_records(true)); contacts() checks
    /// this, a direct read does not.
    const neighbor::ContactList<history_size>& pair_list() const { return neighbors_.pairs; }
    const neighbor::ContactList<history_size>& wall_list() const { return neighbors_.walls; }
    const std::vector<std::uint64_t>& pair_keys() const { return neighbors_.pairs.key; }
    /// The shares of the step's thread ranges (summing to 1), as the load
    /// balance last set them from the threads' measured speeds; one share of 1
    /// on one thread (docs/architecture.md, "Threads").
    std::vector<double> thread_shares() const { return threads_.shares(); }
    /// Whether and when the step gives up its threads for one where they are
    /// slower than one would be, and tries them again (ThreadFallback,
    /// parallel.hpp; docs/performance.md, "Threads on a shared machine"): on
    /// by default. Checked; setting it lifts a fallback in force and starts
    /// the watch afresh. The bits are the same either way.
    void set_thread_fallback(const ThreadFallback& f) { threads_.set_fallback(f); }
    const ThreadFallback& thread_fallback() const { return threads_.fallback(); }
    /// How the step used its threads: asked for and used in the last step,
    /// the steps that ran on more than one, the fallbacks and retries.
    const ThreadUse& thread_use() const { return threads_.use(); }
    /// Store the per-contact forces in every step (on), or only in the steps
    /// at which an observer samples (off, the default: a step whose records
    /// nobody reads does not write them, which saves a measurable share of a
    /// one-thread step: CHANGELOG.md, "Per-contact forces stored only when
    /// read"). contacts() needs them.
    void keep_contact_records(bool on) { keep_records_ = on; }
    bool keeps_contact_records() const { return keep_records_; }

    /// The contact records of the last force evaluation, pairs then walls
    /// (contact/records.hpp, docs/architecture.md): read-only, computed from the
    /// stored per-contact outputs when read. An observer's sample() sees them
    /// with the positions and velocities of the same instant. Not available
    /// between load() or open_orifices() and the next step (no forces yet).
    ContactView<history_size> contacts() const {
        require(!records_stale_, "contacts(): no contact forces since load() or open_orifices(); step first");
        require(records_stored_, "contacts(): step ", clock_.step,
                " stored no per-contact forces: they are stored in the steps at which an observer samples, and "
                "in every step after keep_contact_records(true)");
        return ContactView<history_size>({&neighbors_.pairs, &neighbors_.walls, circles(), store_.circle_body(),
                                          &store_.bodies, store_.circle_keys.data(), &boundary_.segments()});
    }
    template <std::size_t I>
    auto& observer() {
        return std::get<I>(observers_);
    }
    template <std::size_t I>
    const auto& observer() const {
        return std::get<I>(observers_);
    }
    template <class O>
    O& observer() {
        return std::get<O>(observers_);
    }

    /// Index of the body with stable id `id` (linear search: diagnostics only).
    std::size_t index_of(std::int64_t id) const {
        for (std::size_t b = 0; b < store_.bodies.size(); ++b)
            if (store_.bodies.id[b] == id) return b;
        throw error(detail::cat("no body with id ", id));
    }

    double kinetic_energy() const { return diagnostics::kinetic_energy(store_.bodies); }
    double kinetic_energy_per_body() const {
        const Bodies& B = store_.bodies;
        if (B.size() == 0) return 0;
        double m = 0;
        for (double mb : B.mass) m += mb;
        const double mean_mass = m / static_cast<double>(B.size());
        const double g = def_.gravity > 0 ? def_.gravity : 1.0;
        return kinetic_energy() / static_cast<double>(B.size()) / (mean_mass * g);
    }
    double potential_energy() const { return diagnostics::potential_energy(store_.bodies, def_.gravity); }
    /// Elastic energy of the normal springs of all current contacts (laws that
    /// provide normal_energy); the tangential spring is not included.
    double elastic_energy() const requires requires(const Law l) { l.normal_energy(1.0, 1.0); }
    { return diagnostics::elastic_energy(law_, circles(), neighbors_.pairs, neighbors_.walls, boundary_.segments()); }
    /// Number of touching circle pairs and circle-wall contacts.
    std::pair<std::size_t, std::size_t> contact_counts() const {
        return diagnostics::contact_counts(circles(), neighbors_.pairs, neighbors_.walls, boundary_.segments());
    }
    /// Largest contact time resolution problem: the shortest estimated contact
    /// time of the scene at the check's impact speed [sqrt(d/g)].
    double contact_time_estimate() const { return contact_time_; }
    double max_circle_radius() const { return store_.sizes.max_circle_radius; }
    /// Circle keys are body id * circle_key_stride() + circle number (state.hpp):
    /// 2 for the study's shapes, more for a shape with a kind of 3+ circles.
    int circle_key_stride() const { return store_.key_stride; }
    /// The stable id of the body a circle key belongs to.
    std::int64_t body_of_key(std::int64_t circle_key) const { return circle_key / store_.key_stride; }

    /// History of the contact between the circles with stable keys ka and kb
    /// (zeros when the pair is not listed), in the sense of the circle with the
    /// smaller key relative to the other one.
    std::array<double, history_size> pair_history(std::int64_t ka, std::int64_t kb) const {
        return neighbors_.history_of(pair_key(ka, kb));
    }

    /// Forces a neighbour-list rebuild at the next step (tests, after editing state).
    /// The energy guard starts again from the state at that rebuild.
    void request_rebuild() {
        neighbors_.needs_rebuild = true;
        energy_guard_.reset();
    }
    /// The energy guard's reference (detail/guard.hpp): diagnostics and tests.
    const detail::EnergyGuard& energy_guard() const { return energy_guard_; }

    // ---- checkpoints ----------------------------------------------------------
    // Binary, native endianness, the same build: everything the next step reads
    // (io/simulation_payload.hpp: the layout; io/checkpoint.hpp: the file), so
    // that save, load and continue gives the same bits as running straight
    // through (docs/pitfalls.md: LAMMPS #3022, #2424).

    /// FNV-1a 64 hash of the whole state as save() writes it (bodies, circles,
    /// contact lists with their histories, clock, events, generator): equal
    /// hashes mean equal checkpoints. For determinism checks (1 vs N threads,
    /// resumed vs uninterrupted runs).
    std::uint64_t state_hash() const { return io::fnv1a64(write_payload()); }

    void save(const std::string& path) const { io::write_checkpoint(path, write_payload()); }

    /// Loads a checkpoint written by save() of the same scene, replacing the
    /// whole state. The file's checksum, scene (shape, law and boundary names
    /// and parameters, dt, gravity, skin) and every size and index are checked
    /// before anything changes: a failed load throws grainflow::error and leaves
    /// this simulation exactly as it was. A checkpoint saved with the orifices
    /// closed is checked against the closed walls (so one settled bed serves
    /// several orifice widths); one saved open, against the open walls.
    /// The observers are reset to their state at construction and given the
    /// checkpoint's discharge events, so nothing is counted twice.
    void load(const std::string& path) {
        static_assert(std::is_copy_constructible_v<Simulation> && (std::is_copy_assignable_v<Observers> && ...),
                      "load() reads into a copy and resets the observers: the policies and observers must be copyable");
        const std::string file = io::read_checkpoint_file(path);
        const std::string_view payload = io::check_file(file, path);
        Simulation next(*this);
        io::Reader r{payload.data(), payload.size(), path, file[7] - '0'};
        next.read_payload(r);
        require(r.left == 0, "checkpoint '", path, "' is corrupt: ", r.left, " bytes after the state");
        *this = std::move(next);
        records_stale_ = true;  // the per-contact outputs are not in the file
        energy_guard_.reset();  // the loaded state's energy is the guard's new reference
    }

private:
    // ---- setup ------------------------------------------------------------------

    /// The initial bodies checked (kinds, values, the shape's geometry, sizes,
    /// inside the walls: simulation/scene_checks.hpp), then stored.
    void add_bodies(std::span<const BodyInit> init) {
        detail::check_body_inits(shape_, init);
        detail::set_checked_geometry(shape_, store_);
        detail::check_capacity<Shape>(store_, init);
        detail::check_bodies_inside(shape_, boundary_, store_, init);
        store_.set_bodies(init);
        sizes_changed();
    }

    /// After the bodies are set or loaded: the silos' escape tolerance follows
    /// the largest body present (boundary.hpp, EscapeSlack).
    void sizes_changed() { boundary::set_largest_bounding_radius(boundary_, store_.sizes.max_bounding_radius); }

    // ---- the step's phases -------------------------------------------------------------

    /// One step on the team's threads (the caller's alone on one thread), in
    /// phases that each thread runs on its ranges (ThreadPlan), with a barrier
    /// between them; serial work (a rebuild, the deferred scatter sides) runs
    /// on thread 0 in between. What a phase reads of another range's elements
    /// was written before the barrier that precedes it.
    void step_phases(const detail::Team& team) {
        const double skin_limit2 = NeighborManager<history_size>::skin_check_limit2(def_.skin);
        // read before the first barrier: the serial section changes them
        const bool must_rebuild = neighbors_.needs_rebuild;
        const bool scatter_stale = threads_.scatter_stale(neighbors_.pairs.size());

        threads_.for_each_range(team, [&](int r) { kick_and_drift(r, team.t, skin_limit2); });
        if constexpr (!one_circle) {
            team.sync();
            if (threads_.any_large() && !team.serial([&] { store_.sync_axes(); })) return;
            threads_.for_each_range(team, [&](int r) { place_circles(r, skin_limit2); });
        }
        team.sync();
        const bool rebuild_now = must_rebuild || threads_.any_moved();
        if ((rebuild_now || scatter_stale) && !team.serial([&] { rebuild_and_split(rebuild_now); })) return;

        const CircleView c = store_.view();
        threads_.timed_ranges(team, [&](int r) { return contact_forces(c, r); });
        team.sync();
        if (!team.serial([&] { contacts_done(); })) return;

        threads_.for_each_range(team, [&](int r) { collect_and_kick(r); });
        // every thread leaves the region together: a thread that waits for
        // another here sleeps after barrier_spin_seconds, where at OpenMP's
        // join it would spin for far longer (libgomp: GOMP_SPINCOUNT), on a
        // core the late thread may need (docs/performance.md, "Threads on a
        // shared machine")
        team.sync();
    }

    /// Phase A on range r: half kick and drift of its bodies; the axes rotated
    /// by the drift angle (Taylor series of sin and cos, exact to round-off
    /// for |dt w| < 0.1; larger angles: the axes from theta, with libm); for
    /// discs the skin check and the circle rows.
    void kick_and_drift(int r, int thread, double skin_limit2) {
        Bodies& B = store_.bodies;
        const auto [lo, hi] = threads_.bodies(r, B.size());
        RangeTally& tally = threads_.tally(r);
        tally.ran_on = thread;
        detail::verlet_half<true>(hi - lo, def_.dt, def_.gravity, B.x.data() + lo, B.y.data() + lo,
                                  B.theta.data() + lo, B.vx.data() + lo, B.vy.data() + lo, B.omega.data() + lo,
                                  B.fx.data() + lo, B.fy.data() + lo, B.torque.data() + lo, B.inv_mass.data() + lo,
                                  B.inv_inertia.data() + lo);
        if constexpr (one_circle) {
            tally.moved = detail::any_moved_beyond(hi - lo, skin_limit2, B.x.data() + lo, B.y.data() + lo,
                                                   neighbors_.ref_x.data() + lo,
                                                   neighbors_.ref_y.data() + lo);  // NaN: true
            forces_.fill_rows(store_.view(), lo, hi);
        } else {
            tally.large = detail::rotate_axes(hi - lo, def_.dt, B.omega.data() + lo, store_.axis_x.data() + lo,
                                              store_.axis_y.data() + lo);
        }
    }

    /// Phase B on range r (multi-circle shapes): its circles placed from their
    /// bodies, their rows, the skin check.
    void place_circles(int r, double skin_limit2) {
        Circles& C = store_.circles;
        const auto [lo, hi] = threads_.circles(r, C.size());
        store_.place_circles(lo, hi);
        forces_.fill_rows(store_.view(), lo, hi);
        threads_.tally(r).moved = detail::any_moved_beyond(hi - lo, skin_limit2, C.x.data() + lo, C.y.data() + lo,
                                                           neighbors_.ref_x.data() + lo, neighbors_.ref_y.data() + lo);
    }

    /// Serial, when a circle moved more than skin/2 or a rebuild was asked
    /// for: the rebuild and the rows of every circle (it reorders them); on
    /// threads (also when the scatter's split is of another list) the split
    /// by the ranges' measured speeds.
    void rebuild_and_split(bool rebuild_now) {
        if (rebuild_now) {
            rebuild();
            forces_.fill_rows(store_.view(), 0, store_.circle_count());  // (the force rows are zero)
        }
        if (threads_.ranges() > 1)
            threads_.make_split(store_.bodies, store_.circle_count(), neighbors_.pairs, neighbors_.walls);
    }

    /// Phase C on range r: its pairs and wall contacts through the law
    /// (ForcePass::contacts); returns its work, pairs + wall contacts.
    double contact_forces(const CircleView& c, int r) {
        const auto [plo, phi] = threads_.pairs(r, neighbors_.pairs.size());
        const auto [wlo, whi] = threads_.walls(r, neighbors_.walls.size());
        detail::SpecialPairs specials = threads_.specials(r);
        forces_.contacts(law_, def_.dt, c, store_.sizes, neighbors_.pairs, neighbors_.walls, boundary_.segments(), plo,
                         phi, wlo, whi, specials);
        return static_cast<double>((phi - plo) + (whi - wlo));
    }

    /// Serial, after phase C: the deferred scatter sides in list order; the
    /// contact records of this force evaluation.
    void contacts_done() {
        if (threads_.ranges() > 1) threads_.scatter_deferred(forces_.forces.data());
        records_stale_ = false;
        records_stored_ = forces_.store_outputs;
    }

    /// Phase D on range r: the walls' scatter onto its own circles, after all
    /// of their pair terms (the serial order); the force rows to the circles;
    /// forces reduced to the bodies (ForcePass::collect), the second half
    /// kick, the bodies that left the silo counted (discharge_and_reinsert, in
    /// a step with some, finds them again in body order).
    void collect_and_kick(int r) {
        Bodies& B = store_.bodies;
        const auto [lo, hi] = threads_.bodies(r, B.size());
        const auto [wlo, whi] = threads_.walls(r, neighbors_.walls.size());
        const auto [clo, chi] = threads_.circles(r, store_.circle_count());
        forces_.collect(store_, neighbors_.walls, wlo, whi, clo, chi, lo, hi);
        detail::verlet_half<false>(hi - lo, def_.dt, def_.gravity, nullptr, nullptr, nullptr, B.vx.data() + lo,
                                   B.vy.data() + lo, B.omega.data() + lo, B.fx.data() + lo, B.fy.data() + lo,
                                   B.torque.data() + lo, B.inv_mass.data() + lo, B.inv_inertia.data() + lo);
        long out = 0;  // the bodies that left: discharge_and_reinsert's test
        if constexpr (Boundary::has_exits) {
            if (boundary_.is_open())
                for (std::size_t b = lo; b < hi; ++b) out += body_left(boundary_, store_, b) ? 1 : 0;
        }
        threads_.tally(r).exits = out;
    }

    /// Forces and torques of the current state on one thread (setup: the step
    /// computes them in its phases, by the same ForcePass); `history_dt` is
    /// the time over which the laws advance the contact histories (dt in a
    /// step, 0 at setup).
    void compute_forces(double history_dt) {
        const CircleView c = store_.view();
        forces_.size_for(c.n);
        forces_.fill_rows(c, 0, c.n);
        forces_.store_outputs = true;  // the records of the initial forces
        detail::SpecialPairs no_specials{};
        forces_.contacts(law_, history_dt, c, store_.sizes, neighbors_.pairs, neighbors_.walls, boundary_.segments(), 0,
                         neighbors_.pairs.size(), 0, neighbors_.walls.size(), no_specials);
        forces_.collect(store_, neighbors_.walls, 0, neighbors_.walls.size(), 0, c.n, 0, store_.bodies.size());
        records_stored_ = true;
        records_stale_ = false;
    }

    // ---- neighbour lists and the guard ------------------------------------------------

    /// The guard (detail/guard_checks.hpp), then the lists made again
    /// (NeighborManager): the live histories kept by key, the bodies sorted
    /// along the grid and their circles placed, the lists built, the histories
    /// carried over.
    void rebuild() {
        check_state();
        neighbors_.keep_live_histories();
        if constexpr (!one_circle) store_.sync_axes();
        if (def_.sort_bodies) store_.spatial_sort(neighbors_.grid, 2 * store_.sizes.max_bounding_radius + def_.skin);
        if constexpr (!one_circle) store_.update_circles();
        neighbors_.build(store_.view(), store_.circle_body(), store_.circle_keys.data(), store_.key_stride,
                         store_.sizes.max_circle_radius, def_.skin, boundary_.segments(), store_.sizes.uniform);
        threads_.invalidate_scatter();  // the scatter's split is of a list: made again at the next forces
    }

    /// What the guard reads, naming `step` and `time` in its messages.
    detail::GuardScene<Law, history_size> guard_scene(std::int64_t step, double time) const {
        // clang-format off
        return {def_, law_, store_.bodies, store_.view(), store_.circle_body(), neighbors_.pairs, neighbors_.walls,
                boundary_.segments(), Boundary::name, boundary_.container().height(), contact_time_,
                store_.sizes.max_circle_radius, step, time, records_stale_};
        // clang-format on
    }

    /// The guard at every rebuild, inside the step (its messages name the step
    /// in progress and its end time): positions finite and inside the walls,
    /// overlaps, motion per step; the energy at the end of the step.
    void check_state() {
        const std::int64_t step = clock_.step + 1;
        const auto scene = guard_scene(step, clock_.time_at(step, def_.dt));
        detail::check_state(scene, boundary_);
        detail::check_overlaps(scene);
        detail::check_motion(scene);
        energy_check_due_ = true;  // at the end of this step (guard_energy)
    }
    void guard_energy() {
        energy_check_due_ = false;
        detail::check_energy(guard_scene(clock_.step, clock_.time), energy_guard_);
    }

    // ---- discharge and reinsertion -------------------------------------------------

    void discharge_and_reinsert() {
        auto notify = [&](const DischargeEvent& e) { detail::notify_discharge(observers_, e); };
        if (!discharge_.discharge_and_reinsert(boundary_, store_, reinserter_, clock_.time, clock_.step, def_.gravity,
                                               neighbors_.erased_ids, energy_guard_, notify))
            return;
        if constexpr (!one_circle) store_.update_circles();
        neighbors_.needs_rebuild = true;  // the reinserted bodies' new neighbours must be listed before they move
    }

    // ---- checkpoint I/O -------------------------------------------------------------

    /// The state a checkpoint holds (io/simulation_payload.hpp, with the payload's layout).
    std::string write_payload() const {
        return io::write_payload(def_, shape_, law_, boundary_, clock_, reinserter_, store_, neighbors_,
                                 discharge_.events);
    }
    /// A checkpoint's state read into this object, a copy of the simulation
    /// being loaded (load() commits it only if all of it passes); the thread
    /// split made afresh, the observers reset to their state at construction
    /// and given the checkpoint's events.
    void read_payload(io::Reader& r) {
        io::read_payload(r, def_, shape_, law_, boundary_, clock_, reinserter_, store_, neighbors_, discharge_.events);
        sizes_changed();
        threads_.invalidate_scatter();  // the scatter's split is made for the loaded list at the next forces
        threads_.clear();               // and the step's split, from equal shares
        contact_time_ = detail::check_time_step(law_, def_, store_, boundary_.container());
        // observers as constructed, then the checkpoint's events: none counted twice
        observers_ = initial_observers_;
        for (const DischargeEvent& e : discharge_.events) detail::notify_discharge(observers_, e);
    }

    // ---- data ------------------------------------------------------------------------
    SimulationDef def_;
    Shape shape_;
    Law law_;
    Boundary boundary_;
    std::tuple<Observers...> observers_;
    std::tuple<Observers...> initial_observers_;  ///< as constructed: load() resets to them
    Reinserter reinserter_;                       ///< reinsertion on top: its parameters, stream and band

    BodyStore<one_circle> store_;
    NeighborManager<history_size> neighbors_;
    ForcePass forces_;
    ThreadPlan threads_;
    Clock clock_;
    Discharge discharge_;
    detail::EnergyGuard energy_guard_;  ///< the guard's energy reference (not in checkpoints: load() resets it)
    double contact_time_ = 0;           ///< the shortest estimated contact time (the time-step check)
    bool records_stale_ = true;         ///< no force evaluation since load() or open_orifices() (contacts())
    bool keep_records_ = false;         ///< store the per-contact outputs in every step (keep_contact_records)
    bool records_stored_ = false;       ///< the last force evaluation stored them (contacts())
    bool energy_check_due_ = false;     ///< a rebuild ran in this step: check the energy at its end
};

}  // namespace grainflow
