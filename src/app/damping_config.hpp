#pragma once
// [damping] of the explicit tests (`flexdem bend`, `flexdem compress`): mass-proportional viscous
// damping and Cundall's local damping (Model::viscous_damping_per_s, Model::local_damping).
#include "io/config.hpp"

namespace flexdem::app {

/// Declares damping.viscous_rate [1/s] and damping.local [-].
void add_damping_keys(cfg::Schema& s);

}  // namespace flexdem::app
