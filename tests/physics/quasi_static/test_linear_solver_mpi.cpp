// The iterative tangent inverse on two MPI processes (quasi_static/iterative_tangent.hpp): each rank passes the
// pairs with an end in its slab, as System::evaluate gives them, so a contact candidate that
// appears in one slab changes one rank's pattern only. Both ranks must still take the new
// pattern together (its set-up is collective) and solve as before. The test runs itself under
// `mpirun -n 2`; skipped, with a message, where mpirun is not installed.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "quasi_static/iterative_tangent.hpp"
#include "quasi_static/layout.hpp"
#include "quasi_static/petsc_env.hpp"
#include "quasi_static/system.hpp"
#include "support/scenes.hpp"
#include "support/temp_dir.hpp"

namespace flexdem {
namespace {

namespace qs = quasi_static;

bool have_mpirun() { return std::system("command -v mpirun > /dev/null 2>&1") == 0; }

std::string self_path() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
}

// On each of two ranks: a bonded 30 x 3 x 3 lattice beam with a ground stiffness, its pairs
// those with an end in the rank's slab; a solve; then an open candidate between the two
// particles of smallest x (rank 0's slab only) and a second solve, which must give the step of
// the first (the candidate has no springs).
void two_rank_scenario() {
  Model m = testing::alumina_model(0.0);
  State s;
  testing::bonded_lattice(m, s, {30, 3, 3}, 32e-6, 15e-6, 1e15, 1e15 / 1.16, 11e-6, 3e-6);
  m.finalize_pairs(0.9, 0.0);
  const std::size_t n = s.particles.size();
  std::vector<double> px(s.particles.x.begin(), s.particles.x.end());
  std::vector<double> py(s.particles.y.begin(), s.particles.y.end());
  std::vector<double> pz(s.particles.z.begin(), s.particles.z.end());
  const qs::Layout layout = qs::slab_layout(px);
  const qs::System sys(m, s, qs::SystemOptions{});
  qs::Evaluation ev;
  sys.evaluate(std::vector<double>(6 * n, 0.0), true, ev, layout.owned);
  std::vector<double> ground(6 * n), rhs(6 * n);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t k = 0; k < ground.size(); ++k) ground[k] = (k % 6) < 3 ? 10.0 : 1e-9;
  for (std::size_t k = 0; k < rhs.size(); ++k) rhs[k] = (k % 6) < 3 ? 1e-3 * u(rng) : 1e-8 * u(rng);
  std::vector<std::uint32_t> by_x(n);
  for (std::uint32_t a = 0; a < n; ++a) by_x[a] = a;
  std::sort(by_x.begin(), by_x.end(), [&](auto a, auto b) { return px[a] < px[b]; });
  const std::uint32_t a = std::min(by_x[0], by_x[1]), b = std::max(by_x[0], by_x[1]);
  ASSERT_EQ(layout.owned[a] != 0, layout.owned[b] != 0) << "the two ends in different slabs";

  qs::IterativeTangent ls(layout, "cg-gamg", px, py, pz, 1e-10, 15e-6);
  ls.assemble(ev, ground);
  std::vector<double> x0, x1;
  ls.solve(rhs, x0);
  qs::Evaluation wider = ev;
  if (layout.owned[a]) wider.pairs.push_back(qs::PairTangent{a, b, laws::PairPoint{}});
  ls.assemble(wider, ground);
  ls.solve(rhs, x1);
  double diff = 0, norm = 0;
  for (std::size_t k = 0; k < x0.size(); ++k) {
    const double w = (k % 6) < 3 ? 1.0 : 15e-6;
    diff += (x1[k] - x0[k]) * (x1[k] - x0[k]) * w * w, norm += x0[k] * x0[k] * w * w;
  }
  ASSERT_GT(norm, 0.0);
  EXPECT_LT(std::sqrt(diff / norm), 1e-6);
}

TEST(QuasiStaticLinearSolverMpi, a_new_pattern_in_one_slab_is_taken_by_both_ranks) {
  if (std::getenv("FLEXDEM_MPI_CHILD")) {  // one of the two ranks
    qs::petsc_init();
    ASSERT_EQ(qs::mpi_size(), 2);
    two_rank_scenario();
    return;
  }
  if (!have_mpirun()) GTEST_SKIP() << "mpirun is not installed: the two-process test is skipped";
  const std::filesystem::path log_path = test::temp_dir("qs-linear-solver-mpi.log");
  const std::string log = log_path.string();
  // Without the MPI variables of this process (a singleton, if another test of the same run
  // started MPI). A stall ends at the timeout (status 124), a failed expectation with gtest's 1.
  const std::string cmd =
      "for v in $(env | sed -n 's/^\\(OMPI_[^=]*\\|PMIX_[^=]*\\)=.*/\\1/p'); do unset $v; done; "
      "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 FLEXDEM_MPI_CHILD=1 timeout 120 "
      "mpirun -n 2 " + self_path() +
      " --gtest_filter=QuasiStaticLinearSolverMpi.a_new_pattern_in_one_slab_is_taken_by_both_ranks > " +
      log + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  std::filesystem::remove(log_path);
  EXPECT_EQ(rc, 0) << text.str();
}

}  // namespace
}  // namespace flexdem
