#include "tests_virtual/bending_static.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <optional>

#include <fmt/format.h>

#include "analysis/energy.hpp"
#include "core/errors.hpp"
#include "quasi_static/layout.hpp"
#include "quasi_static/petsc_env.hpp"
#include "quasi_static/tangent_inverse.hpp"
#include "quasi_static/newton.hpp"
#include "quasi_static/slab.hpp"
#include "quasi_static/system.hpp"

namespace flexdem::bending {

namespace {
constexpr std::size_t kFirstUpper = 2;  // add_supports: lower left, lower right, then the upper
}

StaticStopped::StaticStopped(int k, int n)
    : std::runtime_error(fmt::format("the static solve was asked to stop in increment {} of {}", k, n)),
      increment(k),
      total(n) {}

int static_increments(const StaticSpec& ss) {
  const double h = (ss.fit_window[1] - ss.fit_window[0]) / ss.increments;
  return static_cast<int>(std::ceil(1.0 / h - 1e-9));
}

StaticStats run_static(const Spec& spec, const StaticSpec& ss, const Model& m, State& s,
                       Progress& pr, const std::function<void(const Record&)>& record) {
  namespace qs = quasi_static;
  const auto wall0 = std::chrono::steady_clock::now();
  qs::petsc_init(ss.petsc_options);
  Particles& p = s.particles;
  const std::size_t nb = s.bodies.size(), n = p.size();
  StaticStats st;
  st.ranks = qs::mpi_size();
  // Supports touching the beam: add_supports left them approach_gap away.
  for (std::size_t k = 0; k < nb; ++k) {
    const double side = k < kFirstUpper ? -1.0 : 1.0;
    s.bodies[k].position.z -= side * spec.approach_gap_m;
    s.bodies[k].velocity = Vec3{};
  }
  pr.z0.resize(nb);
  for (std::size_t k = 0; k < nb; ++k) pr.z0[k] = s.bodies[k].position.z;
  pr.phase = Progress::loading;
  pr.approach_steps = 0;

  const int total = static_increments(ss);
  const double h = (ss.fit_window[1] - ss.fit_window[0]) * spec.dz_max_m / ss.increments;
  st.linear_solver = qs::resolve_method(ss.linear_solver, n, ss.direct_max_particles);
  std::vector<double> px(p.x.begin(), p.x.end());
  qs::Layout layout = qs::slab_layout(px);
  double rmin = 1e300, rmax = 0, rmean = 0;
  for (double r : p.radius) rmin = std::min(rmin, r), rmax = std::max(rmax, r), rmean += r / static_cast<double>(n);
  qs::SystemOptions so;
  so.contact_margin_m = std::max(10.0 * h, 0.05 * rmin);

  // A distributed run (more than one process, an iterative method): each rank goes on with its
  // slab of the beam alone (quasi_static/slab.hpp), `s` keeps only the bodies, step, time and
  // energies, and the whole state comes back to rank 0 for a snapshot and at the end. Ghosts
  // reach 2 r_max + margin + slack beyond the owned particles, slack = 2 r_max: the candidates of
  // an owned particle are all held while no particle has moved more than r_max along x (checked
  // at every increment; a bending test moves them by about the axial strain times the length).
  const bool distributed = st.ranks > 1 && st.linear_solver != "cholesky";
  const double slack_m = 2.0 * rmax;
  std::optional<qs::Slab> slab;
  if (distributed) {
    slab.emplace(qs::make_slab(s, layout, 2.0 * rmax + so.contact_margin_m + slack_m));
    layout = qs::Layout{};
    std::vector<double>().swap(px);
    s = qs::without_particles(s);
  }
  State& w = distributed ? slab->state : s;  // the state the solve works on
  const qs::Layout& lay = distributed ? slab->layout : layout;
  const Particles& wp = w.particles;
  const std::size_t nw = wp.size();
  st.particles_held_max = static_cast<std::size_t>(qs::mpi_max(static_cast<double>(nw)));
  std::unique_ptr<qs::TangentInverse> solver;
  {
    const std::vector<double> wx(wp.x.begin(), wp.x.end()), wy(wp.y.begin(), wp.y.end()),
        wz(wp.z.begin(), wp.z.end());
    solver = qs::make_tangent_inverse(st.linear_solver, lay, wx, wy, wz, ss.linear_rtol, rmean);
  }
  qs::NewtonOptions no;
  no.tolerance = ss.tolerance;
  no.max_iterations = ss.max_iterations;
  no.remove_drift = spec.remove_drift;
  no.linear_rtol = ss.linear_rtol;
  no.max_approach_m = h;
  no.stop_requested = ss.stop_requested;
  // The residual is measured against the force the supports carry (the mean of the lower and
  // upper totals), and never against less than the force one bond of mean stiffness carries when
  // an increment stretches it (the specimen's own equilibrium at dz = 0, before any support
  // force).
  double f_scale = 0;
  auto reference = [&](const qs::Evaluation& ev) {
    double f = 0;
    for (std::size_t k = 0; k < nb; ++k) f += std::fabs(ev.body_force[k].z);
    return std::max(0.5 * f, f_scale);
  };

  // The first loading increment starts from the beam moved down rigidly until the lower
  // supports carry what the upper one pushes (net vertical force zero): the beam touches them
  // only at increment 0's zero overlap, and without that start Newton's first steps meet
  // no stiffness against a rigid turn about y and stride by radians (docs/static-solver.md).
  // The net force is monotone in the shift, from downwards at 0 (the lower contacts open) to
  // upwards at -h (the upper one relieved): regula falsi (Illinois) between the two.
  auto settle = [&](const qs::System& sys, std::vector<double>& qq) {
    qs::Evaluation ev;
    auto net_fz = [&](double dz) {
      for (std::size_t a = 0; a < nw; ++a) qq[6 * a + 2] = dz;
      sys.evaluate(qq, false, ev, lay.owned);
      double f = 0;
      for (std::size_t a = 0; a < nw; ++a)
        if (lay.owned[a]) f += ev.load[6 * a + 2];
      return qs::mpi_sum(f);
    };
    double a = 0, fa = net_fz(0), b = -h, fb = net_fz(-h), x = 0;
    if (!(fa < 0 && fb > 0)) {  // not bracketed (a beam pressed at no support): no shift
      for (std::size_t c = 0; c < nw; ++c) qq[6 * c + 2] = 0;
      return;
    }
    int side = 0;
    for (int it = 0; it < 40 && std::fabs(b - a) > 1e-6 * h; ++it) {
      x = (a * fb - b * fa) / (fb - fa);
      const double fx = net_fz(x);
      if (fx == 0) break;
      if ((fx < 0) == (fa < 0)) {
        a = x, fa = fx;
        if (side == -1) fb *= 0.5;
        side = -1;
      } else {
        b = x, fb = fx;
        if (side == 1) fa *= 0.5;
        side = 1;
      }
      if (std::fabs(fx) < 1e-3 * std::max(std::fabs(fa), std::fabs(fb))) break;
    }
    for (std::size_t c = 0; c < nw; ++c) qq[6 * c + 2] = x;
  };
  // Only rank 0 records (and writes); with a distributed run, the whole state is gathered into
  // `s` for the records that ask for it, and after the last increment, once the solver's memory
  // is free.
  const bool records = qs::mpi_rank() == 0;
  auto sync = [&] {  // what `s` keeps of the slab's state
    if (!distributed) return;
    s.bodies = w.bodies;
    s.step = w.step;
    s.time_s = w.time_s;
    s.energy = w.energy;
  };
  auto make_record = [&](int k) {
    Record r;
    r.step = k;
    r.time_s = s.time_s;
    r.dz_m = upper_dz_m(pr, s);
    r.f_upper_N = upper_force_N(s);
    for (std::size_t b = 0; b < nb; ++b) r.support_fz_N.push_back(s.bodies[b].force.z);
    r.kinetic_J = 0.0;
    r.elastic_J = s.energy.bond_elastic + s.energy.contact_elastic;
    return r;
  };
  std::vector<double> q(6 * nw, 0.0), q_prev(6 * nw, 0.0);
  double dz_prev = 0;
  const bool debug = std::getenv("FLEXDEM_NEWTON_DEBUG") != nullptr;
  for (int k = 0; k <= total; ++k) {
    const double dz = std::min(k * h, spec.dz_max_m);
    for (std::size_t b = kFirstUpper; b < nb; ++b) w.bodies[b].position.z = pr.z0[b] - dz;
    sync();
    // Predictor: the last increment's displacements scaled to this step.
    std::fill(q.begin(), q.end(), 0.0);
    if (k > 1) {
      const double ratio = (dz - dz_prev) / h;
      for (std::size_t c = 0; c < q.size(); ++c) q[c] = ratio * q_prev[c];
    }
    const auto T0 = std::chrono::steady_clock::now();
    if (distributed) {
      const double drift = qs::max_drift_m(*slab);
      if (drift > 0.5 * slack_m)
        throw NumericalError(fmt::format(
            "increment {} of {}: a particle has moved {:.3g} um along x since the slabs were "
            "made, more than the ghosts' slack of {:.3g} um allows (quasi_static/slab.hpp); run "
            "on one process",
            k, total, drift * 1e6, 0.5 * slack_m * 1e6));
    }
    const qs::System sys(m, w, so);
    const auto T1 = std::chrono::steady_clock::now();
    if (k == 1) settle(sys, q);
    const auto T2 = std::chrono::steady_clock::now();
    if (k == 0) {
      // Before the supports carry force: the force one bond of mean stiffness carries when an
      // increment stretches it.
      qs::Evaluation ev;
      sys.evaluate(q, true, ev, lay.owned);
      const qs::MeanPairStiffness mean = qs::mean_pair_stiffness(ev.pairs);
      f_scale = mean.pairs > 0 ? mean.translational * h : 0.0;
    }
    qs::NewtonResult nr;
    try {
      // Increment 0 is the specimen as given (dz = 0, the supports touching at zero overlap),
      // not solved: the small imbalance a generated packing keeps (1.6e-6 N on the reference
      // specimen, 5e-4 of the first increment's support force) is taken in by increment 1's
      // Newton solve. Solving it apart needs a factor of its own, of a beam that barely touches
      // its supports (only the ground stiffness holds its rigid z shift and turn about y), and
      // that factor is of no use afterwards: its support update to the settled beam cancels away
      // the digits that matter (its first step was 22 m long on the reference specimen). The
      // modulus came out the same to the last bit either way (docs/static-solver.md).
      if (k > 0) nr = qs::equilibrate(w, sys, lay, *solver, no, reference, q);
    } catch (const NumericalError& e) {
      throw NumericalError(fmt::format("increment {} of {} (dz = {:.4g} um): {}", k, total,
                                       dz * 1e6, e.what()));
    } catch (const qs::Stopped&) {
      throw StaticStopped(k, total);
    }
    const auto T3 = std::chrono::steady_clock::now();
    if (distributed) {
      sys.commit(q, w, lay.owned);
      for (BodyState& b : w.bodies) {  // the owned particles' reactions, added over the ranks
        b.force = Vec3{qs::mpi_sum(b.force.x), qs::mpi_sum(b.force.y), qs::mpi_sum(b.force.z)};
        b.torque = Vec3{qs::mpi_sum(b.torque.x), qs::mpi_sum(b.torque.y), qs::mpi_sum(b.torque.z)};
      }
    } else {
      sys.commit(q, w);
    }
    if (distributed) {  // each candidate counted by the rank of its first end
      double owned_candidates = 0;
      for (std::size_t c = 0; c < w.contacts.size(); ++c) owned_candidates += lay.owned[w.contacts.i[c]];
      st.contact_candidates = static_cast<std::size_t>(qs::mpi_sum(owned_candidates));
    } else {
      st.contact_candidates = w.contacts.size();
    }
    const auto T4 = std::chrono::steady_clock::now();
    q_prev = q;
    dz_prev = dz;
    st.increments = k + 1;
    st.newton_iterations += nr.iterations;
    st.linear_iterations += nr.linear_iterations;
    st.factorizations += nr.factorizations;
    st.residual_rel = std::max(st.residual_rel, nr.residual_rel);
    st.assembly_s += nr.seconds_assembly;
    st.linear_s += nr.seconds_linear;
    st.evaluation_s += nr.seconds_evaluation;
    pr.load_steps = k;
    w.step = k;
    w.time_s = dz / spec.v_load_m_s;
    const auto T5 = std::chrono::steady_clock::now();
    if (distributed) {
      update_energy(m, w, lay.owned);
      w.energy.bond_elastic = qs::mpi_sum(w.energy.bond_elastic);
      w.energy.contact_elastic = qs::mpi_sum(w.energy.contact_elastic);
      w.energy.kinetic_translational = qs::mpi_sum(w.energy.kinetic_translational);
      w.energy.kinetic_rotational = qs::mpi_sum(w.energy.kinetic_rotational);
    } else {
      update_energy(m, w);
    }
    sync();
    const auto T6 = std::chrono::steady_clock::now();
    if (debug) {  // where an increment's time goes (FLEXDEM_NEWTON_DEBUG)
      auto D = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
      fmt::print(stderr,
                 "increment {}: {:.3f} s: system {:.3f}, settle {:.3f}, solve {:.3f} (evaluation "
                 "{:.3f}, assembly {:.3f}, linear {:.3f}), commit {:.3f}, energies {:.3f}\n",
                 k, D(T0, T6), D(T0, T1), D(T1, T2), D(T2, T3), nr.seconds_evaluation,
                 nr.seconds_assembly, nr.seconds_linear, D(T3, T4), D(T5, T6));
    }
    if (k == total) break;  // recorded below, with the whole state
    const Record r = make_record(k);
    // (Rank 0 decides: only it records, so only its snapshots are current.)
    const bool whole =
        distributed &&
        qs::mpi_max(records && ss.wants_state && ss.wants_state(r.dz_m) ? 1.0 : 0.0) > 0;
    if (whole) s = qs::gather_whole(*slab);
    if (records) record(r);
    if (whole) s = qs::without_particles(s);  // back to the bodies, step, time and energies
  }
  // The last increment: the solver's memory freed first, so that rank 0's whole state does not
  // come on top of it.
  solver.reset();
  if (distributed) {
    s = qs::gather_whole(*slab);
    slab.reset();
  }
  if (records) record(make_record(total));
  pr.phase = Progress::done;
  st.solve_wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return st;
}

}  // namespace flexdem::bending
