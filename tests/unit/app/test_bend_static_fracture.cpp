// `flexdem bend` to fracture with the static solver (docs/static-fracture.md): the outputs of the
// explicit fracture plus the break events, consistent with each other: result.json's peak and
// first break are the curve's and breaks.csv's, the work of fracture is the trapezoid of the
// traced curve, every event of breaks.csv has its two points on the curve, and the plots are
// drawn.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "support/cli.hpp"
#include "support/static_fracture_beam.hpp"
#include "support/outputs.hpp"
#include "support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using flexdem::testing::run_flexdem;
using flexdem::testing::slurp;

// A jittered lattice beam with a normal spread of strengths (support/static_fracture_beam.hpp).
constexpr const char* kConfig = flexdem::testing::kStaticFractureBeam;

double number(const std::string& json, const std::string& key) {
  const auto k = json.find("\"" + key + "\": ");
  if (k == std::string::npos) {
    ADD_FAILURE() << "no key " << key << " in " << json;
    return NAN;
  }
  return std::strtod(json.c_str() + k + key.size() + 4, nullptr);
}

/// The columns of a CSV file by name (text columns read as NaN).
std::map<std::string, std::vector<double>> read_columns(const fs::path& csv, std::string& header) {
  std::istringstream in(slurp(csv));
  std::getline(in, header);
  std::vector<std::string> names;
  std::string cell;
  for (std::stringstream h(header); std::getline(h, cell, ',');) names.push_back(cell);
  std::map<std::string, std::vector<double>> cols;
  for (std::string row; std::getline(in, row);) {
    std::size_t c = 0;
    for (std::stringstream r(row); std::getline(r, cell, ','); ++c) {
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      cols[names.at(c)].push_back(end == cell.c_str() ? NAN : v);
    }
  }
  return cols;
}

TEST(BendStaticFracture, outputs_report_the_break_events_consistently_with_the_traced_curve) {
  const fs::path dir = flexdem::test::temp_dir("flexdem-bend-static-fracture");
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "beam.toml") << kConfig;
  const auto r = run_flexdem("bend " + (dir / "beam.toml").string() + " -o " + (dir / "out").string());
  ASSERT_EQ(r.status, 0) << r.output;
  const fs::path out = dir / "out";
  EXPECT_NE(r.output.find("break events"), std::string::npos) << r.output;
  const std::string json = slurp(out / "result.json");
  for (const char* key : {"F_max_N", "dz_at_F_max_m", "flexural_strength_Pa", "strain_at_peak",
                          "n_broken_bonds", "first_break_m", "work_of_fracture_J_per_m2",
                          "break_events", "equilibria", "linear_iterations"})
    EXPECT_NE(json.find(std::string("\"") + key + "\": "), std::string::npos) << key;
  EXPECT_NE(json.find("\"stopped_by\": \"force_drop\""), std::string::npos) << json;

  std::string fd_header, br_header;
  auto fd = read_columns(out / "force_displacement.csv", fd_header);
  auto br = read_columns(out / "breaks.csv", br_header);
  EXPECT_EQ(br_header,
            "step,time_s,id_i,id_j,x_m,y_m,z_m,mode,sigma_max_Pa,tau_max_Pa,energy_J,event,dz_m,F_N");
  for (const char* c : {"break_events", "point", "snap_back", "support_work_J", "released_J",
                        "F_control_N"})
    EXPECT_TRUE(fd.count(c)) << c << " missing in " << fd_header;
  const std::vector<double>&dz = fd["dz_m"], &f = fd["F_upper_N"], &point = fd["point"];
  ASSERT_GT(dz.size(), 5u);
  const std::size_t events = br["event"].empty() ? 0 : static_cast<std::size_t>(br["event"].back());
  ASSERT_GE(events, 2u) << "the beam should break in several events";
  EXPECT_EQ(number(json, "break_events"), static_cast<double>(events));
  EXPECT_EQ(number(json, "n_broken_bonds"), static_cast<double>(br["event"].size()));

  // The peak is the curve's, the first break breaks.csv's first level.
  const auto peak = std::max_element(f.begin(), f.end());
  EXPECT_NEAR(number(json, "F_max_N"), *peak, 1e-9 * *peak);
  EXPECT_NEAR(number(json, "dz_at_F_max_m"), dz[static_cast<std::size_t>(peak - f.begin())], 1e-15);
  EXPECT_NEAR(number(json, "first_break_m"), br["dz_m"].front(), 1e-15);
  // Every event has its break point (1) and the point after it (2) at its level, with the force
  // breaks.csv names.
  std::size_t at_break = 0, after = 0;
  for (std::size_t k = 0; k < dz.size(); ++k) {
    if (point[k] == 1) {
      ++at_break;
      ASSERT_LT(k + 1, dz.size());
      EXPECT_EQ(point[k + 1], 2);
      EXPECT_EQ(dz[k + 1], dz[k]);
      EXPECT_LT(f[k + 1], f[k]);  // the beam holds less once the event's bonds are gone
    }
    after += point[k] == 2;
  }
  EXPECT_EQ(at_break, events);
  EXPECT_EQ(after, events);
  // A snap-back point lies below the highest level reached before it.
  double highest = 0;
  for (std::size_t k = 0; k < dz.size(); ++k) {
    if (fd["snap_back"][k] > 0) EXPECT_LT(dz[k], highest);
    else EXPECT_GE(dz[k], highest * (1 - 1e-12));
    highest = std::max(highest, dz[k]);
  }
  // The work of fracture: the trapezoid of the traced curve over w h.
  double work = 0;
  for (std::size_t k = 1; k < dz.size(); ++k) work += 0.5 * (f[k] + f[k - 1]) * (dz[k] - dz[k - 1]);
  const double wh = number(json, "w_m") * number(json, "h_m");
  EXPECT_NEAR(number(json, "work_of_fracture_J_per_m2"), work / wh, 1e-6 * std::fabs(work / wh));
  // The control force: F dz_reached / dz, the furthest position reached so far; the run ends at
  // the first point after a break where it is below the stop level (0.3 of the peak here), not
  // before, while the force on the snap-back branch may fall below that level earlier.
  const std::vector<double>& fc = fd["F_control_N"];
  double reach = 0, peak_so_far = 0;
  for (std::size_t k = 0; k < dz.size(); ++k) {
    reach = std::max(reach, dz[k]);
    peak_so_far = std::max(peak_so_far, f[k]);
    if (dz[k] > 0) {
      EXPECT_NEAR(fc[k], f[k] * reach / dz[k], 1e-9 * fc[k]) << "row " << k;
    }
    if (k + 1 < dz.size() && fd["broken_bonds"][k] > 0) {
      EXPECT_GE(fc[k], 0.3 * peak_so_far) << "row " << k << " should have ended the run";
    }
  }
  EXPECT_LT(fc.back(), 0.3 * *peak);
  // The plots: the traced curve and the crack path.
  EXPECT_TRUE(fs::exists(out / "force_displacement.png"));
  EXPECT_TRUE(fs::exists(out / "crack_path.png"));
  fs::remove_all(dir);
}


/// The breaks of a run as "id_i,id_j,mode,event" rows, in order.
std::vector<std::string> break_rows(const fs::path& dir) {
  std::istringstream in(slurp(dir / "breaks.csv"));
  std::vector<std::string> rows;
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    if (f.size() >= 12) rows.push_back(f[2] + "," + f[3] + "," + f[7] + "," + f[11]);
  }
  return rows;
}

void expect_same_fracture(const fs::path& straight, const fs::path& other) {
  EXPECT_EQ(break_rows(straight), break_rows(other));
  const std::string a = slurp(straight / "result.json"), b = slurp(other / "result.json");
  ASSERT_FALSE(b.empty()) << "no result.json in " << other;
  EXPECT_NEAR(number(b, "F_max_N"), number(a, "F_max_N"), 1e-6 * number(a, "F_max_N"));
  EXPECT_EQ(number(b, "n_broken_bonds"), number(a, "n_broken_bonds"));
  EXPECT_EQ(number(b, "break_events"), number(a, "break_events"));
  EXPECT_NEAR(number(b, "first_break_m"), number(a, "first_break_m"), 1e-6 * number(a, "first_break_m"));
  // The curve has the same rows (one per equilibrium on the path).
  const std::string ca = slurp(straight / "force_displacement.csv");
  const std::string cb = slurp(other / "force_displacement.csv");
  EXPECT_EQ(std::count(ca.begin(), ca.end(), '\n'), std::count(cb.begin(), cb.end(), '\n'));
}

// A static run to fracture keeps a checkpoint at its safe points (checkpoint.every_steps counts
// equilibria): killed with SIGKILL at random moments and resumed each time, it ends with the
// breaks, the events and the peak of an uninterrupted run. (Not the same bits: a resumed solve
// starts with a fresh factor or hierarchy, so its Newton iterates differ within the tolerance.)
TEST(BendStaticFracture, sigkills_and_resumes_end_with_the_breaks_and_peak_of_an_uninterrupted_run) {
  const fs::path dir = flexdem::test::temp_dir("flexdem-bend-static-fracture-kill");
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "beam.toml") << kConfig;
  const std::string cfg = (dir / "beam.toml").string();
  const std::vector<std::string> set = {"--threads", "1", "--set", "test.increments=48", "--set",
                                        "checkpoint.every_steps=1", "--set", "output.plots=false"};
  std::vector<std::string> straight = {"bend", cfg, "-o", (dir / "straight").string()};
  straight.insert(straight.end(), set.begin(), set.end());
  std::string args;
  for (const std::string& a : straight) args += a + " ";
  const auto r = run_flexdem(args);
  ASSERT_EQ(r.status, 0) << r.output;
  ASSERT_GT(break_rows(dir / "straight").size(), 5u);

  const std::string out = (dir / "killed").string(), log = (dir / "killed.log").string();
  std::vector<std::string> fresh = {"bend", cfg, "-o", out, "--force"};
  fresh.insert(fresh.end(), set.begin(), set.end());
  // Each start is killed at a moment drawn after its first checkpoint exists (so that every kill
  // but the first meets a run that resumed), until six kills; then the last resume runs to the
  // end.
  std::uint64_t rng = 4242;
  int kills = 0, starts = 0;
  bool finished = false;
  const fs::path ck = fs::path(out) / "checkpoint.bin";
  while (kills < 6 && starts < 30 && !finished) {
    ++starts;
    const bool resume = fs::exists(ck);
    const auto before = resume ? fs::last_write_time(ck) : fs::file_time_type{};
    const pid_t pid = flexdem::testing::spawn_flexdem(
        resume ? std::vector<std::string>{"resume", out, "--threads", "1"} : fresh, log);
    ASSERT_GT(pid, 0);
    int st = 0;
    // Until a new checkpoint is written (or the run ends), then a little longer.
    for (int k = 0; k < 20000; ++k) {
      if (waitpid(pid, &st, WNOHANG) != 0) {
        finished = true;
        break;
      }
      if (fs::exists(ck) && fs::last_write_time(ck) != before) break;
      usleep(1000);
    }
    if (finished) {
      ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << slurp(log);
      break;
    }
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    usleep(static_cast<useconds_t>((rng >> 33) % 300000));
    if (waitpid(pid, &st, WNOHANG) == 0) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      ++kills;
      flexdem::testing::expect_outputs_complete_or_absent(out);
    } else {
      ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << slurp(log);
      finished = true;
    }
  }
  std::printf("%d SIGKILLs in %d starts\n", kills, starts);
  EXPECT_GE(kills, 2) << "the run ended before it could be killed twice";
  if (!finished) {
    const auto last = run_flexdem("resume " + out + " --threads 1");
    ASSERT_EQ(last.status, 0) << last.output;
  }
  expect_same_fracture(dir / "straight", out);
  fs::remove_all(dir);
}

// SIGINT is heard at the next safe point: a checkpoint, exit status 130, and the resumed run ends
// like an uninterrupted one.
TEST(BendStaticFracture, sigint_checkpoints_at_the_next_equilibrium_and_the_resumed_run_matches) {
  const fs::path dir = flexdem::test::temp_dir("flexdem-bend-static-fracture-sigint");
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "beam.toml") << kConfig;
  const std::string cfg = (dir / "beam.toml").string();
  const std::string set = " --threads 1 --set test.increments=16 --set output.plots=false";
  const auto straight = run_flexdem("bend " + cfg + " -o " + (dir / "straight").string() + set);
  ASSERT_EQ(straight.status, 0) << straight.output;
  const std::string out = (dir / "split").string(), log = (dir / "split.log").string();
  const pid_t pid = flexdem::testing::spawn_flexdem(
      {"bend", cfg, "-o", out, "--threads", "1", "--set", "test.increments=16", "--set",
       "output.plots=false"},
      log);
  ASSERT_GT(pid, 0);
  // Once the loading has begun (the curve exists), interrupt.
  for (int k = 0; k < 3000 && !fs::exists(fs::path(out) / "force_displacement.csv"); ++k) usleep(1000);
  usleep(100000);
  kill(pid, SIGINT);
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFEXITED(st)) << slurp(log);
  if (WEXITSTATUS(st) == 0) GTEST_SKIP() << "the run finished before the signal came";
  EXPECT_EQ(WEXITSTATUS(st), 130) << slurp(log);
  ASSERT_TRUE(fs::exists(fs::path(out) / "checkpoint.bin")) << slurp(log);
  EXPECT_FALSE(fs::exists(fs::path(out) / "result.json"));
  const auto resumed = run_flexdem("resume " + out + " --threads 1");
  ASSERT_EQ(resumed.status, 0) << resumed.output;
  expect_same_fracture(dir / "straight", out);
  fs::remove_all(dir);
}

}  // namespace
