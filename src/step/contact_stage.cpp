#include "step/contact_stage.hpp"

namespace flexdem {

double contact_forces(const Model& m, State& s, Workspace& w, double dt) {
  return contact_stage<laws::HertzMindlin>(m, s, w, dt);
}

}  // namespace flexdem
