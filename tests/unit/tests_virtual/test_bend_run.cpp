// The bending run's library parts (tests_virtual/bend_run.hpp): the fracture observer's stop at a
// held force drop, the fit window, the checkpoint sections round trip, a result record that
// read_result reads back, and the run object on a small lattice beam with either solver
// (tests_virtual/bend_solver.hpp): its files, its result, and a stop at a safe point.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "io/checkpoint_state.hpp"
#include "support/temp_dir.hpp"
#include "tests_virtual/bend_run.hpp"

namespace flexdem::bending {
namespace {

Record rec(double dz, double f, double ke = 0, double el = 1) {
  return {0, 0, dz, {}, f, ke, el};
}

TEST(BendRun, the_fracture_observer_stops_only_after_the_drop_is_held) {
  FractureObserver o;
  // Rising to a peak of 10 N at 1 um, no break yet: never stops.
  for (int k = 1; k <= 10; ++k) EXPECT_FALSE(o.after_loading_step(k, 0.1e-6 * k, 0.3, 0.1));
  EXPECT_EQ(o.f_max, 10.0);
  EXPECT_DOUBLE_EQ(o.dz_at_f_max, 1e-6);
  // Work: the trapezoid of F dz from (0, 0).
  EXPECT_NEAR(o.work, 0.5 * 10 * 1e-6, 1e-18);
  BondBreak b{};
  b.x = 1, b.y = 2, b.z = 3;
  o.on_breaks({b, b}, 1.05e-6);
  EXPECT_EQ(o.n_broken, 2.0);
  EXPECT_DOUBLE_EQ(o.first_break_dz, 1.05e-6);
  // Below 0.3 x 10 N: the hold is 0.1 x 1 um, so it takes 0.1 um below the level to stop.
  EXPECT_FALSE(o.after_loading_step(2.0, 1.10e-6, 0.3, 0.1));
  EXPECT_FALSE(o.after_loading_step(5.0, 1.15e-6, 0.3, 0.1));  // back above: the hold restarts
  EXPECT_FALSE(o.after_loading_step(2.0, 1.20e-6, 0.3, 0.1));
  EXPECT_FALSE(o.after_loading_step(2.0, 1.25e-6, 0.3, 0.1));
  EXPECT_TRUE(o.after_loading_step(2.0, 1.30e-6 + 1e-12, 0.3, 0.1));
  EXPECT_EQ(o.stopped_by_drop, 1.0);
  FractureObserver back;
  back.unpack(o.pack());
  EXPECT_EQ(back.pack(), o.pack());
  EXPECT_THROW(back.unpack({1, 2, 3}), io::CheckpointError);
}

TEST(BendRun, a_static_fracture_ends_when_the_force_at_the_furthest_position_has_dropped) {
  // A linear beam of stiffness 10 N/um loaded to 10 N at 1 um, a break there, then the
  // snap-back branch: the force on the branch falls with dz while the stiffness holds, so the
  // force the beam would carry at 1 um (the control position) stays at the peak: not the end,
  // however low the branch force gets.
  FractureObserver o;
  for (int k = 1; k <= 10; ++k) EXPECT_FALSE(o.after_equilibrium(k, 0.1e-6 * k, 0.3));
  BondBreak b{};
  o.on_breaks({b}, 1e-6);
  EXPECT_FALSE(o.after_equilibrium(2.0, 0.2e-6, 0.3));  // 20 % of the peak, stiffness unchanged
  EXPECT_DOUBLE_EQ(o.control_force_N(2.0, 0.2e-6), 10.0);
  // The stiffness falls to 40 % of it (4 N/um): the control force 4 N, still above 3 N.
  EXPECT_FALSE(o.after_equilibrium(2.0, 0.5e-6, 0.3));
  // To 25 %: 2.5 N at 1 um, below 0.3 x 10 N: the cascade at the control position did not
  // arrest before the force fell to the stop level.
  EXPECT_TRUE(o.after_equilibrium(1.0, 0.4e-6, 0.3));
  EXPECT_EQ(o.stopped_by_drop, 1.0);
  EXPECT_DOUBLE_EQ(o.dz_reached, 1e-6);
  // The work along the traced path: the snap-back branch (dz falling) counts negative.
  const double up = 0.5 * 10 * 1e-6, down = 0.5 * (10 + 2) * (0.2e-6 - 1e-6);
  const double back1 = 0.5 * (2 + 2) * 0.3e-6, back2 = 0.5 * (2 + 1) * (-0.1e-6);
  EXPECT_NEAR(o.work, up + down + back1 + back2, 1e-18);
  // Beyond the furthest position the control force is the force itself.
  EXPECT_DOUBLE_EQ(o.control_force_N(5.0, 2e-6), 5.0);
  FractureObserver again;
  again.unpack(o.pack());
  EXPECT_EQ(again.pack(), o.pack());
}

TEST(BendRun, a_static_fracture_s_end_on_a_snap_back_is_confirmed_by_the_force_at_the_furthest_position) {
  // The beam of the test above, broken at 1 um and 10 N, its branch down at 1 N at 0.4 um: the
  // secant through the origin puts the force at 1 um at 2.5 N, below 0.3 of the peak. A beam
  // that is stiffer at 1 um than the secant says (the supports' Hertz contacts) carries 4 N
  // there: not the end. At 2.5 N it is.
  FractureObserver o;
  for (int k = 1; k <= 10; ++k) o.after_equilibrium(k, 0.1e-6 * k, 0.3);
  o.on_breaks({BondBreak{}}, 1e-6);
  ASSERT_TRUE(o.after_equilibrium(1.0, 0.4e-6, 0.3));
  EXPECT_FALSE(o.confirm_end(4.0, 0.3));
  EXPECT_EQ(o.stopped_by_drop, 0.0);
  EXPECT_TRUE(o.confirm_end(2.5, 0.3));
  EXPECT_EQ(o.stopped_by_drop, 1.0);
}

TEST(BendRun, the_fit_takes_the_window_before_the_first_break) {
  FitObserver f;
  f.window = {0.3, 1.0};
  f.add(rec(0.2e-6, 1, 0.5), 1e-6, false);   // before the window
  f.add(rec(0.5e-6, 2, 0.01), 1e-6, false);  // in it
  f.add(rec(0.8e-6, 3, 0.9), 1e-6, true);    // in it, but a bond has broken
  EXPECT_EQ(f.dz_m, (std::vector<double>{0.5e-6}));
  EXPECT_DOUBLE_EQ(f.ke_max, 0.01);
}

TEST(BendRun, the_run_state_round_trips_through_its_checkpoint_sections) {
  RunState a;
  a.box_m = {1e-3, 2e-4, 3e-4};
  a.E_voigt_Pa = 3e10, a.energy0_J = 1e-12, a.support_length_m = 4e-4, a.dt_s = 3e-10;
  a.ux0 = {1, 2}, a.uz0 = {3, 4};
  a.progress.phase = Progress::loading, a.progress.load_steps = 7, a.progress.z0 = {0.1, 0.2};
  a.fit.dz_m = {1e-7}, a.fit.f_N = {0.01}, a.fit.ke_max = 0.003;
  a.failure = true, a.fracture.f_max = 0.07, a.fracture.n_broken = 3;
  a.next_snap = 1, a.pvd_times = {1e-6}, a.pvd_tags = {"0000500nm"};
  a.csv_bytes = 100, a.net_bytes = 200, a.breaks_bytes = 300, a.wall_s = 12.5;
  io::CheckpointWriter w;
  a.save(w);
  RunState b;
  b.load(io::CheckpointReader::parse(w.bytes(), "mem"), 2);
  EXPECT_EQ(b.box_m, a.box_m);
  EXPECT_EQ(b.ux0, a.ux0);
  EXPECT_EQ(b.progress.load_steps, 7);
  EXPECT_EQ(b.progress.z0, a.progress.z0);
  EXPECT_EQ(b.fit.f_N, a.fit.f_N);
  EXPECT_EQ(b.fracture.pack(), a.fracture.pack());
  EXPECT_EQ(b.pvd_tags, a.pvd_tags);
  EXPECT_EQ(b.breaks_bytes, 300);
  EXPECT_EQ(b.wall_s, 12.5);
  // Sections that disagree with the specimen are refused.
  EXPECT_THROW(RunState{}.load(io::CheckpointReader::parse(w.bytes(), "mem"), 3),
               io::CheckpointError);
}

TEST(BendRun, the_result_record_reads_back_with_its_modulus_and_strength) {
  Spec spec;
  spec.span_m = 3.6e-3, spec.a_m = 1.8e-3, spec.dz_max_m = 1e-6;
  RunState run;
  run.box_m = {4e-3, 0.5e-3, 0.5e-3};
  run.dt_s = 1e-9;
  run.failure = true;
  run.fracture.f_max = 0.05, run.fracture.dz_at_f_max = 0.8e-6, run.fracture.work = 4e-8;
  for (int k = 3; k <= 10; ++k) run.fit.dz_m.push_back(0.1e-6 * k), run.fit.f_N.push_back(1e4 * 0.1e-6 * k);
  StrengthSpec strength;
  strength.distribution = StrengthSpec::Distribution::constant;
  strength.sigma_c_Pa = strength.tau_c_Pa = 3e7;
  SummaryInput in{&spec, &run, &strength, 1e15, 1e15 / 1.16, 11e-6, 1.0, 1234, 5, 1e-9, 2.5,
                  "0.0", "abc", {}};
  const Summary sum = summarize(in);
  // 3-point: E = L^3 k / (48 I) with k = 1e4 N/m.
  const double I = 0.5e-3 * std::pow(0.5e-3, 3) / 12;
  EXPECT_NEAR(sum.result.E_Pa, std::pow(3.6e-3, 3) * 1e4 / (48 * I), 1e-6 * sum.result.E_Pa);
  EXPECT_DOUBLE_EQ(sum.sigma_f_Pa, 3 * 0.05 * 3.6e-3 / (2 * 0.5e-3 * 0.25e-6));
  const auto dir = test::temp_dir("bend_run_result");
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "result.json") << sum.json;
  const Result r = read_result((dir / "result.json").string());
  EXPECT_NEAR(r.E_Pa, sum.result.E_Pa, 1e-9 * r.E_Pa);
  EXPECT_TRUE(r.fracture);
  EXPECT_EQ(r.n_broken_bonds, 5);
  EXPECT_NEAR(r.flexural_strength_Pa, sum.sigma_f_Pa, 1e-9 * r.flexural_strength_Pa);
  EXPECT_NEAR(r.work_of_fracture_J_per_m2, 4e-8 / 0.25e-6, 1e-9);
  EXPECT_EQ(r.steps, 1234);
  std::filesystem::remove_all(dir);
}

// A 41 x 4 x 4 simple-cubic lattice beam, 3-point bending over 1.1 mm to 0.5 um: a fraction of a
// second with either solver (a smooth start: the explicit curve rings less).
RunSpec small_lattice_run(bool is_static) {
  RunSpec r;
  r.test.span_m = 1.1e-3, r.test.a_m = 0.55e-3, r.test.dz_max_m = 0.5e-6, r.test.ramp = 0.2;
  r.test.v_load_m_s = r.test.v_approach_m_s = 20e-3;
  r.is_static = is_static;
  r.static_solve.increments = 4;
  r.specimen.source = virtual_test::SpecimenSpec::Source::lattice;
  r.specimen.lattice.n = {41, 4, 4};
  r.specimen.source_name = "test.toml";
  r.density_scale = 100;
  r.viscous_damping_per_s = 1e5;
  r.stepping.record_every = 20;
  r.snapshots = {1.0};
  return r;
}

std::filesystem::path fresh_dir(const std::string& name) {
  const auto d = test::temp_dir(name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

TEST(BendRun, either_solver_runs_a_lattice_beam_to_its_files_and_result) {
  for (const bool is_static : {false, true}) {
    const auto dir = fresh_dir(is_static ? "bend_run_static" : "bend_run_explicit");
    BendRun run(small_lattice_run(is_static), dir.string(), std::chrono::steady_clock::now());
    run.load("");
    const auto est = run.start();
    EXPECT_EQ(est.has_value(), !is_static);  // dt = "auto" is the explicit solver's
    run.open_outputs(nullptr);
    const SolverEnd end =
        run.run([](std::int64_t) { return BendRun::SafePoint::go_on; }, nullptr);
    EXPECT_EQ(end.kind, SolverEnd::done);
    const Summary sum = run.summarize(run.wall_s(), false, "v", "c");
    EXPECT_GE(sum.fit.n, 3u);
    EXPECT_GT(sum.result.E_Pa, 0.0);
    EXPECT_NE(sum.json.find(is_static ? "\"solver\": \"static\"" : "\"solver\": \"explicit\""),
              std::string::npos);
    EXPECT_STREQ(run.step_name(), is_static ? "increments" : "steps");
    for (const char* f : {"force_displacement.csv", "force_network.csv", "particles.pvd",
                          "bonds.pvd", "particles_0000500nm.vtp"})
      EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
    std::filesystem::remove_all(dir);
  }
}

TEST(BendRun, a_stop_at_a_safe_point_leaves_a_checkpoint_the_run_resumes_from) {
  const auto dir = fresh_dir("bend_run_stop");
  std::int64_t stopped_at = 0;
  {
    BendRun run(small_lattice_run(false), dir.string(), std::chrono::steady_clock::now());
    run.load("");
    run.start();
    run.open_outputs(nullptr);
    const SolverEnd end = run.run(
        [](std::int64_t step) {
          return step == 50 ? BendRun::SafePoint::checkpoint_and_stop : BendRun::SafePoint::go_on;
        },
        nullptr);
    EXPECT_EQ(end.kind, SolverEnd::stopped);
    EXPECT_TRUE(end.checkpointed);
    stopped_at = run.state().step;
  }
  const io::CheckpointReader r = io::CheckpointReader::read((dir / "checkpoint.bin").string());
  BendRun again(small_lattice_run(false), dir.string(), std::chrono::steady_clock::now());
  again.resume(r);
  EXPECT_FALSE(again.start().has_value());  // the checkpoint's dt
  EXPECT_EQ(again.state().step, stopped_at);
  again.open_outputs(&r);
  EXPECT_EQ(again.run([](std::int64_t) { return BendRun::SafePoint::go_on; }, nullptr).kind,
            SolverEnd::done);
  EXPECT_GT(again.state().step, stopped_at);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace flexdem::bending
