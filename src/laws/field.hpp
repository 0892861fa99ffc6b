#pragma once
// A named column of a law's per-pair data: the state file, the checkpoint, the VTK output and the
// state hash iterate over a law's list of these instead of naming its columns themselves.
#include <cstdint>
#include <string_view>

namespace flexdem::laws {

enum class FieldKind : std::uint8_t {
  parameter,  // set when the pair is created, constant during a run
  history,    // updated by the law every step; part of the state hash
};

struct Field {
  std::string_view name;  // column name in files (state file header, checkpoint section)
  std::string_view unit;  // SI unit
  FieldKind kind;
  /// Name of the VTK cell array that shows it (empty: not shown). Three consecutive fields with
  /// the same name are the x, y, z components of one vector array.
  std::string_view vtk = {};
  /// File format version (state file) that introduced the column; a file of an older version
  /// lacks it and its rows get `absent_value`.
  int since_version = 1;
  double absent_value = 0;
  /// +inf is a legal value (a strength that is never reached); NaN never is.
  bool infinite_ok = false;
};

}  // namespace flexdem::laws
