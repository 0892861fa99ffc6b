#pragma once
// Cell list + Verlet list with a skin (spec-free engineering; see ARCHITECTURE.md). Candidate pairs
// are those with |x_j - x_i| < r_i + r_j + skin, radii chosen by the contact-radius mode; bonded
// pairs are excluded (their normal Hertz force is evaluated with the bond). The list is rebuilt
// only when some particle has moved more than skin/2 since the last build.
#include <cstdint>
#include <utility>
#include <vector>

#include "core/particles.hpp"
#include "neighbor/contacts.hpp"
#include "neighbor/partners.hpp"

namespace flexdem {

/// True when the largest displacement since the last build exceeds skin/2, or no list exists yet,
/// or the radius mode changed.
bool verlet_needs_rebuild(const Particles& p, const Contacts& c, double skin_m,
                          bool use_contact_radius);

/// Rebuilds the candidate pairs. `bonded` holds each particle's bonded partners (storage indices),
/// which are excluded. Tangential history of pairs present before and after is carried over by
/// particle-id pair. Pairs are stored with id[i] < id[j], ordered by (id[i], id[j]).
void verlet_rebuild(const Particles& p, const Partners& bonded, double skin_m,
                    bool use_contact_radius, Contacts& c);

/// O(n^2) reference: all unbonded pairs (id_i < id_j) with |x_j - x_i| < r_i + r_j + skin.
std::vector<std::pair<std::int64_t, std::int64_t>> brute_force_pairs(const Particles& p,
                                                                     const Partners& bonded,
                                                                     double skin_m,
                                                                     bool use_contact_radius);

}  // namespace flexdem
