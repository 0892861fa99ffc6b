#include "quasi_static/slab.hpp"

#include <mpi.h>
#include <petscsys.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <type_traits>

#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {

namespace {
constexpr std::uint32_t kNone = ~std::uint32_t{0};

// Packed layout (doubles; indices and ids are exact below 2^53):
//   particles: count, then per particle its whole index, the 23 double arrays, id, material,
//   motion;
//   per bond table: count, then per bond its whole index, the whole indices of its ends, id_i,
//   id_j, intact, the law's columns;
//   contacts: count, then per candidate the whole indices of its ends and d_t (3).
constexpr std::size_t kParticleDoubles = 1 + Particles::n_double_arrays + 3;

double as_double(std::uint64_t v) { return static_cast<double>(v); }
std::uint64_t as_index(double v) { return static_cast<std::uint64_t>(v); }
}  // namespace

Slab make_slab(const State& whole, const Layout& wl, double halo_m) {
  const Particles& p = whole.particles;
  const std::size_t n = p.size();
  if (wl.global.size() != n) throw std::logic_error("make_slab: the layout is not the whole state's");
  Slab sl;
  sl.state = without_particles(whole);  // the bodies, step, time and energies
  sl.halo_m = halo_m;
  sl.whole_particles = n;
  // The owned x range, then the ghosts within the halo and the owned particles' bond partners.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t a = 0; a < n; ++a)
    if (wl.owned[a]) lo = std::min(lo, p.x[a]), hi = std::max(hi, p.x[a]);
  std::vector<std::uint8_t> held(n, 0);
  for (std::size_t a = 0; a < n; ++a)
    held[a] = wl.owned[a] || (p.x[a] >= lo - halo_m && p.x[a] <= hi + halo_m);
  whole.bonds.for_each([&](const auto& b) {
    for (std::size_t k = 0; k < b.size(); ++k) {
      if (wl.owned[b.i[k]]) held[b.j[k]] = 1;
      if (wl.owned[b.j[k]]) held[b.i[k]] = 1;
    }
  });
  std::vector<std::uint32_t> slab_of(n, kNone);
  for (std::size_t a = 0; a < n; ++a)
    if (held[a]) {
      slab_of[a] = static_cast<std::uint32_t>(sl.whole.size());
      sl.whole.push_back(static_cast<std::uint32_t>(a));
    }
  std::vector<std::uint8_t>().swap(held);
  const std::size_t m = sl.whole.size();

  // Particles, every field, in the whole state's order.
  Particles& q = sl.state.particles;
  q.reserve(m);
  {
    auto dst = q.double_arrays();
    const auto src = p.double_arrays();
    for (std::size_t f = 0; f < dst.size(); ++f) {
      dst[f]->resize(m);
      for (std::size_t k = 0; k < m; ++k) (*dst[f])[k] = (*src[f])[sl.whole[k]];
    }
  }
  q.id.resize(m), q.material.resize(m), q.motion.resize(m);
  for (std::size_t k = 0; k < m; ++k) {
    const std::uint32_t a = sl.whole[k];
    q.id[k] = p.id[a], q.material[k] = p.material[a], q.motion[k] = p.motion[a];
  }
  // The layout over the slab's particles.
  Layout& L = sl.layout;
  L.rank_begin = wl.rank_begin;
  L.row_begin = wl.row_begin, L.row_end = wl.row_end;
  L.global.resize(m);
  L.owned.resize(m);
  for (std::size_t k = 0; k < m; ++k) L.global[k] = wl.global[sl.whole[k]], L.owned[k] = wl.owned[sl.whole[k]];
  L.local.reserve(wl.local.size());
  for (std::uint32_t a : wl.local) L.local.push_back(slab_of[a]);

  // Bonds with both ends in the slab, in table order.
  std::size_t t = 0;
  whole.bonds.for_each([&](const auto& b) {
    using Table = std::decay_t<decltype(b)>;
    Table& d = std::get<Table>(sl.state.bonds.tables);
    sl.whole_bonds[t] = b.size();
    std::vector<std::uint32_t>& bw = sl.bond_whole[t++];
    for (std::size_t k = 0; k < b.size(); ++k) {
      const std::uint32_t i = slab_of[b.i[k]], j = slab_of[b.j[k]];
      if (i == kNone || j == kNone) continue;
      bw.push_back(static_cast<std::uint32_t>(k));
      d.id_i.push_back(b.id_i[k]), d.id_j.push_back(b.id_j[k]);
      d.i.push_back(i), d.j.push_back(j);
      d.intact.push_back(b.intact[k]);
      for (std::size_t c = 0; c < d.col.size(); ++c) d.col[c].push_back(b.col[c][k]);
    }
  });
  // Candidate contacts with both ends in the slab, with their history (System rebuilds the list
  // from them, carrying the history by id pair).
  const Contacts& c = whole.contacts;
  Contacts& e = sl.state.contacts;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const std::uint32_t i = slab_of[c.i[k]], j = slab_of[c.j[k]];
    if (i == kNone || j == kNone) continue;
    e.i.push_back(i), e.j.push_back(j);
    e.dtx.push_back(c.dtx[k]), e.dty.push_back(c.dty[k]), e.dtz.push_back(c.dtz[k]);
  }
  e.built_with_contact_radius = c.built_with_contact_radius;
  e.history_zero = false;
  sl.x_made.assign(q.x.begin(), q.x.end());
  return sl;
}

double max_drift_m(const Slab& sl) {
  const Particles& p = sl.state.particles;
  double d = 0;
  for (std::size_t k = 0; k < p.size(); ++k)
    if (sl.layout.owned[k]) d = std::max(d, std::fabs(p.x[k] - sl.x_made[k]));
  return mpi_max(d);
}

std::vector<double> pack_owned(const Slab& sl) {
  const State& s = sl.state;
  const Particles& p = s.particles;
  const std::vector<std::uint8_t>& own = sl.layout.owned;
  std::vector<double> out;
  std::size_t np = 0;
  for (std::uint8_t o : own) np += o != 0;
  out.reserve(1 + np * kParticleDoubles);
  out.push_back(as_double(np));
  const auto arrays = p.double_arrays();
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (!own[k]) continue;
    out.push_back(as_double(sl.whole[k]));
    for (const auto* a : arrays) out.push_back((*a)[k]);
    out.push_back(static_cast<double>(p.id[k]));
    out.push_back(as_double(p.material[k]));
    out.push_back(as_double(static_cast<std::uint8_t>(p.motion[k])));
  }
  std::size_t t = 0;
  s.bonds.for_each([&](const auto& b) {
    const std::vector<std::uint32_t>& bw = sl.bond_whole[t++];
    std::size_t nb = 0;
    for (std::size_t k = 0; k < b.size(); ++k) nb += own[b.i[k]] != 0;
    out.push_back(as_double(nb));
    for (std::size_t k = 0; k < b.size(); ++k) {
      if (!own[b.i[k]]) continue;
      out.push_back(as_double(bw[k]));
      out.push_back(as_double(sl.whole[b.i[k]])), out.push_back(as_double(sl.whole[b.j[k]]));
      out.push_back(static_cast<double>(b.id_i[k])), out.push_back(static_cast<double>(b.id_j[k]));
      out.push_back(as_double(b.intact[k]));
      for (std::size_t c = 0; c < b.col.size(); ++c) out.push_back(b.col[c][k]);
    }
  });
  const Contacts& c = s.contacts;
  std::size_t nc = 0;
  for (std::size_t k = 0; k < c.size(); ++k) nc += own[c.i[k]] != 0;
  out.push_back(as_double(nc));
  for (std::size_t k = 0; k < c.size(); ++k) {
    if (!own[c.i[k]]) continue;
    out.push_back(as_double(sl.whole[c.i[k]])), out.push_back(as_double(sl.whole[c.j[k]]));
    out.push_back(c.dtx[k]), out.push_back(c.dty[k]), out.push_back(c.dtz[k]);
  }
  return out;
}

State without_particles(const State& s) {
  State w;
  w.bodies = s.bodies;
  w.step = s.step;
  w.time_s = s.time_s;
  w.use_contact_radius = s.use_contact_radius;
  w.energy = s.energy;
  return w;
}

State begin_whole(const Slab& sl) {
  State w = without_particles(sl.state);
  Particles& p = w.particles;
  const std::size_t n = sl.whole_particles;
  for (auto* a : p.double_arrays()) a->resize(n);
  p.id.resize(n), p.material.resize(n), p.motion.resize(n);
  std::size_t t = 0;
  w.bonds.for_each([&](auto& b) {
    const std::size_t nb = sl.whole_bonds[t++];
    b.id_i.resize(nb), b.id_j.resize(nb), b.i.resize(nb), b.j.resize(nb), b.intact.resize(nb);
    for (auto& c : b.col) c.resize(nb);
  });
  w.contacts.built_with_contact_radius = sl.state.contacts.built_with_contact_radius;
  return w;
}

void unpack_owned(const std::vector<double>& buf, State& w) {
  std::size_t at = 0;
  auto next = [&] {
    if (at >= buf.size()) throw std::logic_error("unpack_owned: the buffer ends early");
    return buf[at++];
  };
  Particles& p = w.particles;
  const auto arrays = p.double_arrays();
  const std::size_t np = as_index(next());
  for (std::size_t k = 0; k < np; ++k) {
    const std::size_t a = as_index(next());
    if (a >= p.size()) throw std::logic_error("unpack_owned: a particle outside the whole state");
    for (auto* f : arrays) (*f)[a] = next();
    p.id[a] = static_cast<std::int64_t>(next());
    p.material[a] = static_cast<std::uint16_t>(next());
    p.motion[a] = static_cast<Motion>(static_cast<std::uint8_t>(next()));
  }
  w.bonds.for_each([&](auto& b) {
    const std::size_t nb = as_index(next());
    for (std::size_t k = 0; k < nb; ++k) {
      const std::size_t q = as_index(next());
      if (q >= b.size()) throw std::logic_error("unpack_owned: a bond outside its table");
      b.i[q] = static_cast<std::uint32_t>(next()), b.j[q] = static_cast<std::uint32_t>(next());
      b.id_i[q] = static_cast<std::int64_t>(next()), b.id_j[q] = static_cast<std::int64_t>(next());
      b.intact[q] = static_cast<std::uint8_t>(next());
      for (auto& c : b.col) c[q] = next();
    }
  });
  Contacts& c = w.contacts;
  const std::size_t nc = as_index(next());
  for (std::size_t k = 0; k < nc; ++k) {
    c.i.push_back(static_cast<std::uint32_t>(next())), c.j.push_back(static_cast<std::uint32_t>(next()));
    c.dtx.push_back(next()), c.dty.push_back(next()), c.dtz.push_back(next());
  }
  c.history_zero = false;
  if (at != buf.size()) throw std::logic_error("unpack_owned: the buffer is longer than its counts");
}

void end_whole(State& w) {
  Contacts& c = w.contacts;
  const Particles& p = w.particles;
  std::vector<std::size_t> order(c.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const std::int64_t ia = p.id[c.i[a]], ib = p.id[c.i[b]];
    return ia != ib ? ia < ib : p.id[c.j[a]] < p.id[c.j[b]];
  });
  auto permute = [&](auto& v) {
    std::decay_t<decltype(v)> out(v.size());
    for (std::size_t k = 0; k < order.size(); ++k) out[k] = v[order[k]];
    v.swap(out);
  };
  permute(c.i), permute(c.j), permute(c.dtx), permute(c.dty), permute(c.dtz);
}

State gather_whole(const Slab& sl) {
  const int rank = mpi_rank(), ranks = mpi_size();
  if (rank != 0) {
    const std::vector<double> buf = pack_owned(sl);
    const unsigned long long count = buf.size();
    MPI_Send(&count, 1, MPI_UNSIGNED_LONG_LONG, 0, 0, PETSC_COMM_WORLD);
    // In pieces below 2^31 doubles (MPI's counts are ints).
    constexpr std::size_t kPiece = std::size_t{1} << 28;
    for (std::size_t off = 0; off < buf.size(); off += kPiece)
      MPI_Send(buf.data() + off, static_cast<int>(std::min(kPiece, buf.size() - off)), MPI_DOUBLE,
               0, 1, PETSC_COMM_WORLD);
    return without_particles(sl.state);
  }
  State w = begin_whole(sl);
  unpack_owned(pack_owned(sl), w);
  // One rank's share at a time: rank 0 never holds more than one of them besides the whole.
  for (int r = 1; r < ranks; ++r) {
    unsigned long long count = 0;
    MPI_Recv(&count, 1, MPI_UNSIGNED_LONG_LONG, r, 0, PETSC_COMM_WORLD, MPI_STATUS_IGNORE);
    std::vector<double> buf(count);
    constexpr std::size_t kPiece = std::size_t{1} << 28;
    for (std::size_t off = 0; off < buf.size(); off += kPiece)
      MPI_Recv(buf.data() + off, static_cast<int>(std::min<std::size_t>(kPiece, buf.size() - off)),
               MPI_DOUBLE, r, 1, PETSC_COMM_WORLD, MPI_STATUS_IGNORE);
    unpack_owned(buf, w);
  }
  end_whole(w);
  return w;
}

}  // namespace flexdem::quasi_static
