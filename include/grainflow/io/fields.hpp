#pragma once
// Writers for grid fields (observe::FieldSet, e.g. observe::CoarseGrain::fields()).
//
//   write_fields_csv: one header row "x [d],y [d],<field> [<unit>],...", then
//     one row per grid point, x fastest; a 2-vector field is two columns,
//     <name>_x and <name>_y. Numbers in their shortest form that reads back
//     to the same double (std::to_chars).
//   write_fields_vti: VTK XML ImageData (ParaView, VisIt), ASCII: WholeExtent
//     0..nx-1 x 0..ny-1 x 0..0, Origin (x0, y0, 0), Spacing (h, h, h), one
//     DataArray (Float64) per field in PointData; 2-vectors as
//     NumberOfComponents="3" with z = 0. Same number format.
// A file that cannot be written is a grainflow::error naming it.
#include <charconv>
#include <fstream>
#include <string>

#include "../error.hpp"
#include "atomic_file.hpp"
#include "../observe/field_set.hpp"

namespace grainflow::io {

namespace detail {
inline void put_number(std::string& s, double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    s.append(buf, r.ptr);
}
inline void write_text(const std::string& path, const std::string& text) { write_file_atomic(path, text); }
}  // namespace detail

inline std::string fields_csv(const observe::FieldSet& fs) {
    std::string s = "x [d],y [d]";
    for (const observe::Field& f : fs.fields) {
        if (f.components.size() == 1)
            s += "," + f.name + " [" + f.unit + "]";
        else
            for (std::size_t k = 0; k < f.components.size(); ++k)
                s += "," + f.name + (k == 0 ? "_x" : k == 1 ? "_y" : "_z") + " [" + f.unit + "]";
    }
    s += '\n';
    const observe::Grid& g = fs.grid;
    for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i) {
            detail::put_number(s, g.x(i));
            s += ',';
            detail::put_number(s, g.y(j));
            for (const observe::Field& f : fs.fields)
                for (const auto& c : f.components) {
                    s += ',';
                    detail::put_number(s, c(i, j));
                }
            s += '\n';
        }
    return s;
}

inline void write_fields_csv(const std::string& path, const observe::FieldSet& fs) {
    detail::write_text(path, fields_csv(fs));
}

inline std::string fields_vti(const observe::FieldSet& fs) {
    const observe::Grid& g = fs.grid;
    std::string s;
    s += "<?xml version=\"1.0\"?>\n";
    s += "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\">\n";
    const std::string extent = "0 " + std::to_string(g.nx - 1) + " 0 " + std::to_string(g.ny - 1) + " 0 0";
    s += "  <ImageData WholeExtent=\"" + extent + "\" Origin=\"";
    detail::put_number(s, g.x0);
    s += ' ';
    detail::put_number(s, g.y0);
    s += " 0\" Spacing=\"";
    for (int k = 0; k < 3; ++k) {
        if (k) s += ' ';
        detail::put_number(s, g.h);
    }
    s += "\">\n";
    s += "    <Piece Extent=\"" + extent + "\">\n";
    s += "      <PointData>\n";
    for (const observe::Field& f : fs.fields) {
        const bool vec = f.components.size() > 1;
        s += "        <DataArray type=\"Float64\" Name=\"" + f.name + "\"";
        if (vec) s += " NumberOfComponents=\"3\"";
        s += " format=\"ascii\">\n";
        for (int j = 0; j < g.ny; ++j)
            for (int i = 0; i < g.nx; ++i) {
                for (std::size_t k = 0; k < (vec ? 3u : 1u); ++k) {
                    detail::put_number(s, k < f.components.size() ? f.components[k](i, j) : 0.0);
                    s += ' ';
                }
                if (i + 1 == g.nx) s += '\n';
            }
        s += "        </DataArray>\n";
    }
    s += "      </PointData>\n      <CellData>\n      </CellData>\n    </Piece>\n  </ImageData>\n</VTKFile>\n";
    return s;
}

inline void write_fields_vti(const std::string& path, const observe::FieldSet& fs) {
    detail::write_text(path, fields_vti(fs));
}

}  // namespace grainflow::io
