#pragma once
// Simulation<Shape, Law, Boundary, Observers...>: the step, composed at compile
// time from the policies (docs/architecture.md).
//
// One step (velocity Verlet, docs/physics.md, "Time integration"):
//   1. half kick (gravity in the kick) and drift of the bodies;
//   2. circle positions and velocities from the bodies (not for shape::Disc);
//   3. neighbour lists rebuilt if some circle moved more than skin/2 since the
//      last build (then: guard checks, spatial sort, history carried over);
//   4. forces: the pair loop (two phases: compute every contact into per-contact
//      arrays, then scatter), then the wall contacts, with the same kernel;
//   5. circle forces reduced onto bodies (not for shape::Disc); second half kick;
//   6. observers that are due sample the state: positions, velocities and
//      contact records of one instant (the forces were computed at these
//      positions; nothing has moved since);
//   7. boundary after-step: bodies that left are recorded and reinserted on top.
// Forces are computed exactly once per step.
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <numbers>
#include <span>
#include <sstream>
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
#include "detail/step_kernels.hpp"
#include "detail/circle_rows.hpp"
#include "error.hpp"
#include "io/atomic_file.hpp"
#include "io/checkpoint.hpp"
#include "neighbor/verlet_list.hpp"
#include "observe/observer.hpp"
#include "parallel.hpp"
#include "random.hpp"
#include "reinsertion.hpp"
#include "shape/shape.hpp"
#include "state.hpp"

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
    /// Most bodies a scene holds: 2^30, so that the circles have int32 indices;
    /// and bodies x circle_key_stride() at most 2^32, so that circle keys fit
    /// the 32-bit halves of a pair key (2^28 bodies of 9 to 16 circles).
    static constexpr std::size_t max_bodies = std::size_t{1} << 30;
    static constexpr std::size_t max_circle_keys = std::size_t{1} << 32;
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
        validate_def();
        law_.validate();
        validate_observers();
        add_bodies(bodies);
        boundary_.validate(2 * max_circle_radius_);
        validate_segments();
        check_time_step();
        rebuild();
        check_initial_overlaps();
        // the forces of the initial state; the histories (all zero) are not
        // advanced: history dt = 0, as LAMMPS skips the shear update at setup
        compute_forces(0.0);
    }

    // ---- running -------------------------------------------------------------

    void step() {
        // T threads when every range gets detail::min_per_thread circles; one
        // after a fallback (watch_threads)
        const int asked = detail::threads_for(circle_count());
        const int T = watch_.capped ? 1 : asked;
        if (split_.ranges != T) reset_split(T);
        size_buffers();
        store_outputs_ = keep_records_ || sampling_due(step_ + 1);
        detail::run_team(T, [&](const detail::Team& team) { step_phases(team); });
        ++step_;
        time_ = time_origin_ + static_cast<double>(step_ - step_origin_) * def_.dt;
        watch_threads(asked, T);
        if (energy_check_due_) guard_energy();  // after a rebuild: at the step's end, where x, v and F agree
        // observers before the after-step: reinsertion moves bodies, and what
        // an observer sees (bodies, contacts()) must be of the force instant
        sample_observers();
        if constexpr (Boundary::has_exits) {
            if (boundary_.is_open()) {
                long left = 0;
                for (const auto& t : tally_) left += t.exits;
                if (left != 0) discharge_and_reinsert();
            }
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
        const std::int64_t start = step_;
        const double t_min = time_ + min_time, t_end = time_ + max_time;
        do {
            if (time_ >= t_end)
                throw error(detail::cat("bed did not settle within max_time = ", max_time,
                                        ": kinetic energy per body is ", kinetic_energy_per_body(),
                                        " M g d, threshold ", threshold));
            run(check_every);
        } while (time_ < t_min || kinetic_energy_per_body() >= threshold);
        return step_ - start;
    }

    /// Opens the orifices: the orifice segments are removed, the reinsertion
    /// band is fixed above the current bed, and the clock restarts: time() and
    /// step_count() are 0 at the opening (t = 0 of the discharge).
    void open_orifices() {
        require(!boundary_.is_open(), "the orifices are already open");
        boundary_.open();
        time_ = 0;
        step_ = 0;
        time_origin_ = 0;
        step_origin_ = 0;
        reinserter_.fix_band(bodies_, boundary_.container());
        needs_rebuild_ = true;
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
            check_time_step();
        } catch (...) {
            def_.dt = old;  // a rejected step changes nothing
            throw;
        }
        time_origin_ = time_;
        step_origin_ = step_;
    }

    /// Reinsertion parameters (reinsertion.hpp), checked.
    void set_reinsertion(const ReinsertionDef& r) { reinserter_.set_def(r); }

    // ---- reading the state ----------------------------------------------------

    const SimulationDef& def() const { return def_; }
    const Shape& shape() const { return shape_; }
    const Law& law() const { return law_; }
    const Boundary& boundary() const { return boundary_; }
    const Bodies& bodies() const { return bodies_; }
    /// The circles the force loops see (for shape::Disc: the bodies themselves).
    CircleView circles() const { return const_cast<Simulation*>(this)->circle_view(); }
    /// Dense index of the body circle c belongs to (c itself for shape::Disc).
    /// circles() gives each circle centre's own velocity, v + omega x (centre -
    /// body centre of mass), and the body's spin.
    std::size_t body_of_circle(std::size_t c) const {
        if constexpr (one_circle)
            return c;
        else
            return static_cast<std::size_t>(circles_.body[c]);
    }
    std::size_t size() const { return bodies_.size(); }
    double time() const { return time_; }
    std::int64_t step_count() const { return step_; }
    std::int64_t rebuild_count() const { return rebuilds_; }
    const std::vector<DischargeEvent>& discharges() const { return discharges_; }
    double reinsertion_band_bottom() const { return reinserter_.band_bottom(); }
    /// The pair list as the step holds it. Its outputs (out_fx, out_fy,
    /// out_nxft) are of the last step only if that step stored its records
    /// (an observer sampled, or keep_contact_records(true)); contacts() checks
    /// this, a direct read does not.
    const neighbor::ContactList<history_size>& pair_list() const { return pairs_; }
    const neighbor::ContactList<history_size>& wall_list() const { return walls_; }
    const std::vector<std::uint64_t>& pair_keys() const { return pairs_.key; }
    /// The shares of the step's thread ranges (summing to 1), as the load
    /// balance last set them from the threads' measured speeds; one share of 1
    /// on one thread (docs/architecture.md, "Threads").
    std::vector<double> thread_shares() const {
        std::vector<double> w = split_.weight;
        const double sum = split_weight_sum();
        for (double& x : w) x /= sum;
        return w;
    }
    /// Whether and when the step gives up its threads for one where they are
    /// slower than one would be, and tries them again (ThreadFallback,
    /// parallel.hpp; docs/performance.md, "Threads on a shared machine"): on
    /// by default. Checked; setting it lifts a fallback in force and starts
    /// the watch afresh. The bits are the same either way.
    void set_thread_fallback(const ThreadFallback& f) {
        require_positive("thread fallback period_seconds", f.period_seconds);
        require(f.periods >= 1, "thread fallback periods must be >= 1, got ", f.periods);
        require_positive("thread fallback ratio", f.ratio);
        require_non_negative("thread fallback retry_seconds", f.retry_seconds);
        fallback_ = f;
        watch_ = ThreadWatch{};
    }
    const ThreadFallback& thread_fallback() const { return fallback_; }
    /// How the step used its threads: asked for and used in the last step,
    /// the steps that ran on more than one, the fallbacks and retries.
    const ThreadUse& thread_use() const { return use_; }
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
        require(records_stored_, "contacts(): step ", step_,
                " stored no per-contact forces: they are stored in the steps at which an observer samples, and "
                "in every step after keep_contact_records(true)");
        const index_t* body = nullptr;
        if constexpr (!one_circle) body = circles_.body.data();
        return ContactView<history_size>({&pairs_, &walls_, circles(), body, &bodies_, ckey_.data(),
                                          &boundary_.segments()});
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
        for (std::size_t b = 0; b < bodies_.size(); ++b)
            if (bodies_.id[b] == id) return b;
        throw error(detail::cat("no body with id ", id));
    }

    double kinetic_energy() const {
        double e = 0;
        for (std::size_t b = 0; b < bodies_.size(); ++b)
            e += 0.5 * bodies_.mass[b] * (bodies_.vx[b] * bodies_.vx[b] + bodies_.vy[b] * bodies_.vy[b]) +
                 0.5 * bodies_.inertia[b] * bodies_.omega[b] * bodies_.omega[b];
        return e;
    }
    double kinetic_energy_per_body() const {
        if (bodies_.size() == 0) return 0;
        double m = 0;
        for (double mb : bodies_.mass) m += mb;
        const double mean_mass = m / static_cast<double>(bodies_.size());
        const double g = def_.gravity > 0 ? def_.gravity : 1.0;
        return kinetic_energy() / static_cast<double>(bodies_.size()) / (mean_mass * g);
    }
    double potential_energy() const {
        double e = 0;
        for (std::size_t b = 0; b < bodies_.size(); ++b) e += bodies_.mass[b] * def_.gravity * bodies_.y[b];
        return e;
    }
    /// Elastic energy of the normal springs of all current contacts (laws that
    /// provide normal_energy); the tangential spring is not included.
    double elastic_energy() const requires requires(const Law l) { l.normal_energy(1.0, 1.0); }
    {
        const CircleView c = circles();
        double e = 0;
        for (std::size_t k = 0; k < pairs_.size(); ++k) {
            const auto i = static_cast<std::size_t>(pairs_.a[k]), j = static_cast<std::size_t>(pairs_.b[k]);
            const double d = c.radius[i] + c.radius[j] - std::hypot(c.x[i] - c.x[j], c.y[i] - c.y[j]);
            if (d > 0) e += law_.normal_energy(d, c.radius[i] * c.radius[j] / (c.radius[i] + c.radius[j]));
        }
        const auto& segs = boundary_.segments();
        for (std::size_t k = 0; k < walls_.size(); ++k) {
            const auto i = static_cast<std::size_t>(walls_.a[k]);
            const double dist =
                std::sqrt(geometry::distance2(segs[static_cast<std::size_t>(walls_.b[k])], c.x[i], c.y[i]));
            const double d = c.radius[i] - dist;
            if (d > 0) e += law_.normal_energy(d, c.radius[i]);
        }
        return e;
    }
    /// Number of touching circle pairs and circle-wall contacts.
    std::pair<std::size_t, std::size_t> contact_counts() const {
        const CircleView c = circles();
        std::size_t np = 0, nw = 0;
        for (std::size_t k = 0; k < pairs_.size(); ++k) {
            const auto i = static_cast<std::size_t>(pairs_.a[k]), j = static_cast<std::size_t>(pairs_.b[k]);
            const double rs = c.radius[i] + c.radius[j];
            const double dx = c.x[i] - c.x[j], dy = c.y[i] - c.y[j];
            if (dx * dx + dy * dy < rs * rs) ++np;
        }
        const auto& segs = boundary_.segments();
        for (std::size_t k = 0; k < walls_.size(); ++k) {
            const auto i = static_cast<std::size_t>(walls_.a[k]);
            if (geometry::distance2(segs[static_cast<std::size_t>(walls_.b[k])], c.x[i], c.y[i]) <
                c.radius[i] * c.radius[i])
                ++nw;
        }
        return {np, nw};
    }
    /// Largest contact time resolution problem: the shortest estimated contact
    /// time of the scene at the check's impact speed [sqrt(d/g)].
    double contact_time_estimate() const { return contact_time_; }
    double max_circle_radius() const { return max_circle_radius_; }
    /// Circle keys are body id * circle_key_stride() + circle number (state.hpp):
    /// 2 for the study's shapes, more for a shape with a kind of 3+ circles.
    int circle_key_stride() const { return key_stride_; }
    /// The stable id of the body a circle key belongs to.
    std::int64_t body_of_key(std::int64_t circle_key) const { return circle_key / key_stride_; }

    /// History of the contact between the circles with stable keys ka and kb
    /// (zeros when the pair is not listed), in the sense of the circle with the
    /// smaller key relative to the other one.
    std::array<double, history_size> pair_history(std::int64_t ka, std::int64_t kb) const {
        std::array<double, history_size> h{};
        const std::uint64_t key = pair_key(ka, kb);
        for (std::size_t k = 0; k < pairs_.size(); ++k)
            if (pairs_.key[k] == key)
                for (int q = 0; q < history_size; ++q)
                    h[static_cast<std::size_t>(q)] = pairs_.history[static_cast<std::size_t>(q)][k];
        return h;
    }

    /// Forces a neighbour-list rebuild at the next step (tests, after editing state).
    /// The energy guard starts again from the state at that rebuild.
    void request_rebuild() {
        needs_rebuild_ = true;
        energy_guard_.reset();
    }
    /// The energy guard's reference (detail/guard.hpp): diagnostics and tests.
    const detail::EnergyGuard& energy_guard() const { return energy_guard_; }

    // ---- checkpoints ----------------------------------------------------------
    // Binary, native endianness, the same build: everything the next step reads,
    // including the contact lists with their histories and the reference
    // positions of the skin check, so that save, load and continue gives the
    // same bits as running straight through (docs/pitfalls.md: LAMMPS #3022, #2424).
    //
    // File (format 5): "GRAINFL5", the payload's size in bytes (uint64), its
    // FNV-1a 64 checksum (uint64), the payload. The payload starts with the
    // scene: shape, law and boundary names, history size, the orifices' state,
    // and the named scene parameters (dt, gravity, skin, the shape's geometry
    // per kind, the law's parameters, the container and the wall segments at
    // the time of saving), then the state. Format 4 differs only in the wall
    // contact keys (circle key * 8 + wall id) and is read, its keys converted;
    // formats 2 and 3 are not read.

    /// FNV-1a 64 hash of the whole state as save() writes it (bodies, circles,
    /// contact lists with their histories, clock, events, generator): equal
    /// hashes mean equal checkpoints. For determinism checks (1 vs N threads,
    /// resumed vs uninterrupted runs).
    std::uint64_t state_hash() const { return io::fnv1a64(write_payload()); }

    void save(const std::string& path) const {
        const std::string payload = write_payload();
        std::ostringstream os(std::ios::binary);
        os.write(io::magic, sizeof io::magic);
        io::put(os, static_cast<std::uint64_t>(payload.size()));
        io::put(os, io::fnv1a64(payload));
        os.write(payload.data(), static_cast<std::streamsize>(payload.size()));
        io::write_file_atomic(path, os.str());  // whole or absent: temporary name, then rename
    }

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
        std::ifstream is(path, std::ios::binary | std::ios::ate);
        require(static_cast<bool>(is), "cannot open checkpoint file '", path, "'");
        const std::streamoff size = is.tellg();
        require(size >= 0, "cannot read checkpoint file '", path, "'");
        std::string file(static_cast<std::size_t>(size), '\0');
        is.seekg(0);
        is.read(file.data(), static_cast<std::streamsize>(file.size()));
        require(static_cast<bool>(is), "reading checkpoint file '", path, "' failed");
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

    void validate_def() const {
        require_positive("time step dt", def_.dt);
        require_non_negative("gravity", def_.gravity);
        require_positive("skin", def_.skin);
        require_non_negative("impact_speed", def_.impact_speed);
        require_positive("min_steps_per_contact", def_.min_steps_per_contact);
        require_in_range("max_initial_overlap", def_.max_initial_overlap, 0.0, 1.0);
        require(def_.max_overlap > 0, "max_overlap must be > 0 (inf: no overlap guard), got ", def_.max_overlap);
        require(def_.energy_tolerance > 0, "energy_tolerance must be > 0 (inf: no energy guard), got ",
                def_.energy_tolerance);
    }

    /// Every observer that samples says how often, with a positive step count
    /// (sample_observers takes the step count modulo it).
    void validate_observers() const {
        std::size_t index = 0;
        std::apply([&](const auto&... obs) { (check_sample_every(obs, index++), ...); }, observers_);
    }
    template <class O>
    static void check_sample_every(const O& o, std::size_t index) {
        if constexpr (observe::HasSampleHook<O, Simulation>) {
            const auto every = static_cast<std::int64_t>(o.sample_every());
            require(every > 0, "observer ", index, ": sample_every() must be > 0, got ", every);
        }
    }

    /// Every wall segment, before and after the orifices open: finite ends,
    /// non-zero length, a wall id that fits the wall contact key.
    void validate_segments() const {
        auto check = [](const std::vector<geometry::Segment>& segs, std::string_view state) {
            for (std::size_t s = 0; s < segs.size(); ++s) segs[s].validate(static_cast<int>(s), state);
        };
        check(boundary_.segments(), boundary_.is_open() ? "(orifices open)" : "");
        if constexpr (std::is_copy_constructible_v<Boundary>) {
            if (!boundary_.is_open()) {
                Boundary opened = boundary_;
                opened.open();
                check(opened.segments(), "(orifices open)");
            }
        }
    }

    /// O(N) over the pair list just built (it holds every pair closer than
    /// R_a + R_b + skin): no two circles of different bodies overlap by more
    /// than max_initial_overlap of the smaller radius, none are coincident
    /// (which would divide by zero in the first force evaluation).
    void check_initial_overlaps() const {
        const CircleView c = circles();
        const double tol = def_.max_initial_overlap;
        std::size_t bad = 0, first = 0;  // first: the worst (coincident, else the largest relative overlap)
        double worst = 0;
        for (std::size_t k = 0; k < pairs_.size(); ++k) {
            const auto i = static_cast<std::size_t>(pairs_.a[k]), j = static_cast<std::size_t>(pairs_.b[k]);
            const double dx = c.x[i] - c.x[j], dy = c.y[i] - c.y[j], rs = c.radius[i] + c.radius[j];
            const double d2 = dx * dx + dy * dy;
            if (d2 >= rs * rs) continue;
            const double rel = d2 == 0 ? std::numeric_limits<double>::infinity()
                                       : (rs - std::sqrt(d2)) / std::min(c.radius[i], c.radius[j]);
            if (rel > tol) {
                if (bad == 0 || rel > worst) {
                    first = k;
                    worst = rel;
                }
                ++bad;
            }
        }
        if (bad == 0) return;
        const auto i = static_cast<std::size_t>(pairs_.a[first]), j = static_cast<std::size_t>(pairs_.b[first]);
        auto body_of = [&](std::size_t ci) {
            return bodies_.id[one_circle ? ci : static_cast<std::size_t>(circles_.body[ci])];
        };
        auto circle = [&](std::size_t ci) {
            return detail::cat("circle ", ckey_[ci] - key_stride_ * body_of(ci), " of body ", body_of(ci), " (radius ",
                               c.radius[ci], ", centre (", c.x[ci], ", ", c.y[ci], "))");
        };
        const double dx = c.x[i] - c.x[j], dy = c.y[i] - c.y[j];
        const double overlap = c.radius[i] + c.radius[j] - std::sqrt(dx * dx + dy * dy);
        const std::string more = bad > 1 ? detail::cat("; ", bad, " pairs of circles in all") : std::string();
        if (dx == 0 && dy == 0)
            throw error(detail::cat("initial bodies ", body_of(i), " and ", body_of(j),
                                    " have coincident circle centres: ", circle(i), " and ", circle(j), more));
        throw error(detail::cat("initial bodies ", body_of(i), " and ", body_of(j), " overlap by ", overlap, " d, ",
                                overlap / std::min(c.radius[i], c.radius[j]),
                                " of the smaller radius (max_initial_overlap = ", tol, "): ", circle(i), " and ",
                                circle(j), more));
    }

    void add_bodies(std::span<const BodyInit> init) {
        require(!init.empty(), "a simulation needs at least one body");
        const std::size_t n = init.size();
        // circle indices are int32 (checked again with the circles' count below)
        require(n <= max_bodies, "a simulation holds at most ", max_bodies, " bodies (32-bit circle indices), got ", n);
        const boundary::Rect box = boundary_.container();
        for (std::size_t b = 0; b < n; ++b) {
            const BodyInit& s = init[b];
            auto q = [&](const char* what) { return detail::cat("body ", b, ' ', what); };
            require(static_cast<int>(s.kind) >= 0 && static_cast<int>(s.kind) < max_kinds, "body ", b,
                    " has kind ", static_cast<int>(s.kind), ", outside [0, ", max_kinds, ")");
            require(shape_.accepts(s.kind), "body ", b, " is a ", kind_name(s.kind), ", which shape::", Shape::name,
                    " does not hold");
            require_finite(q("x"), s.x);
            require_finite(q("y"), s.y);
            require_finite(q("theta"), s.theta);
            require_finite(q("vx"), s.vx);
            require_finite(q("vy"), s.vy);
            require_finite(q("omega"), s.omega);
            require_in_range(q("scale"), s.scale, 0.1, 10.0);
            require(one_circle || s.scale == 1.0, "body ", b, " has scale ", s.scale, ", but shape::", Shape::name,
                    " has bodies of several circles: scales other than 1 (polydisperse bodies) need a one-circle "
                    "shape such as shape::Disc");
        }
        set_geometry();
        {
            std::size_t nc = 0;
            for (const BodyInit& s : init) nc += static_cast<std::size_t>(geometry_[kind_index(s.kind)].n_circles);
            require(nc <= static_cast<std::size_t>(std::numeric_limits<index_t>::max()) &&
                        n * static_cast<std::size_t>(key_stride_) <= max_circle_keys,
                    "a simulation holds at most 2^31 circles and 2^32 / ", key_stride_,
                    " bodies of shape::", Shape::name, " (32-bit circle indices and keys); got ", n, " bodies of ", nc,
                    " circles");
        }
        bodies_.resize(n);
        ux_.resize(n);
        uy_.resize(n);
        for (std::size_t b = 0; b < n; ++b) {
            const BodyInit& s = init[b];
            const BodyGeometry& g = geometry_[kind_index(s.kind)];
            bodies_.x[b] = s.x;
            bodies_.y[b] = s.y;
            bodies_.theta[b] = s.theta;
            bodies_.vx[b] = s.vx;
            bodies_.vy[b] = s.vy;
            bodies_.omega[b] = s.omega;
            // scale 1 multiplies by 1: the bits of an unscaled body are its kind's
            const double sc = s.scale, mass = g.mass * (sc * sc), inertia = g.inertia * ((sc * sc) * (sc * sc));
            bodies_.mass[b] = mass;
            bodies_.inv_mass[b] = 1.0 / mass;
            bodies_.inertia[b] = inertia;
            bodies_.inv_inertia[b] = 1.0 / inertia;
            bodies_.radius[b] = base_radius(g) * sc;
            bodies_.kind[b] = static_cast<std::int8_t>(s.kind);
            bodies_.id[b] = static_cast<std::int64_t>(b);
            // every circle must lie inside the container (overlapping a wall by
            // less than a tenth of its radius, as a settled body does)
            for (int c = 0; c < g.n_circles; ++c) {
                const double ct = std::cos(s.theta), st = std::sin(s.theta);
                const auto cc = static_cast<std::size_t>(c);
                const double cx = s.x + ct * g.offset_x[cc] - st * g.offset_y[cc];
                const double cy = s.y + st * g.offset_x[cc] + ct * g.offset_y[cc];
                const double r = 0.9 * g.radius[cc] * s.scale;  // a resting body overlaps a wall slightly
                require(cx - r >= box.x_min && cx + r <= box.x_max && cy - r >= box.y_min && cy + r <= box.y_max,
                        "body ", b, " (", kind_name(s.kind), " at x = ", s.x, ", y = ", s.y,
                        ") is outside the container [", box.x_min, ", ", box.x_max, "] x [", box.y_min, ", ", box.y_max,
                        "]");
                // boundaries whose walls are not the container's sides (the hopper's
                // inclined walls) say whether a point is inside them
                if constexpr (requires(const Boundary bd) { bd.inside(0.0, 0.0); })
                    require(boundary_.inside(cx, cy), "body ", b, " (", kind_name(s.kind), " at x = ", s.x,
                            ", y = ", s.y, ") has a circle centred at (", cx, ", ", cy, ") outside the walls of ",
                            Boundary::name);
            }
        }
        sync_axes();
        layout_circles();
        set_kind_sizes();
    }

    static std::size_t kind_index(BodyKind k) { return static_cast<std::size_t>(static_cast<int>(k)); }
    std::string kind_name(BodyKind k) const { return shape::kind_name(shape_, k); }

    /// The geometry of every kind the shape accepts, asked once and checked:
    /// 1 to BodyGeometry::max_circles circles of positive radius, positive mass
    /// and inertia, the origin at the circles' centroid (the centre of mass of a
    /// uniform body: a shape whose body frame is not centred would turn about
    /// the wrong point), and a bounding radius that holds every circle (the
    /// neighbour grid and the escape checks rely on it). Sets the key stride.
    void set_geometry() {
        int most = 1;
        bool any = false;
        for (int k = 0; k < max_kinds; ++k) {
            const auto kind = static_cast<BodyKind>(k);
            if (!shape_.accepts(kind)) continue;
            any = true;
            geometry_[static_cast<std::size_t>(k)] = shape_.geometry(kind);
            const BodyGeometry& g = geometry_[static_cast<std::size_t>(k)];
            const std::string n = detail::cat("shape::", Shape::name, ' ', kind_name(kind));
            require(g.n_circles >= 1 && g.n_circles <= BodyGeometry::max_circles, n, " has ", g.n_circles,
                    " circles; a body has 1 to ", BodyGeometry::max_circles);
            require_positive(detail::cat(n, " mass"), g.mass);
            require_positive(detail::cat(n, " moment of inertia"), g.inertia);
            require_positive(detail::cat(n, " bounding radius"), g.bounding_radius);
            double area = 0, cx = 0, cy = 0, reach = 0;
            for (int c = 0; c < g.n_circles; ++c) {
                const auto cc = static_cast<std::size_t>(c);
                require_positive(detail::cat(n, " circle ", c, " radius"), g.radius[cc]);
                require_finite(detail::cat(n, " circle ", c, " offset x"), g.offset_x[cc]);
                require_finite(detail::cat(n, " circle ", c, " offset y"), g.offset_y[cc]);
                const double a = g.radius[cc] * g.radius[cc];
                area += a;
                cx += a * g.offset_x[cc];
                cy += a * g.offset_y[cc];
                reach = std::max(reach, std::hypot(g.offset_x[cc], g.offset_y[cc]) + g.radius[cc]);
            }
            require(std::hypot(cx, cy) / area <= 1e-9 * g.bounding_radius, n, " has its circles' centroid at (",
                    cx / area, ", ", cy / area,
                    ") in its body frame, not at the origin: the origin must be the centre of mass "
                    "(shape::rigid_geometry centres the circles)");
            require(g.bounding_radius >= reach * (1 - 1e-12), n, " has bounding radius ", g.bounding_radius,
                    ", but its circles reach ", reach, " from its centre");
            most = std::max(most, g.n_circles);
        }
        require(any, "shape::", Shape::name, " accepts no kind in [0, ", max_kinds, ")");
        if constexpr (one_circle) {
            for (int k = 0; k < max_kinds; ++k) {
                if (!shape_.accepts(static_cast<BodyKind>(k))) continue;
                const BodyGeometry& g = geometry_[static_cast<std::size_t>(k)];
                require(g.n_circles == 1 && g.offset_x[0] == 0 && g.offset_y[0] == 0, "shape::", Shape::name,
                        " claims one_circle_per_body but its ", kind_name(static_cast<BodyKind>(k)),
                        " is not one centred circle");
            }
        }
        key_stride_ = circle_key_stride_for(most);
    }

    /// The sizes that set the grid (largest circle and body) and the time-step
    /// check count only the kinds present (all accepted kinds in an empty
    /// scene): a Mixture holding only discs then sorts and lists exactly as
    /// shape::Disc does, bit for bit. Called after the bodies are set or loaded;
    /// reinsertion keeps the kinds.
    /// The radius column of a body of this kind at scale 1: its circle (one-circle
    /// shapes) or its bounding radius. A body of scale s has s times it.
    static double base_radius(const BodyGeometry& g) { return one_circle ? g.radius[0] : g.bounding_radius; }

    void set_kind_sizes() {
        const std::size_t n = bodies_.size();
        for (int k = 0; k < max_kinds; ++k) present_[static_cast<std::size_t>(k)] = n == 0;
        for (std::size_t b = 0; b < n; ++b) present_[static_cast<std::size_t>(bodies_.kind[b])] = true;
        // the range of body scales per kind (polydisperse discs; 1 and 1 otherwise)
        // and whether every body has exactly its kind's size and mass
        scaled_ = false;
        for (int k = 0; k < max_kinds; ++k) scale_min_[static_cast<std::size_t>(k)] = scale_max_[static_cast<std::size_t>(k)] = 1.0;
        std::array<bool, max_kinds> seen{};
        for (std::size_t b = 0; b < n; ++b) {
            const auto k = static_cast<std::size_t>(bodies_.kind[b]);
            const BodyGeometry& g = geometry_[k];
            const double base = base_radius(g);
            scaled_ = scaled_ || bodies_.radius[b] != base || bodies_.mass[b] != g.mass;
            const double sc = bodies_.radius[b] / base;
            scale_min_[k] = seen[k] ? std::min(scale_min_[k], sc) : sc;
            scale_max_[k] = seen[k] ? std::max(scale_max_[k], sc) : sc;
            seen[k] = true;
        }
        max_circle_radius_ = max_bounding_radius_ = 0;
        max_circles_present_ = 1;
        for (int k = 0; k < max_kinds; ++k) {
            auto& p = present_[static_cast<std::size_t>(k)];
            p = p && shape_.accepts(static_cast<BodyKind>(k));
            if (!p) continue;
            const BodyGeometry& g = geometry_[static_cast<std::size_t>(k)];
            const double smax = scale_max_[static_cast<std::size_t>(k)];
            max_circles_present_ = std::max(max_circles_present_, g.n_circles);
            for (int c = 0; c < g.n_circles; ++c)
                max_circle_radius_ = std::max(max_circle_radius_, g.radius[static_cast<std::size_t>(c)] * smax);
            max_bounding_radius_ = std::max(max_bounding_radius_, g.bounding_radius * smax);
        }
        // the silos' escape tolerance follows the largest body present (boundary.hpp, EscapeSlack)
        if constexpr (requires(Boundary& bd) { bd.set_largest_bounding_radius(1.0); })
            boundary_.set_largest_bounding_radius(max_bounding_radius_);
        // one circle radius and one body mass over all kinds present: the
        // uniform pair kernel (same formulas, so the same bits as per pair)
        uniform_ = !scaled_;  // bodies of their own sizes: R_eff and m_eff per pair
        double r = -1, m = -1;
        for (int k = 0; k < max_kinds; ++k) {
            if (!present_[static_cast<std::size_t>(k)]) continue;
            const BodyGeometry& g = geometry_[static_cast<std::size_t>(k)];
            for (int c = 0; c < g.n_circles; ++c) {
                const double rc = g.radius[static_cast<std::size_t>(c)];
                uniform_ = uniform_ && (r < 0 || rc == r);
                r = rc;
            }
            uniform_ = uniform_ && (m < 0 || g.mass == m);
            m = g.mass;
        }
        uniform_r_ = r;
        uniform_r_eff_ = r * r / (r + r);
        uniform_m_eff_ = m * m / (m + m);
    }

    void check_time_step() {
        // shortest contact time over the kinds' circle pairs and circle-wall contacts
        const boundary::Rect box = boundary_.container();
        const double v =
            def_.impact_speed > 0 ? def_.impact_speed : std::sqrt(2.0 * std::max(def_.gravity, 1e-300) * box.height());
        const double speed = std::max(v, 1e-3);
        double tc = std::numeric_limits<double>::infinity();
        for (int ki = 0; ki < max_kinds; ++ki) {
            if (!present_[static_cast<std::size_t>(ki)]) continue;
            const BodyGeometry& gi = geometry_[static_cast<std::size_t>(ki)];
            for (int kj = 0; kj < max_kinds; ++kj) {
                if (!present_[static_cast<std::size_t>(kj)]) continue;
                const BodyGeometry& gj = geometry_[static_cast<std::size_t>(kj)];
                // every circle of each kind (not the first only), at the smallest and
                // largest body scale of each kind present (polydisperse discs)
                for (double si : {scale_min_[static_cast<std::size_t>(ki)], scale_max_[static_cast<std::size_t>(ki)]})
                    for (double sj : {scale_min_[static_cast<std::size_t>(kj)], scale_max_[static_cast<std::size_t>(kj)]}) {
                        const double mi = gi.mass * (si * si), mj = gj.mass * (sj * sj), m = mi * mj / (mi + mj);
                        for (int ci = 0; ci < gi.n_circles; ++ci)
                            for (int cj = 0; cj < gj.n_circles; ++cj) {
                                const double ra = gi.radius[static_cast<std::size_t>(ci)] * si;
                                const double rb = gj.radius[static_cast<std::size_t>(cj)] * sj;
                                tc = std::min(tc, law_.contact_time(m, ra * rb / (ra + rb), speed));
                            }
                    }
            }
            for (double si : {scale_min_[static_cast<std::size_t>(ki)], scale_max_[static_cast<std::size_t>(ki)]})
                for (int ci = 0; ci < gi.n_circles; ++ci)
                    tc = std::min(tc, law_.contact_time(gi.mass * (si * si),
                                                        gi.radius[static_cast<std::size_t>(ci)] * si, speed));
        }
        contact_time_ = tc;
        const double steps = tc / def_.dt;
        require(steps >= 0.25 * def_.min_steps_per_contact, "time step dt = ", def_.dt,
                " resolves the shortest contact (t_c = ", tc, " at impact speed ", speed, ") with only ", steps,
                " steps; use dt <= ", tc / def_.min_steps_per_contact);
        if (steps < def_.min_steps_per_contact)
            warn(detail::cat("time step dt = ", def_.dt, " resolves the shortest contact (t_c = ", tc,
                             " at impact speed ", speed, ") with ", steps, " steps, fewer than ",
                             def_.min_steps_per_contact));
    }

    /// Circle arrays from the body arrays' kinds (after adding or permuting bodies).
    void layout_circles() {
        Bodies& B = bodies_;
        const std::size_t n = B.size();
        std::size_t nc = 0;
        for (std::size_t b = 0; b < n; ++b) {
            B.first_circle[b] = static_cast<index_t>(nc);
            const int k = geometry_[static_cast<std::size_t>(B.kind[b])].n_circles;
            B.n_circles[b] = static_cast<std::int8_t>(k);
            nc += static_cast<std::size_t>(k);
        }
        if constexpr (one_circle) {
            ckey_.resize(n);
            for (std::size_t b = 0; b < n; ++b) ckey_[b] = circle_key(B.id[b], 0, key_stride_);
        } else {
            circles_.resize(nc);
            ckey_.resize(nc);
            for (std::size_t b = 0; b < n; ++b) {
                const BodyGeometry& g = geometry_[static_cast<std::size_t>(B.kind[b])];
                for (int k = 0; k < g.n_circles; ++k) {
                    const auto c = static_cast<std::size_t>(B.first_circle[b] + k);
                    const auto kk = static_cast<std::size_t>(k);
                    circles_.off_x[c] = g.offset_x[kk];
                    circles_.off_y[c] = g.offset_y[kk];
                    circles_.radius[c] = g.radius[kk];
                    circles_.mass[c] = B.mass[b];
                    circles_.body[c] = static_cast<index_t>(b);
                    circles_.key[c] = circle_key(B.id[b], k, key_stride_);
                    ckey_[c] = circles_.key[c];
                }
            }
            update_circles();
        }
    }

    CircleView circle_view() {
        if constexpr (one_circle) {
            Bodies& B = bodies_;
            return {B.x.data(),    B.y.data(),  B.vx.data(), B.vy.data(),     B.omega.data(), B.radius.data(),
                    B.mass.data(), B.fx.data(), B.fy.data(), B.torque.data(), B.size()};
        } else {
            Circles& C = circles_;
            return {C.x.data(),    C.y.data(),  C.vx.data(), C.vy.data(),     C.omega.data(), C.radius.data(),
                    C.mass.data(), C.fx.data(), C.fy.data(), C.torque.data(), C.size()};
        }
    }

    // ---- orientation and circles (multi-circle shapes only) ----------------------

    /// Body axes (cos theta, sin theta) recomputed from theta (setup, rebuilds).
    void sync_axes() {
        for (std::size_t b = 0; b < bodies_.size(); ++b) {
            ux_[b] = std::cos(bodies_.theta[b]);
            uy_[b] = std::sin(bodies_.theta[b]);
        }
    }

    // ---- the step's phases -------------------------------------------------------------

    /// The circles the step splits over threads (the bodies for shape::Disc).
    std::size_t circle_count() const {
        if constexpr (one_circle)
            return bodies_.size();
        else
            return circles_.size();
    }

    /// Range r of R of [0, n) by the cuts `cut` (the whole of it when R = 1).
    static std::pair<std::size_t, std::size_t> part(const std::vector<std::size_t>& cut, std::size_t n, int r,
                                                    int R) {
        if (R == 1) return {0, n};
        return {cut[static_cast<std::size_t>(r)], cut[static_cast<std::size_t>(r) + 1]};
    }

    /// The body cuts by the ranges' shares, and the circle cuts at their
    /// bodies' first circles: a range's thread places, kicks and reduces the
    /// same circles and bodies in every phase.
    void cut_bodies() {
        detail::weighted_cuts(bodies_.size(), split_.weight, split_.body);
        split_.circle.resize(split_.body.size());
        for (std::size_t r = 0; r < split_.body.size(); ++r) {
            const std::size_t b = split_.body[r];
            if constexpr (one_circle)
                split_.circle[r] = b;
            else
                split_.circle[r] =
                    b < bodies_.size() ? static_cast<std::size_t>(bodies_.first_circle[b]) : circle_count();
        }
    }

    /// A new split for T ranges, equal shares (step(), when T changes or after a load).
    void reset_split(int T) {
        split_.ranges = T;
        split_.weight.assign(static_cast<std::size_t>(T), 1.0);
        tally_.assign(static_cast<std::size_t>(T), RangeTally{});
        cut_bodies();
        plan_.ranges = 0;  // the pair and wall cuts follow in the step's serial section
        watch_.start = -1;  // the watch of the threads: a new period from the next step
        watch_.streak.reset();
    }

    /// After a step on T threads (`asked` without the fallback): what ran it,
    /// and the fallback's watch (ThreadFallback). A period ends at the first
    /// step after fallback_.period_seconds of wall time; its force phase's
    /// wall time on the team (thread 0, from its start to the barrier after
    /// it) against the estimate for one thread: all of the phase's work at
    /// the fastest range's speed. A thread that lost its core to another
    /// process shows a low speed, and the others wait for it at the barrier.
    /// Per step: a loop over the ranges; per period: a few divisions.
    void watch_threads(int asked, int T) {
        use_.requested = asked;
        std::uint64_t ran = 0;
        for (const RangeTally& t : tally_) ran |= std::uint64_t{1} << (t.ran_on & 63);
        use_.used = std::popcount(ran);
        if (use_.used > 1) ++use_.threaded_steps;
        if (!fallback_.enabled) return;
        if (T > 1) {
            if (watch_.start >= 0 && watch_.now - watch_.start < fallback_.period_seconds) return;
            if (watch_.start >= 0) {
                double work = 0, fastest = 0;
                for (const RangeTally& t : tally_) {
                    work += t.watch_work;
                    if (t.watch_time > 0) fastest = std::max(fastest, t.watch_work / t.watch_time);
                }
                const bool slow = watch_.streak.end_period(watch_.force_wall, fastest > 0 ? work / fastest : 0.0,
                                                           fallback_);
                use_.ratio = watch_.streak.ratio();
                if (slow) {
                    watch_.capped = true;
                    watch_.fell_at = detail::seconds_now();
                    watch_.retry_wait = fallback_.retry_seconds <= 0 ? 0.0
                                        : watch_.retry_wait > 0      ? 2 * watch_.retry_wait
                                                                     : fallback_.retry_seconds;
                    use_.events.push_back({step_, time_, T, 1, use_.ratio, watch_.retry_wait, watch_.fell_at});
                    watch_.streak.reset();
                    return;
                }
            }
            // a period starts (the first step on these threads measured nothing before it)
            watch_.start = watch_.now;
            watch_.force_wall = 0;
            for (RangeTally& t : tally_) t.watch_time = t.watch_work = 0;
        } else if (watch_.capped && asked > 1 && watch_.retry_wait > 0 && step_ % 16 == 0) {
            const double now = detail::seconds_now();
            if (now - watch_.fell_at < watch_.retry_wait) return;
            watch_.capped = false;  // the next step runs on `asked` threads, a new period
            use_.events.push_back({step_, time_, 1, asked, 0.0, 0.0, now});
        }
    }

    /// The cuts of the pair list (with its ScatterPlan), the wall list, the bodies
    /// and the circles, by the ranges' shares. The shares follow the speeds the
    /// ranges' threads showed in the force phase since the last cut: a range's
    /// share is moved halfway to its speed's share, within [1/2, 3/2] of an
    /// equal share. The cores of a machine need not be equally fast (the
    /// project's VM's two vCPUs are not: docs/performance.md, "The machine");
    /// the cuts do not change the bits.
    void make_split() {
        const int R = split_.ranges;
        const auto Rs = static_cast<std::size_t>(R);
        bool timed = true;
        for (const RangeTally& t : tally_)
            timed = timed && t.time > 0 && t.work >= 20.0 * (1 + static_cast<double>(pairs_.size()) / R);
        if (timed && detail::balance_threads)
            detail::move_weights(split_.weight, [&](std::size_t r) { return tally_[r].work / tally_[r].time; });
        if (!detail::balance_threads) split_.weight.assign(Rs, 1.0);
        if (timed)  // else the timings go on accumulating (rebuilds every few steps: reinsertion)
            for (RangeTally& t : tally_) t.time = t.work = 0;
        cut_bodies();
        // the wall list by the ranges' circles (the list is in circle order, as
        // the rebuild builds it and a checkpoint's is checked to be): range r's
        // thread evaluates the wall contacts of the circles of its bodies
        // (phase C) and adds them to those circles (phase D). Cut by equal
        // shares, a thread read the other's circles near the walls, and the
        // other then waited for those cache lines in its own phases (kick_drift
        // of range 0 ran slower than range 1's: CHANGELOG.md, "Force rows").
        split_.wall.resize(Rs + 1);
        for (std::size_t r = 0; r <= Rs; ++r)
            split_.wall[r] = static_cast<std::size_t>(
                std::lower_bound(walls_.a.begin(), walls_.a.end(), static_cast<index_t>(split_.circle[r])) -
                walls_.a.begin());
        std::vector<std::size_t>& pc = split_.pair;
        detail::weighted_cuts(pairs_.size(), split_.weight, pc);
        plan_.build(pc, circle_count(), pairs_.a.data(), pairs_.b.data());
        deferred_.resize(Rs);
        for (auto& d : deferred_) d.reserve(2 * plan_.special_k.size());  // no allocation in the force phase
    }
    double split_weight_sum() const {
        double w = 0;
        for (const double x : split_.weight) w += x;
        return w;
    }

    /// One step on the team's threads (the caller's alone on one thread), in
    /// phases that each thread runs on its ranges, with a barrier between
    /// them; serial work (a rebuild, the deferred scatter sides, the wall
    /// scatter) runs on thread 0 in between. What a phase reads of another
    /// range's elements was written before the barrier that precedes it.
    void step_phases(const detail::Team& team) {
        const int R = split_.ranges;
        const double dt = def_.dt, g = def_.gravity;
        const double lim = 0.25 * def_.skin * def_.skin;
        // read before the first barrier: the serial section changes them
        const bool must_rebuild = needs_rebuild_;
        const bool plan_stale = R > 1 && (plan_.ranges != R || plan_.pairs != pairs_.size());

        // A: half kick and drift of the bodies; the axes rotated by the drift
        // angle (Taylor series of sin and cos, exact to round-off for |dt w| <
        // 0.1; larger angles: the axes from theta, with libm); for discs the
        // skin check and the forces zeroed
        for (int r = team.t; r < R; r += team.nt) {
            Bodies& B = bodies_;
            const auto [lo, hi] = part(split_.body, B.size(), r, R);
            RangeTally& tl = tally_[static_cast<std::size_t>(r)];
            tl.ran_on = team.t;
            detail::kick_drift(hi - lo, dt, g, B.x.data() + lo, B.y.data() + lo, B.theta.data() + lo,
                               B.vx.data() + lo, B.vy.data() + lo, B.omega.data() + lo, B.fx.data() + lo,
                               B.fy.data() + lo, B.torque.data() + lo, B.inv_mass.data() + lo,
                               B.inv_inertia.data() + lo);
            if constexpr (one_circle) {
                tl.moved = detail::any_moved_beyond(hi - lo, lim, B.x.data() + lo, B.y.data() + lo,
                                                    ref_x_.data() + lo, ref_y_.data() + lo);  // NaN: true
                fill_rows(lo, hi);
            } else {
                tl.large = detail::rotate_axes(hi - lo, dt, B.omega.data() + lo, ux_.data() + lo, uy_.data() + lo);
            }
        }
        if constexpr (!one_circle) {
            team.sync();
            bool large = false;
            for (const RangeTally& t : tally_) large = large || t.large;
            if (large && !team.serial([&] { sync_axes(); })) return;
            // B: circles placed from their bodies, the skin check, the forces zeroed
            for (int r = team.t; r < R; r += team.nt) {
                Circles& C = circles_;
                const auto [lo, hi] = part(split_.circle, C.size(), r, R);
                place_circles(lo, hi);
                fill_rows(lo, hi);
                tally_[static_cast<std::size_t>(r)].moved = detail::any_moved_beyond(
                    hi - lo, lim, C.x.data() + lo, C.y.data() + lo, ref_x_.data() + lo, ref_y_.data() + lo);
            }
        }
        team.sync();
        bool moved = false;
        for (const RangeTally& t : tally_) moved = moved || t.moved;
        const bool rebuild_now = must_rebuild || moved;
        if ((rebuild_now || plan_stale) && !team.serial([&] {
                if (rebuild_now) {
                    rebuild();
                    fill_rows(0, circle_count());  // the rebuild reorders the circles (the force rows are zero)
                }
                if (R > 1) make_split();
            }))
            return;

        // C: the pair kernel and the owned sides of the scatter, the wall
        // kernel; on R > 1 ranges each range's time and work (the load
        // balance's and the fallback's), and the phase's wall time on thread 0
        const CircleView c = circle_view();
        double tc = R > 1 ? detail::seconds_now() : 0.0;
        const double c_start = tc;
        for (int r = team.t; r < R; r += team.nt) {
            if (detail::force_phase_hook != nullptr) detail::force_phase_hook(team.t);
            const auto [plo, phi] = part(split_.pair, pairs_.size(), r, R);
            const auto [wlo, whi] = part(split_.wall, walls_.size(), r, R);
            pair_range(c, dt, r, R, plo, phi);
            wall_kernel_range(c, dt, wlo, whi);
            if (R > 1) {
                RangeTally& tl = tally_[static_cast<std::size_t>(r)];
                const double t1 = detail::seconds_now(), w = static_cast<double>((phi - plo) + (whi - wlo));
                tl.time += t1 - tc;
                tl.work += w;
                tl.watch_time += t1 - tc;
                tl.watch_work += w;
                tc = t1;
            }
        }
        // the deferred sides in list order
        team.sync();
        if (R > 1 && team.master()) {
            watch_.now = detail::seconds_now();
            watch_.force_wall += watch_.now - c_start;
        }
        if (!team.serial([&] {
                if (R > 1) scatter_deferred();
                records_stale_ = false;
                records_stored_ = store_outputs_;
            }))
            return;

        // D: the walls' scatter onto each range's own circles, after all of
        // their pair terms (the serial order); the force rows to the circles;
        // forces reduced to the bodies, the second half kick, the bodies that
        // left the silo counted (discharge_and_reinsert, in a step with some,
        // finds them again in body order)
        for (int r = team.t; r < R; r += team.nt) {
            Bodies& B = bodies_;
            const auto [lo, hi] = part(split_.body, B.size(), r, R);
            const auto [wlo, whi] = part(split_.wall, walls_.size(), r, R);
            const auto [clo, chi] = part(split_.circle, circle_count(), r, R);
            scatter_walls(wlo, whi);
            unpack_forces(clo, chi);
            if constexpr (!one_circle) reduce_to_bodies(lo, hi);
            detail::kick(hi - lo, dt, g, B.vx.data() + lo, B.vy.data() + lo, B.omega.data() + lo, B.fx.data() + lo,
                         B.fy.data() + lo, B.torque.data() + lo, B.inv_mass.data() + lo, B.inv_inertia.data() + lo);
            long out = 0;  // the bodies that left: discharge_and_reinsert's test
            if constexpr (Boundary::has_exits) {
                if (boundary_.is_open())
                    for (std::size_t b = lo; b < hi; ++b)
                        out += body_left(b) ? 1 : 0;
            }
            tally_[static_cast<std::size_t>(r)].exits = out;
        }
        // every thread leaves the region together: a thread that waits for
        // another here sleeps after barrier_spin_seconds, where at OpenMP's
        // join it would spin for far longer (libgomp: GOMP_SPINCOUNT), on a
        // core the late thread may need (docs/performance.md, "Threads on a
        // shared machine")
        team.sync();
    }

    /// The pair kernel's rows (detail/circle_rows.hpp) of circles [lo, hi).
    void fill_rows(std::size_t lo, std::size_t hi) {
        const CircleView c = circle_view();
        detail::fill_rows(hi - lo, c.x + lo, c.y + lo, c.vx + lo, c.vy + lo, c.omega + lo, c.radius + lo,
                          rows_.data() + lo * detail::row_width);
    }

    /// The force rows of circles [lo, hi) to their columns (zeroing the rows).
    void unpack_forces(std::size_t lo, std::size_t hi) {
        const CircleView c = circle_view();
        detail::unpack_forces(hi - lo, forces_.data() + lo * detail::force_width, c.fx + lo, c.fy + lo,
                              c.torque + lo);
    }

    /// The step's buffers sized for the circles: the pair kernel's rows, and
    /// the force rows, zero (their state between steps) when resized.
    void size_buffers() {
        const std::size_t n = circle_count();
        rows_.resize(n * detail::row_width);
        if (forces_.size() != n * detail::force_width) forces_.assign(n * detail::force_width, 0.0);
    }

    /// Circles [lo, hi) placed from their bodies (multi-circle shapes).
    void place_circles(std::size_t lo, std::size_t hi) {
        const Bodies& B = bodies_;
        Circles& C = circles_;
        detail::place_circles(hi - lo, C.body.data() + lo, C.off_x.data() + lo, C.off_y.data() + lo, ux_.data(),
                              uy_.data(), B.x.data(), B.y.data(), B.vx.data(), B.vy.data(), B.omega.data(),
                              C.x.data() + lo, C.y.data() + lo, C.vx.data() + lo, C.vy.data() + lo,
                              C.omega.data() + lo);
    }

    void update_circles() {
        if constexpr (!one_circle)
            detail::parallel_ranges(circles_.size(), [&](std::size_t lo, std::size_t hi) { place_circles(lo, hi); });
    }

    // ---- neighbour lists -----------------------------------------------------------

    /// The time at the end of the step in progress (the guard runs inside
    /// step()), by the clock of step(): since the last change of dt or the opening.
    double guard_time() const { return time_origin_ + static_cast<double>(step_ + 1 - step_origin_) * def_.dt; }

    /// Guard, run at every rebuild: positions finite and inside the walls; then
    /// overlaps, motion per step and energy (detail/guard_checks.hpp).
    void check_state() {
        const Bodies& B = bodies_;
        for (std::size_t b = 0; b < B.size(); ++b) {
            const bool finite = std::isfinite(B.x[b]) && std::isfinite(B.y[b]) && std::isfinite(B.vx[b]) &&
                                std::isfinite(B.vy[b]) && std::isfinite(B.omega[b]) && std::isfinite(B.theta[b]);
            if (!finite)
                throw numerical_error(detail::cat("body ", B.id[b], " has a non-finite state in step ", step_ + 1,
                                                  " (t = ", guard_time(), "): x = ", B.x[b], ", y = ", B.y[b],
                                                  ", vx = ", B.vx[b], ", vy = ", B.vy[b], ", omega = ", B.omega[b],
                                                  "; the time step is probably too large for the contact stiffness"));
        }
        const CircleView c = circles();
        for (std::size_t i = 0; i < c.n; ++i)
            if (boundary_.escaped(c.x[i], c.y[i])) {
                const std::size_t b = one_circle ? i : static_cast<std::size_t>(circles_.body[i]);
                throw numerical_error(detail::cat("body ", B.id[b], " escaped through a wall of ", Boundary::name,
                                                  " in step ", step_ + 1, " (t = ", guard_time(),
                                                  "): circle at x = ", c.x[i], ", y = ", c.y[i], ", body velocity (",
                                                  B.vx[b], ", ", B.vy[b], ")"));
            }
        guard_overlaps();
        guard_motion();
        energy_check_due_ = true;  // at the end of this step (guard_energy)
    }
    // the guard's further checks and what they need (detail/guard_checks.hpp)
    void guard_overlaps() const;
    void guard_motion() const;
    void guard_energy();
    double body_energy(std::size_t b) const;
    std::string stability_hint(double overlap, double r_eff, double m_eff) const;

    void spatial_sort() {
        Bodies& B = bodies_;
        const std::size_t n = B.size();
        grid_.build(B.x.data(), B.y.data(), n, 2 * max_bounding_radius_ + def_.skin);
        const std::vector<index_t>& perm = grid_.order;  // new position -> old index
        bool identity = true;
        for (std::size_t k = 0; k < n && identity; ++k) identity = perm[k] == static_cast<index_t>(k);
        if (identity) return;
        auto permute = [&](auto& v) {
            using V = std::decay_t<decltype(v)>;
            V tmp(v.size());
            for (std::size_t k = 0; k < n; ++k) tmp[k] = v[static_cast<std::size_t>(perm[k])];
            v.swap(tmp);
        };
        for (auto* col : B.doubles()) permute(*col);
        permute(B.kind);
        permute(B.id);
        permute(ux_);
        permute(uy_);
        layout_circles();
    }

    /// Stable key of a circle-wall contact: (circle key << 20) | wall id
    /// (geometry::wall_key; wall ids in [0, 2^20), checked with the segments).
    static std::uint64_t wall_key(std::int64_t circle, int wall_id) { return geometry::wall_key(circle, wall_id); }
    static_assert(max_circle_keys <= geometry::max_wall_circle_key,
                  "every circle key (below 2^32) must fit the wall contact key above the wall id");

    void rebuild() {
        check_state();
        // histories that hold something, by key, before indices change
        pairs_.live_history(old_keys_, old_hist_);
        std::vector<std::uint64_t> old_wall_keys;
        std::array<std::vector<double>, history_size> old_wall_hist;
        walls_.live_history(old_wall_keys, old_wall_hist);

        if constexpr (!one_circle) sync_axes();
        if (def_.sort_bodies) spatial_sort();
        if constexpr (!one_circle) update_circles();

        const CircleView c = circles();
        const index_t* body = nullptr;
        if constexpr (!one_circle) body = circles_.body.data();
        neighbor::build_pairs(pairs_, grid_, c.x, c.y, c.radius, body, ckey_.data(), c.n, max_circle_radius_,
                              def_.skin);
        auto erased = [&](std::uint64_t key) {
            if (erased_ids_.empty()) return false;
            const std::int64_t lo = body_of_key(static_cast<std::int64_t>(key >> 32)),
                               hi = body_of_key(static_cast<std::int64_t>(key & 0xffffffffu));
            return std::binary_search(erased_ids_.begin(), erased_ids_.end(), lo) ||
                   std::binary_search(erased_ids_.begin(), erased_ids_.end(), hi);
        };
        pairs_.carry_over_from(old_keys_, old_hist_, erased);
        update_pair_constants();

        // wall candidates: every circle against every segment (few segments)
        walls_.clear();
        const auto& segs = boundary_.segments();
        for (std::size_t i = 0; i < c.n; ++i) {
            const double cut = c.radius[i] + def_.skin;
            for (std::size_t s = 0; s < segs.size(); ++s)
                if (geometry::distance2(segs[s], c.x[i], c.y[i]) < cut * cut)
                    walls_.push(static_cast<index_t>(i), static_cast<index_t>(s), wall_key(ckey_[i], segs[s].wall_id));
        }
        auto wall_erased = [&](std::uint64_t key) {
            return !erased_ids_.empty() &&
                   std::binary_search(erased_ids_.begin(), erased_ids_.end(),
                                      body_of_key(geometry::wall_key_circle(key)));
        };
        walls_.carry_over_from(old_wall_keys, old_wall_hist, wall_erased);
        erased_ids_.clear();
        plan_.ranges = 0;  // the thread split of the scatter is made for a list: made again at the next forces

        ref_x_.assign(c.x, c.x + c.n);
        ref_y_.assign(c.y, c.y + c.n);
        needs_rebuild_ = false;
        ++rebuilds_;
    }

    // ---- forces ----------------------------------------------------------------------

    /// Forces and torques of the current state on one thread (setup: the step
    /// computes them in its phases); `history_dt` is the time over which the
    /// laws advance the contact histories (dt in a step, 0 at setup).
    void compute_forces(double history_dt) {
        const CircleView c = circle_view();
        size_buffers();
        fill_rows(0, c.n);
        store_outputs_ = true;  // the records of the initial forces
        pair_range(c, history_dt, 0, 1, 0, pairs_.size());
        wall_kernel_range(c, history_dt, 0, walls_.size());
        scatter_walls(0, walls_.size());
        unpack_forces(0, c.n);
        records_stored_ = true;
        if constexpr (!one_circle) reduce_to_bodies(0, bodies_.size());
        records_stale_ = false;
    }

    /// Pairs [lo, hi), range r of R, in blocks of 64 (detail/circle_rows.hpp).
    /// Phase 1 stages a block's pairs from the circle rows, the touching ones
    /// only, and runs the law over them with no branch, so that it vectorises;
    /// the pairs apart get zero outputs and lose their history. Phase 2, in
    /// the same block, adds the touching pairs' forces to their circles
    /// (Newton's third law) in list order. On R > 1 ranges
    /// (neighbor::ScatterPlan) a range scatters onto the circles it owns; the
    /// sides of pairs whose circle an earlier range owns are added after the
    /// ranges (scatter_deferred), in list order. Each circle then receives its
    /// terms in the serial order: the same bits on any number of threads.
    // Memory per pair: 2 indices + 2 history in, 3 outputs + 2 history out,
    // and 2 circle rows of 64 bytes.
    void pair_range(const CircleView& c, double dt, int r, int R, std::size_t lo, std::size_t hi) {
        detail::SpecialPairs sp{};
        if (R > 1) {
            sp = plan_.specials(r);
            auto& d = deferred_[static_cast<std::size_t>(r)];
            d.clear();
            sp.out = &d;
        }
        pair_kernel_range(c, dt, lo, hi, sp);
    }

    /// The deferred sides of the split scatter: the rows the ranges' fused
    /// scatters kept (pair_range), range after range: list order.
    void scatter_deferred() {
        for (const auto& d : deferred_) detail::add_deferred(d, forces_.data());
    }

    /// Phases 1 and 2 on pairs [lo, hi): each pair writes only its own outputs
    /// and history; the scatter skips the sides `sp` defers.
    void pair_kernel_range(const CircleView& c, double dt, std::size_t lo, std::size_t hi, detail::SpecialPairs& sp) {
        if (lo >= hi) return;
        std::array<double*, history_size> hist{};
        for (int q = 0; q < history_size; ++q)
            hist[static_cast<std::size_t>(q)] = pairs_.history[static_cast<std::size_t>(q)].data() + lo;
        const index_t* A = pairs_.a.data() + lo;
        const index_t* Bi = pairs_.b.data() + lo;
        // the per-contact outputs only for a step whose records are read
        double* ofx = store_outputs_ ? pairs_.out_fx.data() + lo : nullptr;
        double* ofy = store_outputs_ ? pairs_.out_fy.data() + lo : nullptr;
        double* onx = store_outputs_ ? pairs_.out_nxft.data() + lo : nullptr;
        // the uniform form reads no radii and no per-pair constants
        auto run = [&](auto uniform) {
            constexpr bool U = decltype(uniform)::value;
            auto sink = [&](const auto& b, std::size_t k0) {
                detail::scatter_block<U>(b, lo + k0, A + k0, Bi + k0, U ? nullptr : c.radius, uniform_r_,
                                         forces_.data(), sp);
            };
            detail::pair_kernel_rows<U>(law_, dt, hi - lo, A, Bi, U ? nullptr : pairs_.r_eff.data() + lo,
                                        U ? nullptr : pairs_.m_eff.data() + lo, rows_.data(), uniform_r_eff_,
                                        uniform_m_eff_, ofx, ofy, onx, hist, sink);
        };
        if (uniform_)
            run(std::true_type{});
        else
            run(std::false_type{});
    }

    /// R_eff and m_eff of every listed pair (after a rebuild or a load).
    void update_pair_constants() {
        if (uniform_) {  // the kernel uses the scene's single values
            pairs_.r_eff.clear();
            pairs_.m_eff.clear();
            return;
        }
        pairs_.r_eff.resize(pairs_.size());
        pairs_.m_eff.resize(pairs_.size());
        const CircleView c = circles();
        for (std::size_t k = 0; k < pairs_.size(); ++k) {
            const auto i = static_cast<std::size_t>(pairs_.a[k]), j = static_cast<std::size_t>(pairs_.b[k]);
            const double ra = c.radius[i], rb = c.radius[j];
            pairs_.r_eff[k] = ra * rb / (ra + rb);
            pairs_.m_eff[k] = c.mass[i] * c.mass[j] / (c.mass[i] + c.mass[j]);
        }
    }

    /// Circle-wall contacts [lo, hi) through the same contact kernel as the
    /// pairs (detail::contact_response), the wall a partner at rest with R_eff
    /// = R_a and m_eff = M_i (LAMMPS fix wall/gran): phase 1 into the wall
    /// list's per-contact columns. Phase 2 (detail::scatter_wall_forces) adds
    /// them to the circles in list order, after the pairs.
    void wall_kernel_range(const CircleView& c, double dt, std::size_t lo, std::size_t hi) {
        if (lo >= hi) return;
        std::array<double*, history_size> hist{};
        for (int q = 0; q < history_size; ++q)
            hist[static_cast<std::size_t>(q)] = walls_.history[static_cast<std::size_t>(q)].data() + lo;
        detail::wall_kernel(law_, dt, hi - lo, walls_.a.data() + lo, walls_.b.data() + lo,
                            boundary_.segments().data(), c.x, c.y, c.vx, c.vy, c.omega, c.radius, c.mass,
                            walls_.out_fx.data() + lo, walls_.out_fy.data() + lo, walls_.out_nxft.data() + lo, hist);
    }

    /// Phase 2 of the wall loop: every wall contact added to its circle, in list order.
    void scatter_walls(std::size_t lo, std::size_t hi) {
        if (lo >= hi) return;
        detail::scatter_wall_forces(hi - lo, walls_.a.data() + lo, walls_.out_fx.data() + lo,
                                    walls_.out_fy.data() + lo, walls_.out_nxft.data() + lo, circle_view().radius,
                                    forces_.data());
    }

    /// Bodies [lo, hi): force = sum of its circles' forces; torque = sum of the
    /// circles' own torques plus (c - X) x F of each circle.
    void reduce_to_bodies(std::size_t lo, std::size_t hi) {
        if constexpr (!one_circle) {
            Bodies& B = bodies_;
            const Circles& C = circles_;
            if (max_circles_present_ <= 2)  // the study's shapes: the branch-free kernel
                detail::reduce_to_bodies(hi - lo, B.first_circle.data() + lo, B.n_circles.data() + lo,
                                         B.x.data() + lo, B.y.data() + lo, C.x.data(), C.y.data(), C.fx.data(),
                                         C.fy.data(), C.torque.data(), B.fx.data() + lo, B.fy.data() + lo,
                                         B.torque.data() + lo);
            else
                detail::reduce_to_bodies_any(hi - lo, B.first_circle.data() + lo, B.n_circles.data() + lo,
                                             B.x.data() + lo, B.y.data() + lo, C.x.data(), C.y.data(), C.fx.data(),
                                             C.fy.data(), C.torque.data(), B.fx.data() + lo, B.fy.data() + lo,
                                             B.torque.data() + lo);
        }
    }

    // ---- discharge and reinsertion -------------------------------------------------

    /// Whether body b has left the silo (its centre outside, then each circle):
    /// the test of the step's exit count and of discharge_and_reinsert.
    bool body_left(std::size_t b) const {
        return boundary_.circle_outside(bodies_.x[b], bodies_.y[b], 0.0) && body_outside(b);
    }

    bool body_outside(std::size_t b) const {
        if constexpr (one_circle) {
            return boundary_.circle_outside(bodies_.x[b], bodies_.y[b], bodies_.radius[b]);
        } else {
            const auto c0 = static_cast<std::size_t>(bodies_.first_circle[b]);
            for (int k = 0; k < bodies_.n_circles[b]; ++k) {
                const std::size_t c = c0 + static_cast<std::size_t>(k);
                if (!boundary_.circle_outside(circles_.x[c], circles_.y[c], circles_.radius[c])) return false;
            }
            return true;
        }
    }

    void discharge_and_reinsert() {
        const std::size_t n = bodies_.size();
        exits_.clear();
        for (std::size_t b = 0; b < n; ++b)
            if (body_left(b)) exits_.push_back(b);
        if (exits_.empty()) return;
        for (std::size_t b : exits_) {
            DischargeEvent e;
            e.time = time_;
            e.body = bodies_.id[b];
            e.kind = bodies_.kind[b];
            e.mass = bodies_.mass[b];
            e.orifice = boundary_.orifice_of(bodies_.x[b], bodies_.y[b]);
            e.x = bodies_.x[b];
            e.y = bodies_.y[b];
            e.vx = bodies_.vx[b];
            e.vy = bodies_.vy[b];
            discharges_.push_back(e);
            std::apply([&](auto&... obs) { (notify_discharge(obs, e), ...); }, observers_);
            const double e_exit = body_energy(b);
            reinserter_.place(bodies_, ux_, uy_, b, boundary_.container(), step_);
            const double gain = body_energy(b) - e_exit;  // the energy guard's only source
            energy_guard_.gain += gain;
            energy_guard_.total_gain += gain;
            erased_ids_.push_back(bodies_.id[b]);
        }
        std::sort(erased_ids_.begin(), erased_ids_.end());
        if constexpr (!one_circle) update_circles();
        needs_rebuild_ = true;  // the reinserted bodies' new neighbours must be listed before they move
    }

    template <class O>
    static void notify_discharge(O& o, const DischargeEvent& e) {
        if constexpr (observe::HasDischargeHook<O>) o.on_discharge(e);
    }

    /// Whether an observer samples after step s (its records must be stored).
    bool sampling_due(std::int64_t s) const {
        bool due = false;
        std::apply([&](const auto&... obs) { ((due = due || sample_due(obs, s)), ...); }, observers_);
        return due;
    }
    template <class O>
    static bool sample_due(const O& o, std::int64_t s) {
        if constexpr (observe::HasSampleHook<O, Simulation>)
            return s % o.sample_every() == 0;
        else
            return false;
    }

    void sample_observers() {
        std::apply([&](auto&... obs) { (sample_one(obs), ...); }, observers_);
    }
    template <class O>
    void sample_one(O& o) {
        if constexpr (observe::HasSampleHook<O, Simulation>) {
            if (step_ % o.sample_every() == 0) o.sample(*this);
        }
    }

    // ---- checkpoint I/O -------------------------------------------------------------

    /// What a checkpoint must agree on with the simulation that loads it, by
    /// name (io/simulation_payload.hpp, with the payload's layout).
    std::vector<std::pair<std::string, double>> scene_parameters(const Boundary& boundary) const;
    /// The state a checkpoint holds, and its reading into a copy of the
    /// simulation being loaded (load() commits it only if all of it passes).
    std::string write_payload() const;
    void read_payload(io::Reader& r);

    // ---- data ------------------------------------------------------------------------
    SimulationDef def_;
    Shape shape_;
    Law law_;
    Boundary boundary_;
    std::tuple<Observers...> observers_;
    std::tuple<Observers...> initial_observers_;  ///< as constructed: load() resets to them
    Reinserter reinserter_;  ///< reinsertion on top: its parameters, stream and band

    std::array<BodyGeometry, max_kinds> geometry_{};  ///< per kind the shape accepts (set_geometry)
    int key_stride_ = 2;                              ///< circle key = body id * stride + circle (set_geometry)
    int max_circles_present_ = 1;                     ///< most circles of a body present (set_kind_sizes)
    detail::AlignedRows rows_;  ///< the pair kernel's circle rows, filled each step (detail/circle_rows.hpp)
    /// The force rows the step's scatters add to (detail::force_width per
    /// circle), zero between steps (unpack_forces).
    detail::AlignedRows forces_;
    bool uniform_ = false;  ///< one circle radius and one body mass in the scene (set_kind_sizes)
    double uniform_r_ = 0, uniform_r_eff_ = 0, uniform_m_eff_ = 0;
    std::array<bool, max_kinds> present_{};  ///< kinds the scene holds (set_kind_sizes: construction and load)
    double max_circle_radius_ = 0, max_bounding_radius_ = 0, contact_time_ = 0;
    std::array<double, max_kinds> scale_min_{}, scale_max_{};  ///< body scales present, per kind
    bool scaled_ = false;  ///< some body is not of its kind's size (polydisperse): no uniform kernel

    Bodies bodies_;
    std::vector<double> ux_, uy_;     ///< body axes (cos theta, sin theta)
    Circles circles_;                 ///< empty for shape::Disc
    std::vector<std::int64_t> ckey_;  ///< stable circle keys

    neighbor::CellGrid grid_;
    neighbor::ContactList<history_size> pairs_, walls_;
    neighbor::ScatterPlan plan_;  ///< the thread split of the pair scatter (made again after a rebuild or load)
    /// The step's thread split: ranges, their shares and the cuts of the body,
    /// circle, pair and wall arrays (make_split; the pair cuts are also plan_'s).
    struct Split {
        int ranges = 0;
        std::vector<double> weight;
        std::vector<std::size_t> body, circle, pair;
        std::vector<std::size_t> wall;  ///< cuts of the wall list at the ranges' first circles
    } split_;
    /// What a range's thread found and measured in a step (one cache line each).
    struct alignas(64) RangeTally {
        double time = 0, work = 0;  ///< force phase since the last cut: seconds, pairs + wall contacts
        double watch_time = 0, watch_work = 0;  ///< the same since the fallback watch's period began
        int ran_on = 0;             ///< the team thread that ran the range in the last step
        bool moved = false;         ///< a circle moved beyond half the skin (or is NaN)
        bool large = false;         ///< a drift angle above 0.1 (the axes from theta)
        long exits = 0;             ///< bodies that left the silo
    };
    std::vector<RangeTally> tally_;
    std::vector<std::uint64_t> old_keys_;
    std::array<std::vector<double>, history_size> old_hist_;
    std::vector<double> ref_x_, ref_y_;
    std::vector<std::int64_t> erased_ids_;  ///< bodies whose histories the next rebuild drops
    bool needs_rebuild_ = true;
    bool records_stale_ = true;  ///< no force evaluation since load() or open_orifices() (contacts())
    bool keep_records_ = false;   ///< store the per-contact outputs in every step (keep_contact_records)
    bool store_outputs_ = true;   ///< the step in progress stores them (keep_records_ or an observer samples)
    bool records_stored_ = false;  ///< the last force evaluation stored them (contacts())
    /// Each range's deferred scatter sides of the step in progress (pair_range).
    std::vector<std::vector<neighbor::ScatterPlan::DeferredSide>> deferred_;

    double time_ = 0;
    std::int64_t step_ = 0, rebuilds_ = 0;
    double time_origin_ = 0;        ///< time at the last change of dt (or the opening)
    std::int64_t step_origin_ = 0;  ///< step count then
    std::vector<std::size_t> exits_;
    std::vector<DischargeEvent> discharges_;
    detail::EnergyGuard energy_guard_;  ///< the guard's energy reference (not in checkpoints: load() resets it)
    bool energy_check_due_ = false;     ///< a rebuild ran in this step: check the energy at its end
    ThreadFallback fallback_;  ///< set_thread_fallback (not in checkpoints: a property of the machine)
    /// The fallback's watch (watch_threads): the period's start and latest
    /// force-phase end on thread 0's clock, its force phases' wall time, the
    /// streak of slow periods, and a fallback in force with its retry.
    struct ThreadWatch {
        double start = -1, now = 0, force_wall = 0;
        detail::SlowStreak streak;
        bool capped = false;  ///< fallen back: the step runs on one thread
        double fell_at = 0, retry_wait = 0;
    } watch_;
    ThreadUse use_;  ///< thread_use()
};

}  // namespace grainflow

// the out-of-class definitions of the checkpoint payload (one concept, one file)
#include "io/simulation_payload.hpp"
// the guard's checks and messages
#include "detail/guard_checks.hpp"
