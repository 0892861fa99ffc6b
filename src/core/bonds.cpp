#include "core/bonds.hpp"

#include <algorithm>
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
  kn.push_back(kn_), kt.push_back(kt_), rb.push_back(rb_), hertz_k.push_back(hertz_k_);
  intact.push_back(1);
  for (auto* a : {&tension, &fsx, &fsy, &fsz, &mn, &msx, &msy, &msz}) a->push_back(0.0);
  nx.push_back(n_x), ny.push_back(n_y), nz.push_back(n_z);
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
  permute(i, order), permute(j, order), permute(kn, order), permute(kt, order);
  permute(rb, order), permute(hertz_k, order), permute(intact, order);
  permute(tension, order), permute(fsx, order), permute(fsy, order), permute(fsz, order);
  permute(mn, order), permute(msx, order), permute(msy, order), permute(msz, order);
  permute(nx, order), permute(ny, order), permute(nz, order);
}

void Bonds::clear() { *this = Bonds{}; }

}  // namespace flexdem
