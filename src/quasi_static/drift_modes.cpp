#include "quasi_static/drift_modes.hpp"

#include <utility>

#include "core/dense_lu.hpp"
#include "core/errors.hpp"
#include "quasi_static/petsc_env.hpp"

namespace flexdem::quasi_static {

namespace {

/// x = G^-1 g for the rigid modes' small matrices, which are definite while the beam has
/// particles off every axis.
template <int N>
void solve_modes(const double (&G)[N][N], const double (&g)[N], double (&x)[N]) {
  if (!dense_solve<N>(G, g, x))
    throw NumericalError("the static solve's rigid-mode constraints are singular (a beam on one line?)");
}

}  // namespace

DriftModes::DriftModes(const Particles& p, const std::vector<std::uint8_t>& owned,
                       const std::vector<double>* q, std::vector<std::uint8_t> loose)
    : p_(p), q_(q), owned_(owned), loose_(std::move(loose)) {
  // Over every particle: each rank sums the particles it owns (with MPI it may hold ghosts too,
  // quasi_static/slab.hpp), then the ranks' sums are added.
  auto own = [&](std::size_t a) { return in(a); };
  double M = 0, mx = 0, my = 0, mz = 0;
  for (std::size_t a = 0; a < p.size(); ++a) {
    if (!own(a)) continue;
    const double mass = p.mass(a);
    M += mass, mx += mass * px(a), my += mass * py(a), mz += mass * pz(a);
  }
  M = mpi_sum(M), mx = mpi_sum(mx), my = mpi_sum(my), mz = mpi_sum(mz);
  X_ = mx / M, Y_ = my / M, Z_ = mz / M;
  // Gram matrix G = N^T M N of the modes.
  for (int r = 0; r < kModes; ++r)
    for (int c = 0; c < kModes; ++c) G_[r][c] = 0;
  for (std::size_t a = 0; a < p.size(); ++a) {
    if (!own(a)) continue;
    double n[kModes][6];
    mode(a, n);
    const double w[6] = {p.mass(a), p.mass(a), p.mass(a), p.inertia(a), p.inertia(a), p.inertia(a)};
    for (int r = 0; r < kModes; ++r)
      for (int c = 0; c < kModes; ++c)
        for (int d = 0; d < 6; ++d) G_[r][c] += n[r][d] * w[d] * n[c][d];
  }
  for (int r = 0; r < kModes; ++r)
    for (int c = 0; c < kModes; ++c) G_[r][c] = mpi_sum(G_[r][c]);
}

void DriftModes::mode(std::size_t a, double (&n)[kModes][6]) const {
  if (!loose_.empty() && loose_[a] != 0) {
    for (int k = 0; k < kModes; ++k)
      for (int d = 0; d < 6; ++d) n[k][d] = 0;
    return;
  }
  const double dx = px(a) - X_, dy = py(a) - Y_, dz = pz(a) - Z_;
  const double modes[kModes][6] = {
      {1, 0, 0, 0, 0, 0},      // translation in x
      {0, 1, 0, 0, 0, 0},      // translation in y
      {-dy, dx, 0, 0, 0, 1},   // yaw: turn about z through the centre of mass
      {0, -dz, dy, 1, 0, 0},   // roll: turn about x through the centre of mass
  };
  for (int k = 0; k < kModes; ++k)
    for (int d = 0; d < 6; ++d) n[k][d] = modes[k][d];
}

void DriftModes::project_displacement(std::vector<double>& q) const {
  // q <- q - N G^-1 N^T M q: the rigid part of q (in the mass metric) removed, as the explicit
  // drift removal removes the rigid part of the velocities (tests_virtual/bending.cpp).
  double g[kModes], x[kModes];
  for (int k = 0; k < kModes; ++k) g[k] = apply(q, k);
  solve_modes<kModes>(G_, g, x);
  for (std::size_t a = 0; a < p_.size(); ++a) {
    double n[kModes][6];
    mode(a, n);
    for (int d = 0; d < 6; ++d)
      for (int k = 0; k < kModes; ++k) q[6 * a + d] -= n[k][d] * x[k];
  }
}

void DriftModes::constraint(int k, std::vector<double>& c) const {
  c.assign(6 * p_.size(), 0.0);
  for (std::size_t a = 0; a < p_.size(); ++a) {
    double n[kModes][6];
    mode(a, n);
    for (int d = 0; d < 6; ++d) c[6 * a + d] = n[k][d] * (d < 3 ? p_.mass(a) : p_.inertia(a));
  }
}

double DriftModes::apply(const std::vector<double>& q, int k) const {
  auto own = [&](std::size_t a) { return in(a); };
  double v = 0;
  for (std::size_t a = 0; a < p_.size(); ++a) {
    if (!own(a)) continue;
    double n[kModes][6];
    mode(a, n);
    for (int d = 0; d < 6; ++d) v += n[k][d] * (d < 3 ? p_.mass(a) : p_.inertia(a)) * q[6 * a + d];
  }
  return mpi_sum(v);
}

void DriftModes::project_load(std::vector<double>& f) const {
  // f <- f - M N G^-1 N^T f: the loads of the constraints (their Lagrange multipliers) taken
  // out, the resultant spread as a rigid acceleration field would be.
  auto own = [&](std::size_t a) { return in(a); };
  double g[kModes] = {}, x[kModes];
  for (std::size_t a = 0; a < p_.size(); ++a) {
    if (!own(a)) continue;
    double n[kModes][6];
    mode(a, n);
    for (int k = 0; k < kModes; ++k)
      for (int d = 0; d < 6; ++d) g[k] += n[k][d] * f[6 * a + d];
  }
  for (double& v : g) v = mpi_sum(v);
  solve_modes<kModes>(G_, g, x);
  for (std::size_t a = 0; a < p_.size(); ++a) {
    if (!own(a)) continue;
    double n[kModes][6];
    mode(a, n);
    for (int d = 0; d < 6; ++d) {
      const double w = d < 3 ? p_.mass(a) : p_.inertia(a);
      for (int k = 0; k < kModes; ++k) f[6 * a + d] -= w * n[k][d] * x[k];
    }
  }
}

}  // namespace flexdem::quasi_static
