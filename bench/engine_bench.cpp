#include "engine_bench.hpp"

#include "core/parallel.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <random>
#include <stdexcept>
#include <cstdlib>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "core/model.hpp"
#include "core/state.hpp"
#include "io/state_file.hpp"
#include "neighbor/verlet_list.hpp"
#include "scene/bonding.hpp"
#include "step/engine.hpp"

namespace flexdem::bench {

State make_bench_beam(const Model& m, std::uint64_t seed, std::size_t target,
                      double cross_section_scale) {
  const double W = 235e-6 * cross_section_scale, H = 256e-6 * cross_section_scale;
  // BCC: 8 nearest neighbours at a_nn and 6 more at 1.155 a_nn, both within the 12 um gap, so
  // each site has 14 bond partners, close to the ~13 of a random dense packing.
  const double a_nn = 32.0e-6;
  const double c = a_nn * 2.0 / std::sqrt(3.0);  // cubic cell edge
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jit(-1.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  State s;
  const double basis[2][3] = {{0, 0, 0}, {0.5, 0.5, 0.5}};
  const double jitter = 0.03 * a_nn;
  // A BCC block with the beam's cross-section, as long as 9,500 sites need.
  const int ny = std::max(1, static_cast<int>(std::lround(W / c)));
  const int nz = std::max(1, static_cast<int>(std::lround(H / c)));
  const int nx = static_cast<int>(target / (2 * ny * nz)) + 1;
  std::vector<Vec3> sites;
  for (int ix = 0; ix < nx; ++ix)
    for (int iy = 0; iy < ny; ++iy)
      for (int iz = 0; iz < nz; ++iz)
        for (const auto& b : basis)
          sites.push_back(Vec3{(ix + b[0] - 0.5 * nx) * c, (iy + b[1] - 0.5 * ny) * c,
                               (iz + b[2] - 0.5 * nz) * c});
  std::sort(sites.begin(), sites.end(), [](const Vec3& u, const Vec3& v) {
    return u.x != v.x ? u.x < v.x : (u.y != v.y ? u.y < v.y : u.z < v.z);
  });
  sites.resize(std::min(target, sites.size()));
  const double d50 = 31e-6, sig = 0.1;
  for (std::size_t k = 0; k < sites.size(); ++k) {
    double z;
    do z = gauss(rng);
    while (std::fabs(z) > 2.5);
    const double d = d50 * std::exp(sig * z);
    const Vec3 q = sites[k] + Vec3{jit(rng), jit(rng), jit(rng)} * jitter;
    s.particles.add(static_cast<std::int64_t>(k), q, 0.5 * d, 0.5 * d,
                    m.materials[0].density_kg_m3);
  }
  // Candidate pairs within a 12 um surface gap (Verlet search with skin = 12 um, no exclusions).
  const double max_gap = 12e-6;
  Contacts cand;
  verlet_rebuild(s.particles, Partners{}, max_gap, false, cand);
  // Shrink radii so no pair overlaps physically (keeps the packing stress-free).
  auto& p = s.particles;
  for (std::size_t k = 0; k < cand.size(); ++k) {
    const auto i = cand.i[k], j = cand.j[k];
    const double dist = norm(p.pos(j) - p.pos(i));
    const double excess = p.radius[i] + p.radius[j] - (dist - 0.2e-6);
    if (excess > 0) {
      p.radius[i] -= 0.5 * excess, p.radius[j] -= 0.5 * excess;
    }
  }
  for (std::size_t k = 0; k < p.size(); ++k) {
    p.contact_radius[k] = p.radius[k];
    const double r = p.radius[k];
    const double mass = m.materials[0].density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    p.inv_mass[k] = 1.0 / mass;
    p.inv_inertia[k] = 1.0 / (0.4 * mass * r * r);
  }
  const double kn = 1e15, kt = kn / 1.16, rb = 11e-6;
  const double Estar = m.pp(0, 0).E_star_Pa;
  for (std::size_t k = 0; k < cand.size(); ++k) {
    const auto i = cand.i[k], j = cand.j[k];
    const Vec3 d = p.pos(j) - p.pos(i);
    const double dist = norm(d);
    if (dist - p.radius[i] - p.radius[j] > max_gap) continue;
    const double Rs = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
    const Vec3 n = d / dist;
    s.bonds.parallel().add(p.id[i], p.id[j], i, j, kn, kt, rb, 4.0 / 3.0 * Estar * std::sqrt(Rs), n.x, n.y,
                n.z);
  }
  s.bonds.parallel().sort_by_ids();
  // Small random velocities so the bonds carry changing loads (a bending beam is never at rest).
  std::normal_distribution<double> vel(0.0, 1e-3);
  for (std::size_t k = 0; k < p.size(); ++k) {
    p.set_vel(k, {vel(rng), vel(rng), vel(rng)});
    p.set_omega(k, Vec3{vel(rng), vel(rng), vel(rng)} / p.radius[k]);
  }
  return s;
}

namespace {

/// A generated specimen (a random dense packing from `flexdem generate`), re-bonded by the same
/// 12 um surface-gap rule as the lattice beam, with the reference bond parameters and the same
/// small random velocities.
State load_bench_specimen(const Model& m, const std::string& path, std::uint64_t seed) {
  io::StateFile f = io::read_state(path);
  State s;
  s.particles = std::move(f.particles);
  auto& p = s.particles;
  for (std::size_t k = 0; k < p.size(); ++k) {
    p.material[k] = 0;
    p.contact_radius[k] = p.radius[k];
  }
  BondSpec bs;
  bs.kn_N_m3 = 1e15, bs.kt_N_m3 = 1e15 / 1.16, bs.radius_m = 11e-6;
  bs.rule = "gap", bs.max_gap_m = 12e-6;
  create_bonds(m, s, bs);
  if (s.bonds.size() == 0)
    throw std::runtime_error(fmt::format(
        "{}: no two particles lie within the 12 um surface gap, so there is no bond to time", path));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> vel(0.0, 1e-3);
  for (std::size_t k = 0; k < p.size(); ++k) {
    p.set_vel(k, {vel(rng), vel(rng), vel(rng)});
    p.set_omega(k, Vec3{vel(rng), vel(rng), vel(rng)} / p.radius[k]);
  }
  return s;
}

struct Timing {
  double us_per_step = 0;
  StageTimes stages;
  std::uint64_t hash = 0;
};

Timing time_steps(const Model& m, const State& initial, int threads, std::int64_t warmup,
                  std::int64_t steps) {
  parallel::set_threads(threads);
  State s = initial;
  Engine e(m, s);
  e.run(warmup);
  e.enable_timing(true);
  const auto t0 = std::chrono::steady_clock::now();
  e.run(steps);
  const auto t1 = std::chrono::steady_clock::now();
  Timing t;
  t.us_per_step = std::chrono::duration<double, std::micro>(t1 - t0).count() /
                  static_cast<double>(steps);
  t.stages = e.stage_times();
  t.hash = state_hash(s);
  return t;
}

}  // namespace

int run_engine_bench(const EngineBenchOptions& opt) {
  Model m;
  m.materials.push_back(Material{});
  m.dt_s = 3e-10;
  m.neighbor_skin_m = 1e-6;
  m.finalize_pairs(0.9, 0.5);
  const auto tb0 = std::chrono::steady_clock::now();
  State s = opt.specimen.empty() ? make_bench_beam(m, opt.seed, opt.particles)
                                  : load_bench_specimen(m, opt.specimen, opt.seed);
  if (opt.failure_check) {
    // Finite strengths far beyond any load: the bond stage checks every bond every step (the
    // cost being measured) and none breaks, so the run is the same as without.
    using L = Bonds::Law;
    Bonds& b = s.bonds.parallel();
    b.col[L::col_sigma_c].assign(b.size(), 1e30);
    b.col[L::col_tau_c].assign(b.size(), 1e30);
  }
  const double build_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - tb0).count();
  const std::size_t np = s.particles.size(), nb = s.bonds.size();
  fmt::print("flexdem bench engine: {} particles, {} bonds ({:.2f} per particle), dt = {:.3g} s, "
             "{} timed steps after {} warm-up (built in {:.2f} s){}\n",
             np, nb, static_cast<double>(nb) / static_cast<double>(np), m.dt_s, opt.steps,
             opt.warmup, build_s, opt.failure_check ? "; bond failure check on" : "");
  const int max_threads = parallel::available_cpus();
  const Timing t1 = time_steps(m, s, 1, opt.warmup, opt.steps);
  const Timing t2 = time_steps(m, s, std::min(2, max_threads), opt.warmup, opt.steps);
  auto report = [&](const char* label, const Timing& t) {
    const double steps = static_cast<double>(opt.steps);
    const auto us = [&](double sec) { return sec / steps * 1e6; };
    fmt::print("{}: {:.1f} us/step, {:.1f} ns per bond update (bond stage), {:.3g} particle-steps/s\n",
               label, t.us_per_step, t.stages.bonds / steps / static_cast<double>(nb) * 1e9,
               static_cast<double>(np) / (t.us_per_step * 1e-6));
    fmt::print("  where the time goes [us/step]: integrate {:.1f}, neighbours {:.1f}, contacts "
               "{:.1f}, bonds {:.1f}, gather {:.1f}, supports+damping {:.1f}\n",
               us(t.stages.integrate), us(t.stages.neighbors), us(t.stages.contacts),
               us(t.stages.bonds), us(t.stages.gather), us(t.stages.supports));
  };
  report("1 thread ", t1);
  report("2 threads", t2);
  fmt::print("state hash after the run: 1 thread {}, 2 threads {} ({})\n", hash_hex(t1.hash),
             hash_hex(t2.hash), t1.hash == t2.hash ? "identical" : "DIFFERENT");
  const std::string json = fmt::format(
      "{{\"n_particles\": {}, \"n_bonds\": {}, \"us_per_step_1_thread\": {:.2f}, "
      "\"us_per_step_2_threads\": {:.2f}, \"ns_per_bond_update_1_thread\": {:.2f}, "
      "\"steps\": {}, \"dt_s\": {:.3g}, \"hash_identical\": {}}}",
      np, nb, t1.us_per_step, t2.us_per_step,
      t1.stages.bonds / static_cast<double>(opt.steps) / static_cast<double>(nb) * 1e9, opt.steps,
      m.dt_s, t1.hash == t2.hash ? "true" : "false");
  if (!opt.json_path.empty()) std::ofstream(opt.json_path) << json << "\n";
  fmt::print("{}\n", json);
  return 0;
}

}  // namespace flexdem::bench
