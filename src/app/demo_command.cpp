#include "app/demo_command.hpp"

#include <filesystem>

#include <fmt/format.h>

#include "app/bend_command.hpp"
#include "app/generate_command.hpp"
#include "app/output_dir.hpp"

namespace flexdem::app {

std::string demo_generator_toml() {
  return R"(# flexdem demo, specimen: the reference PSD (spec §4) in a beam a third as long as the
# reference one: 1.3 mm x 235 um x 256 um, solid fraction 0.588 as in the study.
seed = 1

[psd]
kind = "lognormal"
d50_3 = "31 um"
sigma_ln = 0.1
truncate_sigma = 2.5

[specimen]
n = 2892
solid_volume = 4.597e-11   # m^3: 0.5878 of the box
box = ["1.3 mm", "235 um", "256 um"]
shell = "6 um"

[bond]
kn = 1e15
kn_kt_ratio = 1.16
radius = "11 um"
)";
}

std::string demo_bend_toml() {
  return R"(# flexdem demo, test: 3-point bending over L = 1.1 mm, to 2 um at 10 mm/s.
# Quasi-static at a tenth of the reference cost: density scaling x10, a smooth start over the
# first 20 % of the displacement, and mass-proportional damping (at constant speed it adds a
# constant drag and leaves the slope, hence E, unchanged; docs/bending.md).
[specimen]
source = "file"     # the demo points specimen.file at the specimen it generated

[bond]
kn = 1e15
kn_kt_ratio = 1.16
radius = "11 um"

[test]
span = "1.1 mm"
a = "auto"
r_load = "100 um"
v_load = "10 mm/s"
dz_max = "2 um"
ramp = 0.2
density_scale = 10

[damping]
viscous_rate = 1e5

[run]
dt = "auto"
record_every = 200
)";
}

int demo_command(const DemoOptions& opt) {
  // Check the bending config (with the user's --set) before anything is generated.
  BendOptions bo;
  bo.config_text = demo_bend_toml();
  bo.config_name = "built-in demo bending config";
  bo.overrides = opt.overrides;
  bo.overrides.push_back("specimen.file=" + (std::filesystem::absolute(opt.out_dir) /
                                             "specimen" / "specimen.state").string());
  (void)load_bend_config(bo);
  prepare_output_dir(opt.out_dir, opt.force);
  fmt::print("flexdem demo: generating a small bonded specimen, then bending it "
             "(about 30 s on 2 cores)\n");
  GenerateOptions g;
  g.config_text = demo_generator_toml();
  g.config_name = "built-in demo generator config";
  g.out_dir = opt.out_dir + "/specimen";
  g.force = true;
  g.command_line = opt.command_line + " (specimen)";
  if (const int rc = generate_command(g); rc != 0) return rc;
  const BendResult r = run_bend(load_bend_config(bo), opt.out_dir + "/bend", true,
                                opt.command_line);
  fmt::print("\nflexdem demo: E = {:.4g} GPa (fit standard error {:.2g} GPa), affine bound "
             "E_voigt = {:.4g} GPa, kinetic/elastic {:.2g} ({}quasi-static).\n"
             "  specimen: {}/specimen/ (specimen.state, specimen.vtp, summary.json)\n"
             "  test:     {}/bend/ (result.json, force_displacement.csv, force_network.csv, "
             "particles.pvd, *.png)\n"
             "  configs:  flexdem demo --print-config\n",
             r.E_Pa * 1e-9, r.E_std_err_Pa * 1e-9, r.E_voigt_Pa * 1e-9,
             r.kinetic_to_elastic_max, r.quasi_static ? "" : "NOT ", opt.out_dir, opt.out_dir);
  return 0;
}

}  // namespace flexdem::app
