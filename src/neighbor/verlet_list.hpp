#pragma once
// Cell list + Verlet list with a skin (spec-free engineering; see ARCHITECTURE.md). Candidate pairs
// are those with |x_j - x_i| < r_i + r_j + skin, radii chosen by the contact-radius mode; bonded
// pairs are excluded (their normal Hertz force is evaluated with the bond). The list is rebuilt
// only when some particle has moved more than skin/2 since the last build.
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "core/contacts.hpp"
#include "core/particles.hpp"
#include "neighbor/partners.hpp"

namespace flexdem {

/// max |x - ref|^2 over [a0, a1) [m^2]: the displacement measure of the rebuild check, shared by
/// verlet_needs_rebuild and the integrator's drift (DriftReport::ref_d2_max) so that both give
/// the same bits. The caller passes restrict-qualified pointers from its own scope.
inline double max_sq_displacement(const double* __restrict x, const double* __restrict y,
                                  const double* __restrict z, const double* __restrict rx,
                                  const double* __restrict ry, const double* __restrict rz,
                                  std::size_t a0, std::size_t a1) {
  double worst = 0;
#pragma omp simd reduction(max : worst)
  for (std::size_t a = a0; a < a1; ++a) {
    const double dx = x[a] - rx[a], dy = y[a] - ry[a], dz = z[a] - rz[a];
    const double d2 = dx * dx + dy * dy + dz * dz;
    worst = d2 > worst ? d2 : worst;
  }
  return worst;
}

/// True when the largest displacement since the last build exceeds skin/2, or no list exists yet,
/// or the radius mode changed. `worst_d2` >= 0 [m^2] is the largest squared displacement from the
/// list's reference when the caller has measured it (the integrator's DriftReport::ref_d2_max,
/// the same measure to the bit); then the particles are not read again.
bool verlet_needs_rebuild(const Particles& p, const Contacts& c, double skin_m,
                          bool use_contact_radius, double worst_d2 = -1);

/// Rebuilds the candidate pairs. `bonded` holds each particle's bonded partners (storage indices),
/// which are excluded. Tangential history of pairs present before and after is carried over by
/// particle-id pair. Pairs are stored with id[i] < id[j], ordered by (id[i], id[j]).
void verlet_rebuild(const Particles& p, const Partners& bonded, double skin_m,
                    bool use_contact_radius, Contacts& c);

/// A wider list the Verlet list is rebuilt from (a Verlet list of the Verlet list): every unbonded
/// pair within r_i + r_j + skin_outer at its build, ordered by id pair, with the positions then.
/// While no particle has moved far enough from them (OuterList::covers) it holds every pair the
/// Verlet list can need, and a rebuild only filters its pairs instead of searching the cell grid:
/// the list is the same, pair for pair. Derived data (step/workspace.hpp), never saved; whoever
/// changes the bond exclusions invalidates it.
struct OuterList {
  double skin_factor = 4.0;       // skin_outer / skin
  avec<std::uint32_t> i, j;       // [n_outer] storage indices, id[i] < id[j]
  avec<double> ref_x, ref_y, ref_z;  // [n_particles] positions at the build [m]
  double skin_inner_m = 0, skin_outer_m = 0;
  double affine = 1.0;            // affine shrink since the build, up to the current inner list
  bool contact_radius = false;    // radius mode of the build
  bool valid = false;
  std::int64_t inner_builds = -1;  // Contacts::builds of the list it last produced
  std::int64_t builds = 0;        // number of builds (diagnostics)
  void invalidate() { valid = false; }
  /// True when the list holds every pair the inner list c can need with this skin: c is the list
  /// it last produced, and no particle has moved too far from the (affinely moved) build.
  bool covers(const Particles& p, const Contacts& c, double skin_m, bool use_contact_radius) const;
};

/// verlet_rebuild through an outer list, rebuilt first when it no longer covers the list. The
/// result is verlet_rebuild's, pair for pair.
void verlet_rebuild(const Particles& p, const Partners& bonded, double skin_m,
                    bool use_contact_radius, Contacts& c, OuterList& outer);

/// O(n^2) reference: all unbonded pairs (id_i < id_j) with |x_j - x_i| < r_i + r_j + skin.
std::vector<std::pair<std::int64_t, std::int64_t>> brute_force_pairs(const Particles& p,
                                                                     const Partners& bonded,
                                                                     double skin_m,
                                                                     bool use_contact_radius);

}  // namespace flexdem
