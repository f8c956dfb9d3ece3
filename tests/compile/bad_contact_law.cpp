// Contact laws that lack something or have it with the wrong signature,
// compiled by compile_fail.cmake one CASE at a time (a test each:
// contact_law_compile_fail_<n>, tests/CMakeLists.txt): each must fail to
// compile with the message of contact::check_contact_law
// (include/grainflow/contact/contact.hpp) that names what is missing, given
// below. CASE 0 is a complete law and must compile in a Simulation (so that
// the failures are the law's and not the harness's).
//
// CASE 0 and CASE 1 compile a Simulation of the law, the user's path: what
// fails must be Simulation's static_asserts, not a constraint on its
// parameters (docs/architecture.md, "Policies"). The other cases call
// check_contact_law, the function those static_asserts call, with contact.hpp
// alone: a Simulation costs a case about 1.5 s of compiling.
//
// CASE 2 also fails the force check (std::array<double, L::history_size> has
// no size); its own message is the one asked for.
// clang-format off
// CASE 1 fails with: contact law: needs `static constexpr std::string_view name`
// CASE 2 fails with: contact law: needs `static constexpr int history_size` (doubles of memory per contact, 0 for none)
// CASE 3 fails with: contact law: needs `Force force(const Kinematics&, double dt, std::array<double, history_size>&) const`
// CASE 4 fails with: contact law: needs `Force force(const Kinematics&, double dt, std::array<double, history_size>&) const`
// CASE 5 fails with: contact law: needs `Force force(const Kinematics&, double dt, std::array<double, history_size>&) const`
// CASE 6 fails with: contact law: needs `void validate() const` that throws grainflow::error on bad parameters
// CASE 7 fails with: contact law: needs `double contact_time(double m_eff, double r_eff, double impact_speed) const`
// clang-format on
#include <array>
#include <string_view>

#include <grainflow/contact/contact.hpp>
#if CASE <= 1
#include <grainflow/boundary/boundary.hpp>
#include <grainflow/simulation.hpp>
#endif

namespace gf = grainflow;

/// A frictionless linear spring, complete in CASE 0.
struct Law {
#if CASE != 1
    static constexpr std::string_view name = "user_law";
#endif
#if CASE != 2
    static constexpr int history_size = 0;
#endif
#if CASE == 4  // returns the normal force alone, not a Force
    double force(const gf::contact::Kinematics& k, double, std::array<double, 0>&) const { return 2e6 * k.overlap; }
#elif CASE == 5  // not const
    gf::contact::Force force(const gf::contact::Kinematics& k, double, std::array<double, 0>&) {
        return {2e6 * k.overlap, 0, 0};
    }
#elif CASE != 3
    gf::contact::Force force(const gf::contact::Kinematics& k, double, std::array<double, 0>&) const {
        return {2e6 * k.overlap, 0, 0};
    }
#endif
#if CASE != 6
    void validate() const {}
#endif
#if CASE != 7
    double contact_time(double, double, double) const { return 1e-3; }
#endif
};

#if CASE <= 1
int main() {
    using Sim = gf::Simulation<gf::shape::Disc, Law, gf::boundary::Box>;
    return sizeof(Sim) > 0 ? 0 : 1;
}
#else
static_assert(gf::contact::check_contact_law<Law>());
int main() {}
#endif
