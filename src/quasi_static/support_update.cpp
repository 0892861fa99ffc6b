#include "quasi_static/support_update.hpp"

#include <algorithm>

#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {

std::vector<SupportSpring> all_springs(const std::vector<SupportSpring>& mine, const Layout& layout) {
  std::vector<SupportSpring> all;
  if (mpi_size() == 1) {
    all = mine;
    for (SupportSpring& sp : all) sp.i = layout.global[sp.i];
    return all;
  }
  constexpr std::size_t kDoubles = 6;  // row, body, k, n
  std::vector<double> send;
  for (const SupportSpring& sp : mine)
    send.insert(send.end(), {static_cast<double>(layout.global[sp.i]), static_cast<double>(sp.body), sp.k,
                             sp.n[0], sp.n[1], sp.n[2]});
  const std::vector<double> recv = mpi_allgather(send);
  for (std::size_t k = 0; k + kDoubles <= recv.size(); k += kDoubles)
    all.push_back(SupportSpring{static_cast<std::uint32_t>(recv[k]),
                                static_cast<std::uint32_t>(recv[k + 1]), recv[k + 2],
                                {recv[k + 3], recv[k + 4], recv[k + 5]}});
  std::sort(all.begin(), all.end(), [](const SupportSpring& a, const SupportSpring& b) {
    return a.i != b.i ? a.i < b.i : a.body < b.body;
  });
  return all;
}

}  // namespace flexdem::quasi_static
