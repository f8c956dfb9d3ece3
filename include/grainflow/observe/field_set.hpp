#pragma once
// Fields on a regular grid (observe::CoarseGrain's output; io/fields.hpp
// writes them): named scalar and 2-vector fields, one Eigen::ArrayXXd per
// component, indexed (i, j) = (x index, y index): column j is the grid row at
// y_j, contiguous in memory (Eigen is column-major), and the points are in
// the order VTK ImageData and the CSV files use (x fastest).
#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "../error.hpp"

namespace grainflow::observe {

/// Grid points (x0 + i h, y0 + j h), i < nx, j < ny.
struct Grid {
    double x0 = 0, y0 = 0;  ///< first point [d]
    double h = 1;           ///< spacing [d]
    int nx = 0, ny = 0;     ///< points along x and y
    double x(int i) const { return x0 + i * h; }
    double y(int j) const { return y0 + j * h; }
    std::size_t size() const { return static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny); }
};

/// One field: a scalar (one component) or a 2-vector (two: x, y).
struct Field {
    std::string name;  ///< snake_case, no spaces or commas
    std::string unit;  ///< reduced units, e.g. "sqrt(g d)"
    std::vector<Eigen::ArrayXXd> components;
};

/// The fields of one grid.
struct FieldSet {
    Grid grid;
    std::size_t frames = 0;  ///< frames averaged
    std::vector<Field> fields;

    /// The field called `name`; grainflow::error listing the names if none is.
    const Field& operator[](std::string_view name) const {
        for (const Field& f : fields)
            if (f.name == name) return f;
        std::string known;
        for (const Field& f : fields) known += (known.empty() ? "" : ", ") + f.name;
        throw error(detail::cat("no field '", name, "' (known: ", known, ")"));
    }
    /// Component k of the field `name`.
    const Eigen::ArrayXXd& operator()(std::string_view name, std::size_t k = 0) const {
        const Field& f = (*this)[name];
        require(k < f.components.size(), "field '", name, "' has ", f.components.size(), " components, asked for ",
                k);
        return f.components[k];
    }
};

}  // namespace grainflow::observe
