// Energy conservation of the integrator and the contact law (spec §6 "Energy"): with e = 1,
// mu = 0 and no bonds, a dense random assembly of colliding spheres runs for 10^5 steps at
// dt <= 1/60 of the Hertz contact duration. Its total energy drifts less than 1e-3 of the initial
// total, and halving dt cuts the drift at least 3x (velocity Verlet is second order: about 4x).
//
// The drift is max |E(t) - E0| / E0 over samples every 100 steps (every 200 at dt/2: the same
// times). It has two parts: the O(dt^2) excursion of contacts in progress, and the sum of the
// small residuals each collision leaves behind. Those residuals have random signs and scale as
// about dt^2.5 (the Hertz force is not smooth at first touch: measured on a single collision).
// The two runs are chaotic gases that drift apart, so the ratio of their maxima is a statistic
// of two realisations: at dt = tc/60 it scattered 2.5-4.0 over 8 seeds, because the residual sum
// is as large as the excursion; at dt = tc/120 (used here) it was 2.9-5.1, mean 4.0, over 24
// seeds. The seed below was fixed before that survey.
#include <gtest/gtest.h>
#include "core/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <utility>

#include "analysis/energy.hpp"
#include "step/engine.hpp"
#include "support/scenes.hpp"

namespace flexdem {
namespace {

constexpr double kRho = 3980.0;
constexpr int kN = 150;  // spheres
constexpr double kRmin = 10e-6, kRmax = 20e-6;
constexpr double kBox = 200e-6;             // cube side: solid fraction about 0.30
constexpr double kVmin = 0.5, kVmax = 1.0;  // speeds [m/s]

/// Six frictionless e = 1 walls closing [0, kBox]^3, and kN polydisperse spheres placed at random
/// without overlap, with random velocities. Rotations stay at rest (mu = 0: no torque acts).
void build(Model& m, State& s) {
  for (int ax = 0; ax < 3; ++ax)
    for (int side = 0; side < 2; ++side) {
      Vec3 n, p;
      (ax == 0 ? n.x : ax == 1 ? n.y : n.z) = side == 0 ? 1.0 : -1.0;
      (ax == 0 ? p.x : ax == 1 ? p.y : p.z) = side == 0 ? 0.0 : kBox;
      m.bodies.push_back(
          BodyShape{.name = "wall", .kind = BodyKind::plane, .normal = n, .restitution = 1.0});
      BodyState bs;
      bs.position = p;
      s.bodies.push_back(bs);
    }
  m.finalize_pairs(1.0, 0.0);
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<Vec3> pos;
  std::vector<double> rad;
  while (static_cast<int>(pos.size()) < kN) {
    const double r = kRmin + (kRmax - kRmin) * u01(rng);
    const Vec3 c{r + (kBox - 2 * r) * u01(rng), r + (kBox - 2 * r) * u01(rng),
                 r + (kBox - 2 * r) * u01(rng)};
    bool free = true;
    for (std::size_t k = 0; k < pos.size() && free; ++k) free = norm(c - pos[k]) > r + rad[k];
    if (!free) continue;
    pos.push_back(c), rad.push_back(r);
  }
  std::normal_distribution<double> g01(0.0, 1.0);
  for (int k = 0; k < kN; ++k) {
    const std::size_t a = s.particles.add(1000 + 7 * k, pos[k], rad[k], rad[k], kRho);
    Vec3 dir{g01(rng), g01(rng), g01(rng)};
    dir = dir / norm(dir);
    s.particles.set_vel(a, dir * (kVmin + (kVmax - kVmin) * u01(rng)));
  }
}

/// Shortest Hertz contact duration in the assembly: two of the smallest spheres meeting head-on
/// at twice the largest speed (walls are slower to bounce off: m* = m, R* = r, speed <= vmax).
double shortest_contact_time(const Model& m) {
  const double mass = kRho * 4.0 / 3.0 * std::numbers::pi * std::pow(kRmin, 3);
  const double ms = 0.5 * mass, Rs = 0.5 * kRmin, v = 2 * kVmax, Es = m.pp(0, 0).E_star_Pa;
  return 2.868 * std::pow(ms * ms / (Rs * Es * Es * v), 0.2);
}

std::string fmt_g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

struct GasRun {
  double drift = 0;       // max |E(t) - E0| / E0 over the samples
  int collisions = 0;     // particle–particle contacts that began during the run
  double dissipated = 0;  // integrated by the step, relative to E0; zero up to rounding
};

GasRun run_gas(double dt, std::int64_t steps, std::int64_t sample_every) {
  Model m = testing::alumina_model(dt, 1.0, 0.0);
  State s;
  build(m, s);
  Engine e(m, s);
  update_energy(m, s);
  EXPECT_EQ(s.energy.contact_elastic, 0.0);  // placed without overlap
  const double E0 = s.energy.total();
  GasRun out;
  std::set<std::pair<std::int64_t, std::int64_t>> touching, now;
  const std::int64_t probe = std::max<std::int64_t>(1, sample_every / 5);  // contacts last >= 120
  e.run(steps, [&](const State& st) {
    if (st.step % probe == 0) {
      now.clear();
      const Particles& p = st.particles;
      for (std::size_t k = 0; k < st.contacts.size(); ++k) {
        const std::uint32_t i = st.contacts.i[k], j = st.contacts.j[k];
        if (norm(p.pos(j) - p.pos(i)) < p.radius[i] + p.radius[j]) now.emplace(p.id[i], p.id[j]);
      }
      for (const auto& q : now) out.collisions += touching.count(q) ? 0 : 1;
      std::swap(touching, now);
    }
    if (st.step % sample_every == 0) {
      update_energy(m, s);
      out.drift = std::max(out.drift, std::fabs(s.energy.total() - E0) / E0);
    }
  });
  // The wall law books its damping as (total - elastic) force, so e = 1 leaves rounding residue.
  out.dissipated = s.energy.dissipated / E0;
  EXPECT_EQ(s.energy.body_work, 0.0);  // the walls do not move
  return out;
}

TEST(EnergyConservation, elastic_frictionless_gas_conserves_energy_to_second_order_in_dt) {
  // 150 spheres: one thread is faster than two (barriers dominate); threads do not change the
  // result (test_determinism.cpp). The previous thread count is restored at the end.
  const int saved_threads = parallel::threads();
  parallel::set_threads(1);
  Model probe = testing::alumina_model(1.0);
  const double tc = shortest_contact_time(probe);
  const double dt = tc / 120;  // <= tc/60 as required; see the header for why not tc/60
  const GasRun coarse = run_gas(dt, 100000, 100);
  const GasRun fine = run_gas(0.5 * dt, 200000, 200);  // same simulated time, same sample times
  parallel::set_threads(saved_threads);

  // Many collisions happened (about one per sphere, 150-220 over the seeds surveyed), so the
  // contact law was exercised.
  EXPECT_GT(coarse.collisions, kN / 2);
  EXPECT_GT(fine.collisions, kN / 2);
  EXPECT_LT(std::fabs(coarse.dissipated), 1e-12);
  EXPECT_LT(std::fabs(fine.dissipated), 1e-12);
  EXPECT_LT(coarse.drift, 1e-3);
  EXPECT_GT(coarse.drift, 0.0);
  EXPECT_GE(coarse.drift / fine.drift, 3.0)
      << "drift " << coarse.drift << " at dt = tc/60, " << fine.drift << " at dt/2";
  RecordProperty("drift_dt", fmt_g(coarse.drift));
  RecordProperty("drift_half_dt", fmt_g(fine.drift));
  RecordProperty("collisions", std::to_string(coarse.collisions));
}

}  // namespace
}  // namespace flexdem
