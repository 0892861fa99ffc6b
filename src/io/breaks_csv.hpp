#pragma once
// breaks.csv (docs/failure.md): one line per broken bond, as the failure stage reports them
// (step/bond_breaks.hpp). Shared by flexdem bend and flexdem run.
#include <cstdio>
#include <vector>

#include "step/bond_breaks.hpp"

namespace flexdem::io {

/// The header line, with its newline.
inline constexpr const char* kBreaksCsvHeader =
    "step,time_s,id_i,id_j,x_m,y_m,z_m,mode,sigma_max_Pa,tau_max_Pa,energy_J\n";

/// Appends one line per break and flushes, so that the file can be followed while the run goes
/// on. Throws std::runtime_error when the write fails.
void write_break_rows(std::FILE* f, const std::vector<BondBreak>& breaks);

}  // namespace flexdem::io
