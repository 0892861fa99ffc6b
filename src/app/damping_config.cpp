#include "app/damping_config.hpp"

namespace flexdem::app {

void add_damping_keys(cfg::Schema& s) {
  s.table("damping", "Optional damping of the explicit run: global viscous and Cundall's local.");
  s.real("damping.viscous_rate", cfg::Dim::rate).def(0.0).ge(0).doc("Mass-proportional damping rate.");
  s.real("damping.local", cfg::Dim::none).def(0.0).ge(0).lt(1)
      .doc("Local non-viscous damping coefficient alpha (Cundall; PFC's default is 0.7): each "
           "force and torque component of a particle loses alpha times its magnitude against "
           "its velocity. It damps the motion out of balance, not a steady motion, so it takes "
           "up the stress waves of bond breaks without a drag on slow loading.");
}

}  // namespace flexdem::app
