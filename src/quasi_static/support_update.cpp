#include "quasi_static/support_update.hpp"

#include <petscsys.h>

#include <algorithm>

namespace flexdem::quasi_static {

std::vector<SupportSpring> all_springs(const std::vector<SupportSpring>& mine, const Layout& layout) {
  std::vector<SupportSpring> all;
  int size = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  if (size == 1) {
    all = mine;
    for (SupportSpring& sp : all) sp.i = layout.global[sp.i];
    return all;
  }
  constexpr int kDoubles = 6;  // row, body, k, n
  std::vector<double> send;
  for (const SupportSpring& sp : mine)
    send.insert(send.end(), {static_cast<double>(layout.global[sp.i]), static_cast<double>(sp.body), sp.k,
                             sp.n[0], sp.n[1], sp.n[2]});
  const int count = static_cast<int>(send.size());
  std::vector<int> counts(static_cast<std::size_t>(size)), offsets(static_cast<std::size_t>(size), 0);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, PETSC_COMM_WORLD);
  for (std::size_t r = 1; r < counts.size(); ++r) offsets[r] = offsets[r - 1] + counts[r - 1];
  std::vector<double> recv(static_cast<std::size_t>(offsets.back() + counts.back()));
  MPI_Allgatherv(send.data(), count, MPI_DOUBLE, recv.data(), counts.data(), offsets.data(),
                 MPI_DOUBLE, PETSC_COMM_WORLD);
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
