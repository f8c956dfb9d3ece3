#pragma once
// The discharge events as CSV (Python: pandas.read_csv; ParaView opens it
// too; examples/fit_events refits Q from it): one header row
//   time,body,kind,mass,orifice,x,y,vx,vy
// then one row per event, kind by its name (shape::kind_name: disc,
// dumbbell, or a user's), numbers with 17 significant digits (they read
// back to the same doubles). Written whole or not at all (atomic_file.hpp).
#include <sstream>
#include <string>
#include <vector>

#include "../observe/observer.hpp"
#include "../shape/shape.hpp"
#include "atomic_file.hpp"

namespace grainflow::io {

inline constexpr const char* events_header = "time,body,kind,mass,orifice,x,y,vx,vy";

template <class Shape>
std::string events_csv(const std::vector<DischargeEvent>& events, const Shape& shape) {
    std::ostringstream os;
    os << events_header << '\n';
    os.precision(17);
    for (const auto& e : events)
        os << e.time << ',' << e.body << ',' << shape::kind_name(shape, static_cast<BodyKind>(e.kind)) << ','
           << e.mass << ',' << e.orifice << ',' << e.x << ',' << e.y << ',' << e.vx << ',' << e.vy << '\n';
    return os.str();
}

template <class Shape>
void write_events_csv(const std::string& path, const std::vector<DischargeEvent>& events, const Shape& shape) {
    write_file_atomic(path, events_csv(events, shape));
}

}  // namespace grainflow::io
