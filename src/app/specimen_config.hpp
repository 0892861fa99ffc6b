#pragma once
// The config keys every virtual test on a bonded beam shares (seed, [material], [contact],
// [specimen], [lattice], [bond], [strength]) and their reading into the test's SpecimenSpec
// (tests_virtual/specimen.hpp).
#include <array>
#include <cstdint>

#include "io/config.hpp"
#include "tests_virtual/specimen.hpp"

namespace flexdem::app {

/// Adds the shared keys to a test's schema. `lattice_n` is the default lattice size (cells along
/// x, y, z).
void add_specimen_keys(cfg::Schema& s, std::array<std::int64_t, 3> lattice_n);

/// Reads the shared keys of a validated config: [strength] checked (strength_config.hpp),
/// [lattice] for a lattice beam, specimen.file resolved for a file. Throws cfg::ConfigError naming
/// the file and key.
virtual_test::SpecimenSpec read_specimen(const cfg::Config& c);

}  // namespace flexdem::app
