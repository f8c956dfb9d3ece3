#pragma once
// grainflow::error and the validation helpers used before any work is done.
//
// Rule (docs/architecture.md): every check that can fail on user input runs when
// an object is built, never inside step(). A failed check throws grainflow::error
// whose message names the quantity and the offending value. A run that goes
// numerically wrong (NaN, a body escaping through a wall) throws
// grainflow::numerical_error, which says where (body id, step, time) and why.
#include <array>
#include <cmath>
#include <charconv>
#include <sstream>
#include <type_traits>
#include <stdexcept>
#include <string>
#include <string_view>

namespace grainflow {

/// Bad input: a value out of range, an inconsistent geometry, a NaN.
class error : public std::invalid_argument {
public:
    using std::invalid_argument::invalid_argument;
};

/// A run that went numerically wrong: thrown from the step's guard checks
/// (which run at neighbour-list rebuilds and in the boundary's after-step).
class numerical_error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

namespace detail {
/// Doubles in messages in their shortest form that reads back to the same
/// value (0.6, not 0.59999999999999998; 1e-09, not 1.0000000000000001e-09).
struct Shortest {
    double v;
};
/// Fixed notation between 1e-5 and 1e16 (0.0001, 2000000), scientific outside (1e-09, 1e+30).
inline std::ostream& operator<<(std::ostream& os, Shortest s) {
    char buf[400];  // fixed notation of a double below 1e16 needs at most 17 digits + sign + point + 5 zeros
    const double a = std::fabs(s.v);
    const bool fixed = a == 0 || (a >= 1e-5 && a < 1e16);
    const auto r = fixed ? std::to_chars(buf, buf + sizeof buf, s.v, std::chars_format::fixed)
                         : std::to_chars(buf, buf + sizeof buf, s.v, std::chars_format::scientific);
    return os.write(buf, r.ptr - buf);
}
template <class T>
decltype(auto) shortest(const T& v) {
    if constexpr (std::is_floating_point_v<T>)
        return Shortest{static_cast<double>(v)};
    else
        return (v);
}
template <class... Args>
std::string cat(const Args&... args) {
    std::ostringstream os;
    (os << ... << shortest(args));
    return os.str();
}
}  // namespace detail

/// Throws grainflow::error with the concatenated message when `ok` is false.
template <class... Args>
void require(bool ok, const Args&... message) {
    if (!ok) throw error(detail::cat(message...));
}

/// `name` must be a finite number.
inline void require_finite(std::string_view name, double value) {
    if (!std::isfinite(value)) throw error(detail::cat(name, " must be finite, got ", value));
}

/// `name` must be finite and > 0.
inline void require_positive(std::string_view name, double value) {
    require_finite(name, value);
    if (!(value > 0.0)) throw error(detail::cat(name, " must be > 0, got ", value));
}

/// `name` must be finite and >= 0.
inline void require_non_negative(std::string_view name, double value) {
    require_finite(name, value);
    if (!(value >= 0.0)) throw error(detail::cat(name, " must be >= 0, got ", value));
}

/// `name` must lie in [lo, hi].
inline void require_in_range(std::string_view name, double value, double lo, double hi) {
    require_finite(name, value);
    if (!(value >= lo && value <= hi)) throw error(detail::cat(name, " must be in [", lo, ", ", hi, "], got ", value));
}

/// The names of a rectangle's bounds in messages: {x low, x high, y low, y high}.
using BoundNames = std::array<std::string_view, 4>;

/// A rectangle's four bounds are finite and each high bound exceeds its low
/// one; the messages name `who`, the bound and the values.
inline void require_rectangle(std::string_view who, const BoundNames& names, double x_lo, double x_hi, double y_lo,
                              double y_hi) {
    const double value[4] = {x_lo, x_hi, y_lo, y_hi};
    for (std::size_t k = 0; k < 4; ++k) require_finite(detail::cat(who, " ", names[k]), value[k]);
    for (std::size_t axis = 0; axis < 2; ++axis)
        require(value[2 * axis + 1] > value[2 * axis], who, " ", names[2 * axis + 1], " (", value[2 * axis + 1],
                ") must exceed ", names[2 * axis], " (", value[2 * axis], ")");
}

/// Warnings (for example a time step close to the contact time) go through one
/// replaceable handler; the default writes to std::cerr.
using warning_handler = void (*)(const std::string&);
void default_warning_handler(const std::string& message);
inline warning_handler& current_warning_handler() {
    static warning_handler handler = &default_warning_handler;
    return handler;
}
/// Replace the warning handler (nullptr restores the default); returns the previous one.
inline warning_handler set_warning_handler(warning_handler h) {
    warning_handler old = current_warning_handler();
    current_warning_handler() = h ? h : &default_warning_handler;
    return old;
}
inline void warn(const std::string& message) { current_warning_handler()(message); }

}  // namespace grainflow

#include <iostream>
inline void grainflow::default_warning_handler(const std::string& message) {
    std::cerr << "grainflow warning: " << message << '\n';
}
