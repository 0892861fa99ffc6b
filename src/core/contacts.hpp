#pragma once
// Candidate contact pairs from the Verlet list, with their tangential history. Arrays have shape
// [n_pairs]. History survives rebuilds: it is carried over by particle-id pair, never by index.
#include <cstdint>
#include <vector>

#include "core/aligned.hpp"

namespace flexdem {

struct Contacts {
  avec<std::uint32_t> i, j;      // storage indices, id[i] < id[j]
  avec<double> dtx, dty, dtz;    // accumulated tangential displacement d_t [m], spec §2
  // True only where every dtx, dty, dtz is known to be +0: set by a rebuild that carried no
  // history and by the contact stage's frictionless pass, cleared by the full pass (which stores
  // history). The frictionless pass then skips rewriting the zeros (at 10^6 particles 160 MB
  // written per generation step). Whoever writes the arrays directly must clear it. (A rebuild
  // still looks at the old values themselves for history to carry, so a stale flag cannot lose
  // a history.)
  bool history_zero = false;
  // Verlet bookkeeping: positions at the last build [n_particles], and the build's skin.
  avec<double> ref_x, ref_y, ref_z;
  bool built_with_contact_radius = false;
  // Product of the affine scale factors applied to all positions since the build (generation's
  // affine compression multiplies positions and ref_* by g and this by g); 1 otherwise.
  double affine_since_build = 1.0;
  std::int64_t builds = 0;       // number of list builds so far (diagnostics)
  std::size_t size() const { return i.size(); }
};

}  // namespace flexdem
