#pragma once
// The files a bending run writes as it goes (docs/file-formats.md): force_displacement.csv (a row
// per record), force_network.csv and the VTK snapshots with their .pvd lists (at the displacements
// of test.snapshots, spec §5), and with bond failure breaks.csv (a line per broken bond,
// docs/failure.md). A resumed run cuts each back to its size at the checkpoint and appends.
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "core/model.hpp"
#include "core/state.hpp"
#include "io/checkpoint.hpp"
#include "io/breaks_csv.hpp"
#include "io/csv_series.hpp"
#include "io/vtk.hpp"
#include "step/bond_breaks.hpp"
#include "tests_virtual/bend_run.hpp"

namespace flexdem::bending {

class BendOutputs {
 public:
  /// Opens the files in `dir`: new ones with their headers, or with `resume` (the run's
  /// checkpoint, whose sizes `run` holds) the existing ones cut back. `columns` are the series'.
  /// `static_breaks`: breaks.csv with the static run's columns of the break event.
  BendOutputs(const std::string& dir, const std::vector<std::string>& columns, bool failure,
              RunState& run, const io::CheckpointReader* resume, bool static_breaks = false);
  ~BendOutputs();
  BendOutputs(const BendOutputs&) = delete;
  BendOutputs& operator=(const BendOutputs&) = delete;

  void row(const std::vector<double>& values) { csv_.row(values); }
  /// The bonds broken in the last step (nothing without failure).
  void breaks(const std::vector<BondBreak>& b);
  /// The bonds of one static break event.
  void breaks(const std::vector<BondBreak>& b, const io::BreakEvent& at);
  /// The force network and the VTK files at the upper supports' displacement dz, added to the
  /// .pvd lists (and to `run`'s, which a checkpoint keeps).
  void snapshot(const Model& m, const State& s, double dz_m);
  /// Flushes every file and records its size in `run` (for a checkpoint).
  void sync();
  void close();

 private:
  std::string dir_, net_path_, breaks_path_;
  RunState& run_;
  io::CsvSeries csv_;
  std::FILE* net_ = nullptr;
  std::FILE* brk_ = nullptr;
  std::vector<io::PvdEntry> pvd_p_, pvd_b_;
};

}  // namespace flexdem::bending
