#include "app/static_keys.hpp"

#include <fmt/format.h>

#include "app/interrupt.hpp"
#include "core/errors.hpp"
#include "quasi_static/petsc_options.hpp"
#include "quasi_static/tangent_inverse.hpp"

namespace flexdem::app {

using cfg::Dim;

void add_static_keys(cfg::Schema& s, const std::string& reference) {
  s.string("test.solver").def("explicit").choices({"explicit", "static"})
      .doc("\"explicit\": time integration at test.v_load; \"static\": the quasi-static limit, "
           "the equilibrium of the bonded network at each load increment by Newton's method on "
           "PETSc (docs/static-solver.md).");
  s.integer("test.increments").def(10).ge(1)
      .doc("test.solver = \"static\": load increments over test.fit_window; the increments "
           "from 0 to the window's start are as long.");
  s.real("test.tolerance", Dim::none).def(1e-8).gt(0)
      .doc("test.solver = \"static\": Newton converges when every particle's net force (and "
           "moment over the mean radius) is below this fraction of " + reference + ".");
  s.integer("test.max_iterations").def(60).ge(1)
      .doc("test.solver = \"static\": Newton iterations per increment before the run stops "
           "with an error.");
  s.string("test.linear_solver").def("auto").choices(quasi_static::linear_methods())
      .doc("test.solver = \"static\": \"cholesky\" (a MUMPS factor kept across the Newton "
           "iterations, updated for the support contacts), \"cg-gamg\" or \"cg-hypre\" "
           "(conjugate gradients with algebraic multigrid); \"auto\": cholesky up to 2,000 "
           "particles (docs/static-solver.md).");
  s.string("test.petsc_options").def("")
      .doc("test.solver = \"static\": extra PETSc options, e.g. \"-ksp_monitor\" or "
           "\"-pc_factor_mat_solver_type petsc\"; an option the linear solver does not read, or "
           "a value PETSc refuses, is an error before the run (docs/static-solver.md).");
}

void check_petsc_options(const cfg::Config& c) {
  const std::string& opts = c.string("test.petsc_options");
  const std::string why = quasi_static::petsc_options_error(opts, {c.string("test.linear_solver")});
  if (!why.empty())
    throw InputError(fmt::format("{}: key 'test.petsc_options' = \"{}\": {}", c.source_name(), opts, why));
}

quasi_static::StaticOptions read_static_options(const cfg::Config& c) {
  if (c.string("test.solver") == "static") check_petsc_options(c);
  quasi_static::StaticOptions o;
  o.linear_solver = c.string("test.linear_solver");
  o.tolerance = c.real("test.tolerance");
  o.max_iterations = static_cast<int>(c.integer("test.max_iterations"));
  o.petsc_options = c.string("test.petsc_options");
  o.stop_requested = [] { return interrupt_signal() != 0; };
  return o;
}

}  // namespace flexdem::app
