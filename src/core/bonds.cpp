#include "core/bonds.hpp"

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace flexdem {

void Bonds::add(std::int64_t pid_i, std::int64_t pid_j, std::uint32_t si, std::uint32_t sj,
                double kn_, double kt_, double rb_, double hertz_k_, double n_x, double n_y,
                double n_z) {
  if (pid_i > pid_j) {  // keep id_i < id_j; the normal then flips
    std::swap(pid_i, pid_j);
    std::swap(si, sj);
    n_x = -n_x, n_y = -n_y, n_z = -n_z;
  }
  if (pid_i == pid_j) throw std::invalid_argument("a bond needs two different particles");
  id_i.push_back(pid_i), id_j.push_back(pid_j);
  law.push_back(BondLaw::parallel);
  i.push_back(si), j.push_back(sj);
  intact.push_back(1);
  using L = Law;
  double row[L::n_columns] = {};  // zero loads
  row[L::col_kn] = kn_, row[L::col_kt] = kt_, row[L::col_rb] = rb_, row[L::col_hertz_k] = hertz_k_;
  // No failure unless strengths are assigned (scene/bond_strength.hpp).
  row[L::col_sigma_c] = row[L::col_tau_c] = std::numeric_limits<double>::infinity();
  row[L::col_nx] = n_x, row[L::col_ny] = n_y, row[L::col_nz] = n_z;
  for (std::size_t c = 0; c < L::n_columns; ++c) col[c].push_back(row[c]);
}

namespace {
template <class V>
void permute(V& v, const std::vector<std::size_t>& order) {
  V out(v.size());
  for (std::size_t k = 0; k < order.size(); ++k) out[k] = v[order[k]];
  v.swap(out);
}
}  // namespace

void Bonds::sort_by_ids() {
  std::vector<std::size_t> order(size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return id_i[a] != id_i[b] ? id_i[a] < id_i[b] : id_j[a] < id_j[b];
  });
  permute(id_i, order), permute(id_j, order), permute(law, order);
  permute(i, order), permute(j, order), permute(intact, order);
  for (auto& c : col) permute(c, order);
}

void Bonds::clear() { *this = Bonds{}; }

}  // namespace flexdem
