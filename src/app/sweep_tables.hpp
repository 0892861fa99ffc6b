#pragma once
// The tables of a sweep (docs/sweep.md): sweep.csv (a row per case, read by
// scripts/plot_sweep.py), sweep.md (the same for a reader, with the line of E over a single swept
// key), and with bond failure the flexural strengths' Weibull statistics (weibull.json).
#include <string>
#include <vector>

#include "app/bend_command.hpp"
#include "app/sweep_file.hpp"

namespace flexdem::app {

/// One case of a sweep as the tables show it.
struct CaseRow {
  std::vector<std::string> text;  // swept values as written
  std::vector<double> si;         // and in SI (NaN when not numeric)
  std::string dir;
  std::string status = "pending";  // "ok", "failed: ...", or pending
  BendResult r;
};

/// Writes out/sweep.csv and out/sweep.md (and out/weibull.json when a finished case measured a
/// flexural strength) for the cases as they stand.
void write_sweep_tables(const std::string& out, const SweepSpec& spec,
                        const std::string& sweep_path, const std::vector<CaseRow>& rows);

}  // namespace flexdem::app
