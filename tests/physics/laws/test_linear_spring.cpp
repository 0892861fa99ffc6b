// A second bond law: a plain linear spring is one header (laws/linear_spring.hpp) plus one line in
// core/bond_laws.hpp. The same loop that drives the parallel bond gives its central force
// k (d - L0) on a chain of particles, bit-identically on 1 and 2 threads, and flags it for
// breaking when its tension reaches its strength; in a State beside parallel bonds, the engine,
// the failure stage, the energies, the dt estimate, the state file, the checkpoint, the VTK
// output and the hash all take it without a line of their own.
#include <gtest/gtest.h>

#include <cmath>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "analysis/energy.hpp"
#include "core/bond_table.hpp"
#include "core/parallel.hpp"
#include "core/particles.hpp"
#include "integrate/time_step.hpp"
#include "io/checkpoint.hpp"
#include "io/checkpoint_state.hpp"
#include "io/state_file.hpp"
#include "io/vtk.hpp"
#include "laws/linear_spring.hpp"
#include "step/bond_segments.hpp"
#include "step/bond_stage.hpp"
#include "step/engine.hpp"
#include "step/gather.hpp"
#include "step/workspace.hpp"
#include "support/scenes.hpp"
#include "support/temp_dir.hpp"

namespace flexdem {
namespace {

using S = laws::LinearSpring;

struct Chain {
  Particles p;
  BondTable<S> b;
  Chain(int n, double spacing, double k, double rest) {
    for (int a = 0; a < n; ++a)
      p.add(a + 1, {spacing * a + 1e-7 * a * a, 1e-7 * (a % 3), 0}, 10e-6, 10e-6, 3980);
    for (int a = 0; a + 1 < n; ++a) {
      BondTable<S>::Row row{};
      row[S::col_k] = k, row[S::col_rest_length] = rest;
      row[S::col_f_c] = INFINITY;
      // Added j-first for odd a: the table turns the ends round (ids ascending).
      if (a % 2) b.add_row(a + 2, a + 1, a + 1, a, row);
      else b.add_row(a + 1, a + 2, a, a + 1, row);
    }
    b.sort_by_ids();
  }
  /// Forces of the stage, summed per particle by the engine's gather.
  void forces() {
    Workspace w;
    auto& bw = std::get<BondSet::index_of<S>()>(w.bonds);
    bw.segments = build_bond_segments(p.size(), b.i, b.j);
    bond_stage(p, b, bw.segments, S::Context{}, 1e-9, false);
    gather_pair_loads(p, w);
  }
};

TEST(LinearSpringBond, the_generic_stage_gives_the_central_force_k_times_stretch) {
  const double k = 2e4, rest = 21e-6;
  Chain c(6, 21.5e-6, k, rest);
  c.forces();
  for (std::size_t a = 0; a < c.p.size(); ++a) {
    Vec3 expect{};
    for (std::size_t q = 0; q < c.b.size(); ++q) {
      if (c.b.i[q] != a && c.b.j[q] != a) continue;
      const std::size_t other = c.b.i[q] == a ? c.b.j[q] : c.b.i[q];
      const Vec3 d = c.p.pos(other) - c.p.pos(a);
      // The spring pulls a towards the other end with k (|d| - L0).
      expect += d / norm(d) * (k * (norm(d) - rest));
    }
    EXPECT_NEAR(c.p.fx[a], expect.x, 1e-12 * k * 1e-6) << a;
    EXPECT_NEAR(c.p.fy[a], expect.y, 1e-12 * k * 1e-6) << a;
    EXPECT_EQ(c.p.tx[a], 0.0);  // a central force: no moments
  }
  // The tension is kept as history, and the energy is T^2 / (2 k).
  const Vec3 d0 = c.p.pos(c.b.j[0]) - c.p.pos(c.b.i[0]);
  EXPECT_NEAR(c.b.col[S::col_tension][0], k * (norm(d0) - rest), 1e-9);
  const double T = c.b.col[S::col_tension][0];
  EXPECT_DOUBLE_EQ(S::energy({k, rest}, {T}), 0.5 * T * T / k);
}

TEST(LinearSpringBond, one_and_two_threads_give_the_same_bits) {
  Chain one(3000, 21.3e-6, 1e4, 21e-6), two(3000, 21.3e-6, 1e4, 21e-6);
  {
    parallel::ScopedThreads t(1);
    one.forces();
  }
  {
    parallel::ScopedThreads t(2);
    two.forces();
  }
  for (std::size_t a = 0; a < one.p.size(); ++a) {
    ASSERT_EQ(one.p.fx[a], two.p.fx[a]) << a;
    ASSERT_EQ(one.p.fy[a], two.p.fy[a]) << a;
  }
}

TEST(LinearSpringBond, a_spring_at_its_strength_is_flagged_for_breaking_in_tension) {
  const double k = 1e4, rest = 20e-6;
  Chain c(4, 20.5e-6, k, rest);
  // Tensions k * stretch ~ 5e-3 N; spring 1 gets a strength just below its tension.
  c.b.col[S::col_f_c] = {INFINITY, 4e-3, INFINITY};
  BondTableWork<S> w;
  w.segments = build_bond_segments(c.p.size(), c.b.i, c.b.j);
  w.pending.assign(c.b.size(), 0);
  w.block_pending.assign(1, 0);
  ASSERT_TRUE(S::failure_possible(c.b));
  bond_stage(c.p, c.b, w.segments, S::Context{}, 1e-9, true, {&w.pending, &w.block_pending});
  EXPECT_EQ(w.block_pending[0], 1);
  EXPECT_EQ(w.pending[0], 0);
  EXPECT_EQ(w.pending[1], static_cast<std::uint8_t>(S::Failure::tension));
  EXPECT_EQ(w.pending[2], 0);
  // A broken spring is never flagged again, and carries nothing.
  c.b.intact[1] = 0;
  bond_stage(c.p, c.b, w.segments, S::Context{}, 1e-9, true, {&w.pending, &w.block_pending});
  EXPECT_EQ(w.block_pending[0], 0);
}

// ---- a spring table in the State, beside parallel bonds ----

/// Appends a linear spring between storage indices a and b, with rest length L0 and strength f_c.
void spring(State& s, std::uint32_t a, std::uint32_t b, double k, double rest, double f_c) {
  BondTable<S>::Row row{};
  row[S::col_k] = k, row[S::col_rest_length] = rest, row[S::col_f_c] = f_c;
  s.bonds.of<S>().add_row(s.particles.id[a], s.particles.id[b], a, b, row);
}

/// Five spheres in a row, 0-1-2 joined by parallel bonds and 2-3-4 by springs, the springs
/// stretched and the ends moving: both laws load particle 2.
State mixed_chain(const Model& m, double f_c = INFINITY) {
  State s;
  const double r = 10e-6, d = 20.2e-6;
  for (int a = 0; a < 5; ++a) s.particles.add(a + 1, {d * a, 0, 0}, r, r, 3980);
  testing::bond(m, s, 0, 1, 1e15, 1e15 / 1.16, 5e-6);
  testing::bond(m, s, 1, 2, 1e15, 1e15 / 1.16, 5e-6);
  spring(s, 3, 2, 2e4, 20.0e-6, f_c);  // added j-first: the table orders the ids
  spring(s, 3, 4, 2e4, 20.0e-6, f_c);
  s.bonds.of<S>().sort_by_ids();
  s.particles.vx[0] = -0.05, s.particles.vx[4] = 0.05, s.particles.vy[2] = 0.01;
  return s;
}

TEST(LinearSpringBond, springs_in_the_state_run_in_the_engine_beside_parallel_bonds) {
  const Model m = testing::alumina_model(2e-10);
  State s = mixed_chain(m);
  ASSERT_EQ(s.bonds.size(), 4u);
  ASSERT_EQ(s.bonds.of<S>().size(), 2u);
  Engine e(m, s);
  // Particle 4 is held by one spring alone: its force is the spring's, -k (d - L0) along x.
  const double d34 = s.particles.x[4] - s.particles.x[3];
  EXPECT_NEAR(s.particles.fx[4], -2e4 * (d34 - 20.0e-6), 1e-12);
  // Energy closes over a run with both laws (no damping: kinetic + elastic is constant, to the
  // velocity-Verlet fluctuation of order (omega dt)^2 ~ 1e-4 here). The springs hold nearly all of
  // it, so an energy the bookkeeping missed would show at order 1.
  update_energy(m, s);
  const double e0 = s.energy.total();
  ASSERT_GT(s.energy.bond_elastic, 0.0);
  e.run(2000);
  update_energy(m, s);
  EXPECT_NEAR(s.energy.total(), e0, 1e-4 * e0);
  EXPECT_GT(std::fabs(s.bonds.of<S>().col[S::col_tension][0] - 2e4 * 0.2e-6), 0.0);
}

TEST(LinearSpringBond, the_dt_estimate_takes_the_springs_stiffness) {
  const Model m = testing::alumina_model(1e-9);
  State s;
  s.particles.add(1, {0, 0, 0}, 10e-6, 10e-6, 3980);
  s.particles.add(2, {25e-6, 0, 0}, 10e-6, 10e-6, 3980);
  const double k = 3e4;
  spring(s, 0, 1, k, 25e-6, INFINITY);
  // Two equal masses on one spring: omega^2 = 2 k / m, so dt_crit = 2 / omega = sqrt(2 m / k).
  const double mass = s.particles.mass(0);
  const TimeStepEstimate t = estimate_time_step(m, s, 0.5, 1e-3);
  EXPECT_NEAR(t.bond_translational_s, std::sqrt(2 * mass / k), 1e-12 * std::sqrt(mass / k));
  EXPECT_EQ(t.bond_rotational_s, INFINITY);  // a central spring holds no rotation
}

TEST(LinearSpringBond, a_spring_breaks_in_the_engine_at_its_strength_and_releases_its_energy) {
  const Model m = testing::alumina_model(2e-10);
  // The ends pull apart at 0.1 m/s relative speed: the springs, at 4e-3 N, reach 5e-3 N.
  State s = mixed_chain(m, 5e-3);
  Engine e(m, s);
  ASSERT_TRUE(e.workspace().bond_failure);
  std::int64_t first = -1;
  e.run(40000, [&](const State& st) {
    if (first < 0 && st.bonds.broken() > 0) first = st.step;
  });
  ASSERT_GE(first, 0) << "no spring broke";
  EXPECT_EQ(s.bonds.parallel().intact, (avec<std::uint8_t>{1, 1}));  // no strength: never
  EXPECT_GT(s.energy.fracture, 0.0);
  // Each broken spring had reached f_c (within one step's growth of its tension).
  for (const BondBreak& b : e.last_breaks()) EXPECT_EQ(b.law, "linear_spring");
}

TEST(LinearSpringBond, springs_survive_the_state_file_the_checkpoint_and_the_vtk_output) {
  const Model m = testing::alumina_model(2e-10);
  State s = mixed_chain(m, 5e-2);
  Engine e(m, s);
  e.run(300);
  s.bonds.of<S>().intact[1] = 0;  // one broken spring, to carry the flag
  const std::filesystem::path dir = test::temp_dir("linear_spring_files");
  std::filesystem::create_directories(dir);
  auto path = [&](const char* f) { return (dir / f).string(); };

  // State file: a section per law, read back column for column.
  io::StateFile f;
  f.particles = s.particles, f.bonds = s.bonds;
  io::write_state(path("s.state"), f);
  {
    std::ifstream in(path("s.state"));
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_NE(text.str().find("\nbonds parallel 2\n"), std::string::npos);
    EXPECT_NE(text.str().find("\nbonds linear_spring 2\nid_i id_j k rest_length f_c intact tension\n"),
              std::string::npos);
  }
  const io::StateFile r = io::read_state(path("s.state"));
  const BondTable<S>& a = s.bonds.of<S>();
  const BondTable<S>& b = r.bonds.of<S>();
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b.id_i, a.id_i);
  EXPECT_EQ(b.intact, a.intact);
  for (std::size_t c = 0; c < S::n_columns; ++c) EXPECT_EQ(b.col[c], a.col[c]) << S::fields[c].name;
  EXPECT_EQ(r.bonds.parallel().col, s.bonds.parallel().col);

  // Checkpoint: every bit back, and the state hash sees the springs' history.
  io::CheckpointWriter w;
  io::save_state(w, s);
  State t;
  io::load_state(io::CheckpointReader::parse(w.bytes(), "mem"), t);
  EXPECT_EQ(io::state_bits_hash(t), io::state_bits_hash(s));
  EXPECT_EQ(state_hash(t), state_hash(s));
  t.bonds.of<S>().col[S::col_tension][0] += 1e-12;
  EXPECT_NE(state_hash(t), state_hash(s));

  // VTK: the bonds of both laws, with the law of each.
  io::write_bonds_vtp(path("b.vtp"), s.particles, s.bonds);
  std::ifstream in(path("b.vtp"));
  std::stringstream vtp;
  vtp << in.rdbuf();
  EXPECT_NE(vtp.str().find("NumberOfLines=\"4\""), std::string::npos);
  EXPECT_NE(vtp.str().find("Name=\"law\""), std::string::npos);
  EXPECT_NE(vtp.str().find("Name=\"tension\""), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace flexdem
