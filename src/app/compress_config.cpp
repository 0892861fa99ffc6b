#include "app/compress_config.hpp"

#include <fmt/format.h>

#include "app/damping_config.hpp"
#include "app/specimen_config.hpp"
#include "app/static_keys.hpp"
#include "app/time_stepping_config.hpp"
#include "core/errors.hpp"

namespace flexdem::app {

using cfg::Dim;

cfg::Schema compress_schema() {
  cfg::Schema s;
  s.integer("threads").def(0).ge(0).doc("Threads; 0 uses FLEXDEM_THREADS, else OMP_NUM_THREADS, else every CPU this process may use.");
  add_specimen_keys(s, {61, 6, 6});

  s.table("test", "The uniaxial test along x (docs/compression.md).");
  s.string("test.mode").def("compression").choices({"compression", "tension"})
      .doc("Push the grips together or pull them apart; stress and strain are positive in the "
           "direction of the test.");
  s.real("test.strain_max", Dim::none).def(5e-4).gt(0).lt(0.5)
      .doc("Nominal strain at the end: the grips' relative travel over the distance between "
           "their inner particle layers.");
  s.real("test.v_load", Dim::velocity).def(10e-3).gt(0).doc("Speed of each grip.");
  s.real("test.ramp", Dim::none).def(0.1).ge(0).lt(1)
      .doc("Fraction of the travel over which the grips' speed rises smoothly (half cosine) from "
           "0 to test.v_load; 0 starts at full speed.");
  s.real("test.grip", Dim::length).def(0.0).ge(0)
      .doc("Thickness of each grip: the particles whose centres lie this close to an end of the "
           "beam move with the grip (prescribed); 0: two mean particle diameters.");
  s.real("test.gauge", Dim::none).def(0.5).gt(0).lt(1)
      .doc("Extensometer gauge length as a fraction of the beam's length, centred: the strain is "
           "measured between the free particles at its two marks.");
  s.real_list("test.fit_window", Dim::none).def(std::vector<double>{0.3, 1.0})
      .doc("Fit window [start, end] as fractions of test.strain_max (nominal strain).");
  s.real("test.density_scale", Dim::none).def(1.0).gt(0)
      .doc("Multiplies every particle's mass and inertia (density scaling); the result records it.");
  add_static_keys(s, "the grips' force");

  s.table("run", "Time stepping and recording.");
  s.real_or_auto("run.dt", Dim::time).def("auto").gt(0).doc("Time step, or \"auto\".");
  s.real("run.dt_safety", Dim::none).def(0.7).gt(0).le(1)
      .doc("Safety factor of dt = \"auto\" on the engine's critical-step bound.");
  s.integer("run.record_every").def(100).ge(1).doc("Loading steps between recorded points.");
  s.table("output", "What is written besides result.json and stress_strain.csv.");
  s.boolean("output.plots").def(true)
      .doc("Write stress_strain.png (scripts/plot_compression.py, needs /usr/bin/python3 with "
           "numpy and matplotlib) at the end of the run.");
  add_damping_keys(s);
  return s;
}

compression::RunSpec read_compress(const cfg::Config& c) {
  const std::string& src = c.source_name();
  if (c.string("specimen.source") == "generate")
    throw InputError(fmt::format(
        "{}: key 'specimen.source' = \"generate\": flexdem compress takes a lattice or a "
        "specimen file; generate the specimen with `flexdem generate` first and give its "
        "specimen.state as specimen.file",
        src));
  if (c.string("strength.distribution") != "none")
    throw InputError(fmt::format(
        "{}: key 'strength.distribution' = \"{}\": flexdem compress measures the modulus and "
        "does not report bond failure; use flexdem bend for strengths (docs/failure.md)",
        src, c.string("strength.distribution")));
  compression::RunSpec r;
  compression::Spec& spec = r.test;
  spec.tension = c.string("test.mode") == "tension";
  spec.strain_max = c.real("test.strain_max");
  spec.v_load_m_s = c.real("test.v_load");
  spec.ramp = c.real("test.ramp");
  spec.grip_m = c.real("test.grip");
  spec.gauge = c.real("test.gauge");
  const std::vector<double> win = c.real_list("test.fit_window");
  if (win.size() != 2 || !(win[0] >= 0 && win[0] < win[1] && win[1] <= 1))
    throw InputError(fmt::format("{}: key 'test.fit_window' must be [start, end] with 0 <= start "
                                 "< end <= 1 (fractions of test.strain_max)",
                                 src));
  r.fit_window = {win[0], win[1]};
  r.is_static = c.string("test.solver") == "static";
  r.static_solve.increments = static_cast<int>(c.integer("test.increments"));
  r.static_solve.fit_window = {win[0], win[1]};
  r.static_solve.solve = read_static_options(c);
  r.specimen = read_specimen(c);
  r.density_scale = c.real("test.density_scale");
  r.viscous_damping_per_s = c.real("damping.viscous_rate");
  r.local_damping = c.real("damping.local");
  r.stepping = read_time_stepping(c);
  return r;
}

}  // namespace flexdem::app
