#pragma once
// [strength]: the bond strengths and failure of a run or a bending test (spec §8), read into a
// StrengthSpec (scene/bond_strength.hpp), which draws them per bond.
#include "io/config.hpp"
#include "scene/bond_strength.hpp"

namespace flexdem::app {

/// Declares [strength].
void add_strength_keys(cfg::Schema& s);
/// Reads and checks [strength] (messages name the file, the key, the value and its unit).
StrengthSpec read_strength(const cfg::Config& c);

}  // namespace flexdem::app
