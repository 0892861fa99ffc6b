#include "neighbor/partners.hpp"

#include <algorithm>

#include "core/blocks.hpp"

namespace flexdem {

Partners build_partners(std::size_t n, const avec<std::uint32_t>& i, const avec<std::uint32_t>& j,
                        const std::vector<std::int64_t>& id) {
  Partners p;
  p.offset.assign(n + 1, 0);
  const std::size_t np = i.size();
  for (std::size_t k = 0; k < np; ++k) ++p.offset[i[k] + 1], ++p.offset[j[k] + 1];
  for (std::size_t a = 0; a < n; ++a) p.offset[a + 1] += p.offset[a];
  p.entry.resize(2 * np);
  p.partner.resize(2 * np);
  std::vector<std::uint32_t> fill(p.offset.begin(), p.offset.end() - 1);
  for (std::size_t k = 0; k < np; ++k) {
    const auto e = static_cast<std::uint32_t>(2 * k);
    p.entry[fill[i[k]]] = e, p.partner[fill[i[k]]++] = j[k];
    p.entry[fill[j[k]]] = e + 1, p.partner[fill[j[k]]++] = i[k];
  }
  // Sort each particle's entries by partner id.
  for_blocks(n, [&](std::size_t a0, std::size_t a1) {
    std::vector<std::pair<std::int64_t, std::uint32_t>> tmp;  // one buffer per block
    for (std::size_t a = a0; a < a1; ++a) {
      const std::uint32_t b = p.offset[a], e = p.offset[a + 1];
      if (e - b < 2) continue;
      // A list sorted by id pair (the Verlet list, the bond tables) fills each particle's entries
      // already in partner-id order: those where it is j (partner i, id_i < id) come from
      // earlier pairs than those where it is i. Only other lists need the sort.
      bool sorted = true;
      for (std::uint32_t k = b + 1; k < e && sorted; ++k)
        sorted = id[p.partner[k - 1]] < id[p.partner[k]];
      if (sorted) continue;
      tmp.clear();
      for (std::uint32_t k = b; k < e; ++k) tmp.emplace_back(id[p.partner[k]], p.entry[k]);
      std::sort(tmp.begin(), tmp.end());
      for (std::uint32_t k = b; k < e; ++k) {
        p.entry[k] = tmp[k - b].second;
        const std::uint32_t pair = tmp[k - b].second >> 1;
        p.partner[k] = (tmp[k - b].second & 1u) ? i[pair] : j[pair];
      }
    }
  });
  return p;
}

}  // namespace flexdem
