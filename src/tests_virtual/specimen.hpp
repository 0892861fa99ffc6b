#pragma once
// The specimen of a virtual test: the config keys every test on a bonded beam shares (seed,
// material, contacts, [specimen], [lattice], [bond], [strength]) and the beam they describe: a
// bonded lattice, a specimen file written by `flexdem generate`, or one generated for the run.
// The bending and compression tests (tests_virtual/bending.hpp, compression.hpp) load their beam
// through it, so a new test gets every specimen source with one call.
#include <array>
#include <string>

#include "core/model.hpp"
#include "core/state.hpp"
#include "io/config.hpp"
#include "scene/bond_strength.hpp"

namespace flexdem::virtual_test {

/// Adds the shared keys to a test's schema. `lattice_n` is the default lattice size (cells along
/// x, y, z).
void add_specimen_keys(cfg::Schema& s, std::array<std::int64_t, 3> lattice_n);

/// The model's material and contact settings from the config (material, contact.restitution,
/// contact.friction, contact.bonded_hertz). Call again after bodies are added (finalize_pairs).
void configure_model(const cfg::Config& c, Model& m);

/// What load_specimen applied.
struct Specimen {
  std::array<double, 3> box_m{0, 0, 0};  // nominal size [L, w, h] for the formulas
  double kn_N_m3 = 0, kt_N_m3 = 0, rb_m = 0;  // the parallel bonds' parameters
  StrengthSpec strength;                 // the strengths drawn (or kept from the file)
};

/// Puts the config's beam into `s` (particles and bonds; s must be empty): a lattice bonded with
/// the [bond] parameters, or the specimen file (specimen.source = "file", or `generated`, the
/// file made from specimen.generator when specimen.source = "generate", which the caller
/// generates since it owns the output directory), whose parallel bonds get the [bond] parameters
/// so that one specimen serves a sweep over kn. Then draws the strengths ([strength]; the
/// top-level seed, when given, in place of strength.seed). `configure_model` must have run.
/// Throws InputError naming the file, key and value for inconsistent input.
Specimen load_specimen(const cfg::Config& c, Model& m, State& s, const std::string& generated = "");

/// Multiplies every particle's mass and inertia by `factor` (density scaling, test.density_scale).
void scale_density(State& s, double factor);

/// Extent of the particle centres along x [m].
std::array<double, 2> x_extent(const State& s);

}  // namespace flexdem::virtual_test
