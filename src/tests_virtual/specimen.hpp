#pragma once
// The specimen of a virtual test: what the config keys every test on a bonded beam shares (seed,
// material, contacts, [specimen], [lattice], [bond], [strength]; app/specimen_config.hpp reads
// them) describe, and the beam itself: a bonded lattice, a specimen file written by
// `flexdem generate`, or one generated for the run. The bending and compression tests
// (tests_virtual/bending.hpp, compression.hpp) load their beam through it, so a new test gets
// every specimen source with one call.
#include <array>
#include <cstdint>
#include <string>

#include "core/material.hpp"
#include "core/model.hpp"
#include "core/state.hpp"
#include "scene/bond_strength.hpp"
#include "scene/lattice.hpp"

namespace flexdem::virtual_test {

/// The shared keys as read; `source_name` (the config's file) names them in messages.
struct SpecimenSpec {
  std::string source_name;
  Material material;
  double restitution = 0.9, friction = 0.5;  // contacts between unbonded particles (spec §2)
  bool bonded_hertz = true;
  enum class Source { file, generate, lattice };
  Source source = Source::file;
  std::string file;         // Source::file: the specimen file
  LatticeSpec lattice;      // Source::lattice: its seed set; the density is the material's
  double lattice_max_gap_m = 3e-6;
  double kn_N_m3 = 1e15, kt_N_m3 = 1e15 / 1.16, rb_m = 11e-6;  // the parallel bonds' parameters
  StrengthSpec strength;
  std::uint64_t strength_seed = 1;
  std::array<double, 3> box_m{0, 0, 0};  // specimen.box; zeros: the specimen's own
};

/// The model's material and contact settings (material, contact.restitution, contact.friction,
/// contact.bonded_hertz). Call again after bodies are added (finalize_pairs).
void configure_model(const SpecimenSpec& spec, Model& m);

/// What load_specimen applied.
struct Specimen {
  std::array<double, 3> box_m{0, 0, 0};  // nominal size [L, w, h] for the formulas
  double kn_N_m3 = 0, kt_N_m3 = 0, rb_m = 0;  // the parallel bonds' parameters
  StrengthSpec strength;                 // the strengths drawn (or kept from the file)
};

/// Puts the spec's beam into `s` (particles and bonds; s must be empty): a lattice bonded with
/// the [bond] parameters, or the specimen file (Source::file, or `generated`, the file made from
/// specimen.generator for Source::generate, which the caller generates since it owns the output
/// directory), whose parallel bonds get the [bond] parameters so that one specimen serves a sweep
/// over kn. Then draws the strengths. `configure_model` must have run. Throws InputError naming
/// the config's file for inconsistent input.
Specimen load_specimen(const SpecimenSpec& spec, Model& m, State& s,
                       const std::string& generated = "");

/// Multiplies every particle's mass and inertia by `factor` (density scaling, test.density_scale).
void scale_density(State& s, double factor);

/// Extent of the particle centres along x [m].
std::array<double, 2> x_extent(const State& s);

}  // namespace flexdem::virtual_test
