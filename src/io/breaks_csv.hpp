#pragma once
// breaks.csv (docs/failure.md): one line per broken bond, as the failure stage reports them
// (step/bond_breaks.hpp). Shared by flexdem bend and flexdem run.
#include <cstdint>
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

/// A static run's breaks.csv (docs/static-fracture.md): the same columns plus the break event,
/// the load level (the upper support's dz) and the force there.
inline constexpr const char* kStaticBreaksCsvHeader =
    "step,time_s,id_i,id_j,x_m,y_m,z_m,mode,sigma_max_Pa,tau_max_Pa,energy_J,event,dz_m,F_N\n";
struct BreakEvent {
  std::int64_t event;  // 1, 2, ...
  double dz_m;         // the load level of the event
  double force_N;      // the force there, before the event's bonds broke
};
/// The bonds of one break event, in the order they broke.
void write_break_rows(std::FILE* f, const std::vector<BondBreak>& breaks, const BreakEvent& at);

}  // namespace flexdem::io
