#pragma once
// A packing of one's own for `flexdem generate` (specimen.source = "csv", import.file): one
// particle per line, x, y, z, r and optionally r_contact, separated by commas, semicolons, tabs or
// spaces; a first line that is not numbers is a header, lines starting with # are comments.
#include <string>

#include "core/particles.hpp"

namespace flexdem::io {

/// Appends the file's particles to `out` with ids 0, 1, ... in line order; the numbers are in
/// units of `unit` metres, a missing r_contact is r + `shell`, and every particle gets `density`.
/// Throws InputError naming the file (and line) for a file that cannot be read, a row that is not
/// 4 or 5 finite numbers, a radius that is not positive or above the contact radius, and a file
/// without particles.
void read_packing_csv(const std::string& path, double unit, double shell, double density,
                      Particles& out);

}  // namespace flexdem::io
