#include "step/bond_segments.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "core/blocks.hpp"

namespace flexdem {

static_assert(BondSegments::kBonds % kPairBlock == 0, "a pair block must not straddle segments");
static_assert(2 * BondSegments::kBonds <= std::numeric_limits<std::uint16_t>::max() + 1,
              "local record indices are 16-bit");

BondSegments build_bond_segments(std::size_t n_particles, const avec<std::uint32_t>& i,
                                 const avec<std::uint32_t>& j) {
  BondSegments s;
  const std::size_t nb = i.size();
  if (j.size() != nb) throw std::logic_error("build_bond_segments: i and j differ in length");
  const std::size_t ns = (nb + BondSegments::kBonds - 1) / BondSegments::kBonds;
  s.first_record.assign(ns + 1, 0);
  s.li.resize(nb), s.lj.resize(nb);
  constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> local(n_particles, none);
  std::vector<std::uint32_t> owner;  // [n_records]: particle of each record
  std::vector<std::uint32_t> touched;
  for (std::size_t g = 0; g < ns; ++g) {
    const std::size_t k0 = g * BondSegments::kBonds, k1 = std::min(nb, k0 + BondSegments::kBonds);
    touched.clear();
    // Records in order of first appearance in the segment (the order is irrelevant to the sums:
    // each record is its own accumulator; this one keeps the records of nearby bonds close).
    auto rec = [&](std::uint32_t a) {
      if (a >= n_particles)
        throw std::logic_error("build_bond_segments: particle index out of range");
      if (local[a] == none) {
        local[a] = static_cast<std::uint32_t>(touched.size());
        touched.push_back(a);
      }
      return static_cast<std::uint16_t>(local[a]);
    };
    for (std::size_t k = k0; k < k1; ++k) s.li[k] = rec(i[k]), s.lj[k] = rec(j[k]);
    for (const std::uint32_t a : touched) {
      owner.push_back(a);
      local[a] = none;
    }
    s.first_record[g + 1] = static_cast<std::uint32_t>(owner.size());
  }
  // Per particle, its records in segment order (owner is in segment order already).
  s.offset.assign(n_particles + 1, 0);
  for (const std::uint32_t a : owner) ++s.offset[a + 1];
  for (std::size_t a = 0; a < n_particles; ++a) s.offset[a + 1] += s.offset[a];
  s.record.resize(owner.size());
  std::vector<std::uint32_t> fill(s.offset.begin(), s.offset.end() - 1);
  for (std::size_t r = 0; r < owner.size(); ++r)
    s.record[fill[owner[r]]++] = static_cast<std::uint32_t>(r);
  s.acc.assign(owner.size() * BondSegments::kStride, 0.0);
  return s;
}

}  // namespace flexdem
