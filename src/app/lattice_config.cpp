#include "app/lattice_config.hpp"

#include <fmt/format.h>

namespace flexdem::app {

void add_lattice_keys(cfg::Schema& s, std::array<std::int64_t, 3> n_default) {
  using cfg::Dim;
  s.table("lattice", "A regular packing (tests, demos, benchmarks).");
  s.string("lattice.type").def("simple_cubic").choices({"simple_cubic", "bcc", "fcc"})
      .doc("Lattice type.");
  s.int3("lattice.n")
      .def({static_cast<double>(n_default[0]), static_cast<double>(n_default[1]),
            static_cast<double>(n_default[2])})
      .doc("Number of cells along x, y, z (simple cubic: spheres).");
  s.real("lattice.spacing", Dim::length).def(32e-6).gt(0).doc("Cubic cell edge (simple cubic: "
                                                              "centre distance).");
  s.real("lattice.radius", Dim::length).def(15e-6).gt(0).doc("Particle radius.");
  s.real("lattice.radius_spread", Dim::none).def(0.0).ge(0).lt(0.3)
      .doc("Relative standard deviation of the radii (normal, cut at 3 sd).");
  s.real("lattice.jitter", Dim::none).def(0.0).ge(0).lt(0.5)
      .doc("Uniform random displacement per axis, as a fraction of the spacing.");
  s.vec3("lattice.center", Dim::length).def({0, 0, 0}).doc("Centre of the lattice.");
}

LatticeSpec read_lattice(const cfg::Config& c) {
  LatticeSpec ls;
  ls.type = c.string("lattice.type");
  ls.n = c.int3("lattice.n");
  for (int d = 0; d < 3; ++d)
    if (ls.n[d] < 1)
      throw cfg::ConfigError(fmt::format("{}: key 'lattice.n' = [{}, {}, {}] must have every "
                                         "entry >= 1",
                                         c.source_name(), ls.n[0], ls.n[1], ls.n[2]));
  ls.spacing_m = c.real("lattice.spacing");
  ls.radius_m = c.real("lattice.radius");
  ls.radius_spread = c.real("lattice.radius_spread");
  ls.jitter = c.real("lattice.jitter");
  const auto ctr = c.vec3("lattice.center");
  ls.center = Vec3{ctr[0], ctr[1], ctr[2]};
  return ls;
}

}  // namespace flexdem::app
