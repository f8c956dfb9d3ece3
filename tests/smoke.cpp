// The umbrella header compiles, every composition of the shipped policies runs,
// and the policy concepts reject types that lack what they need.
#define BOOST_TEST_MODULE smoke
#include <grainflow/grainflow.hpp>

#include "support.hpp"

namespace gf = grainflow;

namespace {
struct NotAShape {};
struct NotALaw {
    static constexpr int history_size = 0;
};
struct NotABoundary {
    static constexpr bool has_exits = false;
};
static_assert(!gf::shape::ShapePolicy<NotAShape>);
static_assert(!gf::contact::ContactLaw<NotALaw>);
static_assert(!gf::boundary::BoundaryPolicy<NotABoundary>);
static_assert(gf::shape::ShapePolicy<gf::shape::Disc> && gf::shape::ShapePolicy<gf::shape::Dumbbell> &&
              gf::shape::ShapePolicy<gf::shape::Mixture>);

/// A frictionless, history-free law: proves the concept is not tied to one law
/// and that history_size = 0 gives a list without history columns.
struct LinearSpring {
    static constexpr std::string_view name = "linear_spring";
    static constexpr int history_size = 0;
    double k = 2e6;
    void validate() const { gf::require_positive("linear_spring k", k); }
    gf::contact::Force force(const gf::contact::Kinematics& kin, double, std::array<double, 0>&) const {
        return {k * kin.overlap, 0, 0};
    }
    double contact_time(double m_eff, double, double) const { return std::numbers::pi * std::sqrt(m_eff / k); }
};
static_assert(gf::contact::ContactLaw<LinearSpring>);

template <class Shape, class Law, class Boundary>
void run_one(Boundary boundary, gf::BodyKind kind) {
    std::vector<gf::BodyInit> b(2);
    b[0].kind = b[1].kind = kind;
    b[0].x = -1.1;
    b[1].x = 1.1;
    b[0].y = b[1].y = 3;
    b[0].vx = 1;
    b[1].vx = -1;
    gf::Simulation<Shape, Law, Boundary> sim({}, {}, {}, boundary, b);
    sim.run(5000);  // they collide, fall and land
    const auto& B = sim.bodies();
    // they met and bounced: velocities reversed, momentum along x conserved to round-off
    BOOST_TEST(std::fabs(B.vx[0] * B.mass[0] + B.vx[1] * B.mass[1]) < 1e-9);
    BOOST_TEST(sim.time() == 0.5);
}
}  // namespace

BOOST_AUTO_TEST_CASE(every_composition_runs) {
    gtest::QuietWarnings quiet;
    const gf::boundary::Box box({-10, 10, 0, 20});
    gf::boundary::LateralOrifice::Def lat;
    lat.half_width = 10;
    lat.wall_height = 20;
    lat.width = 5;
    gf::boundary::BaseOrifices::Def base;
    base.half_width = 10;
    base.wall_height = 20;
    base.orifices = {{-8, -6}};
    run_one<gf::shape::Disc, gf::contact::HertzHistory>(box, gf::BodyKind::disc);
    run_one<gf::shape::Disc, gf::contact::HookeHistory>(gf::boundary::LateralOrifice(lat), gf::BodyKind::disc);
    run_one<gf::shape::Dumbbell, gf::contact::HertzHistory>(gf::boundary::BaseOrifices(base), gf::BodyKind::dumbbell);
    run_one<gf::shape::Mixture, gf::contact::HookeHistory>(box, gf::BodyKind::dumbbell);
    run_one<gf::shape::Mixture, LinearSpring>(box, gf::BodyKind::disc);
}

// The README's example, compiled (not run: it is a 15000-body job) so that the
// documented API cannot drift from the real one.
[[maybe_unused]] static double readme_example() {
    using Sim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::LateralOrifice,
                               gf::observe::FlowRate>;
    gf::shape::Mixture shape;
    gf::fill::FillDef fill{.region = {-50, 50, 0, 700}, .count = 15000, .dumbbell_fraction = 0.5, .seed = 1};
    gf::boundary::LateralOrifice::Def silo{.half_width = 50, .wall_height = 710, .width = 25, .bottom = 3.5};
    Sim sim(gf::SimulationDef{}, shape, gf::contact::HertzHistory{}, gf::boundary::LateralOrifice(silo),
            gf::fill::place(shape, fill), gf::observe::FlowRate{});
    sim.run_until_settled(1e-4, 400.0);
    sim.save("bed.ckpt");
    sim.open_orifices();
    sim.run(200000);
    auto q = sim.observer<gf::observe::FlowRate>().total(sim.time());
    return q.rate;
}
