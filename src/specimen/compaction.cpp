#include "specimen/compaction.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include <fmt/format.h>

#include "core/portable_math.hpp"
#include "integrate/time_step.hpp"
#include "laws/hertz_mindlin.hpp"
#include "neighbor/verlet_list.hpp"
#include "specimen/fire.hpp"
#include "step/engine.hpp"

namespace flexdem::specimen {

namespace {

/// Creates the six walls in `m` (and their states in `s`, unless restored) and places them on the
/// faces of `box`.
void set_walls(Model& m, State& s, const std::array<double, 3>& box) {
  if (m.bodies.empty()) {
    const char* names[6] = {"wall_x-", "wall_x+", "wall_y-", "wall_y+", "wall_z-", "wall_z+"};
    for (int k = 0; k < 6; ++k) {
      BodyShape b;
      b.name = names[k];
      b.kind = BodyKind::plane;
      Vec3 nrm{0, 0, 0};
      (k / 2 == 0 ? nrm.x : k / 2 == 1 ? nrm.y : nrm.z) = (k % 2 == 0) ? 1.0 : -1.0;
      b.normal = nrm;
      b.restitution = 1.0;
      m.bodies.push_back(b);
    }
  }
  if (s.bodies.size() != m.bodies.size()) s.bodies.assign(m.bodies.size(), BodyState{});
  for (int k = 0; k < 6; ++k) {
    Vec3 p{0, 0, 0};
    const double half = 0.5 * box[static_cast<std::size_t>(k / 2)] * (k % 2 == 0 ? -1.0 : 1.0);
    (k / 2 == 0 ? p.x : k / 2 == 1 ? p.y : p.z) = half;
    s.bodies[static_cast<std::size_t>(k)].position = p;
  }
}

/// Sets the material modulus (keeping Poisson's ratio) and rebuilds the pair tables.
void set_modulus(Model& m, const Material& real, double youngs_Pa) {
  m.materials[0] = real;
  m.materials[0].shear_modulus_Pa = youngs_Pa / (2.0 * (1.0 + real.poisson));
  m.finalize_pairs(1.0, 0.0);
}

/// A stable step for the dense shell packing that compression will reach, whatever the current
/// packing: every particle with 12 shell contacts at the deepest shell overlap (2 s) against the
/// lightest partner (Gershgorin row sum, as in integrate/time_step.cpp), times a safety of 0.3.
double dense_shell_dt(const Model& m, const State& s) {
  const Particles& p = s.particles;
  double rmin = 1e300, shell = 0, mmin = 1e300;
  for (std::size_t a = 0; a < p.size(); ++a) {
    rmin = std::min(rmin, p.radius[a]);
    shell = std::max(shell, p.contact_radius[a] - p.radius[a]);
    mmin = std::min(mmin, p.mass(a));
  }
  const double rc = rmin + shell, Rs = 0.5 * rc;
  const double ov = std::max(2.0 * shell, 0.05 * rc);
  // Shell and core springs act together; the core at 1% overlap of the smallest radius.
  // The core term: R* = rmin/2 at overlap 0.01 rmin (passed as the product's two factors).
  const double S = laws::HertzMindlin::normal_stiffness(m.pp(0, 0).E_star_Pa, Rs, ov) +
                   laws::HertzMindlin::normal_stiffness(m.core_repulsion_E_star_Pa,
                                                        0.5 * rmin * 0.01, rmin);
  const double w2 = 12.0 * 2.0 * S / mmin + 2.0 * S / mmin;  // 12 partners + a wall
  return 0.3 * 2.0 / std::sqrt(w2);
}

/// Shrinks the box and every particle centre by the factor g about the origin (one compression
/// stage; the last one lands exactly on `target`). The Verlet reference moves with them
/// (neighbor/verlet_list.cpp), so the list is rebuilt for relative motion only.
void affine_stage(Model& m, State& s, std::array<double, 3>& box,
                  const std::array<double, 3>& target, double g, bool last) {
  if (last) g = target[0] / box[0];
  for (int k = 0; k < 3; ++k) box[k] = last ? target[k] : box[k] * g;
  Particles& p = s.particles;
  for (std::size_t a = 0; a < p.size(); ++a) p.x[a] *= g, p.y[a] *= g, p.z[a] *= g;
  Contacts& c = s.contacts;
  for (std::size_t a = 0; a < c.ref_x.size(); ++a)
    c.ref_x[a] *= g, c.ref_y[a] *= g, c.ref_z[a] *= g;
  c.affine_since_build *= g;
  set_walls(m, s, box);
}

/// Sets every velocity and angular velocity to zero.
void at_rest(Particles& p) {
  for (std::size_t a = 0; a < p.size(); ++a) {
    p.set_vel(a, {0, 0, 0});
    p.set_omega(a, {0, 0, 0});
  }
}

/// Largest |F| over the free particles (after a step).
double max_force(const Particles& p) {
  double f2 = 0;
  for (std::size_t a = 0; a < p.size(); ++a)
    if (p.motion[a] == Motion::free)
      f2 = std::max(f2, p.fx[a] * p.fx[a] + p.fy[a] * p.fy[a] + p.fz[a] * p.fz[a]);
  return std::sqrt(f2);
}

}  // namespace

std::int64_t contact_radius_pairs(const Particles& p) {
  Contacts c;
  verlet_rebuild(p, Partners{}, 1e-12, true, c);
  std::int64_t n = 0;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const auto i = c.i[k], j = c.j[k];
    if (norm(p.pos(j) - p.pos(i)) <= p.contact_radius[i] + p.contact_radius[j]) ++n;
  }
  return n;
}

double wall_overlap_rel(const Particles& p, const std::array<double, 3>& box) {
  double worst = 0;
  for (std::size_t a = 0; a < p.size(); ++a) {
    const double out = std::max({std::abs(p.x[a]) - 0.5 * box[0], std::abs(p.y[a]) - 0.5 * box[1],
                                 std::abs(p.z[a]) - 0.5 * box[2]}) + p.radius[a];
    worst = std::max(worst, out / p.radius[a]);
  }
  return worst;
}

void physical_overlaps(const Model& m, const State& s, double& max_rel, double& max_force,
                       std::int64_t& touching) {
  const Particles& p = s.particles;
  Contacts c;
  verlet_rebuild(p, Partners{}, 1e-12, false, c);
  max_rel = 0, max_force = 0, touching = 0;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const auto i = c.i[k], j = c.j[k];
    const double dist = norm(p.pos(j) - p.pos(i));
    const double ov = p.radius[i] + p.radius[j] - dist;
    if (ov <= 0) continue;
    ++touching;
    max_rel = std::max(max_rel, ov / std::min(p.radius[i], p.radius[j]));
    const double Rs = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
    max_force = std::max(max_force, laws::HertzMindlin::elastic_normal_force(
                                        m.pp(p.material[i], p.material[j]).E_star_Pa, Rs, ov));
  }
}

CompactionReport compact(Model& m, State& s, const std::array<double, 3>& initial_box,
                         const CompactionParams& prm, CompactionProgress& prog,
                         const SafePoint& safe_point) {
  const Material real = m.materials[0];
  const bool fresh = prog.phase == CompactionProgress::start;
  if (fresh) {
    prog = CompactionProgress{};
    prog.box_m = initial_box;
    s.bodies.clear();
    s.bonds.clear();
  }
  CompactionReport& rep = prog.rep;
  std::array<double, 3>& box = prog.box_m;
  // The model of every phase is rebuilt from `real` and the parameters, so a resumed run sees
  // exactly the model the interrupted one had. set_walls keeps s.bodies (restored) as they are.
  m.bodies.clear();
  set_walls(m, s, box);
  m.viscous_damping_per_s = 0;
  m.bond_hertz = false;
  double rmin = 1e300;
  for (double r : s.particles.radius) rmin = std::min(rmin, r);
  m.neighbor_skin_m = 0.2 * rmin;
  auto at_safe_point = [&] {
    if (safe_point) safe_point(prog);
  };

  // Stage B (and the soft cores before it) start afresh when the phase before ended in this
  // call, and resume when the call began in them.
  bool b_fresh = false, soft_fresh = false;
  // Shrink factor per stage, the last stage landing exactly on the target (from the initial
  // box, so a resumed run computes the same factor).
  const double ratio = initial_box[0] / prm.target_box_m[0];
  const auto stages = static_cast<std::int64_t>(
      std::ceil(pmath::log(ratio) / -pmath::log(1.0 - prm.stage_strain)));
  const double f = pmath::pow(1.0 / ratio, 1.0 / static_cast<double>(std::max<std::int64_t>(1, stages)));
  auto report_stage = [&](std::int64_t st) {
    if (prm.verbose && (st % 50 == 0 || st == stages))
      fmt::print("  compress stage {:>4d}/{}: box {:.4g} x {:.4g} x {:.4g} mm\n", st, stages,
                 box[0] * 1e3, box[1] * 1e3, box[2] * 1e3);
  };
  m.bodies_on_contact_radius = prm.walls_on_contact_radius;

  // ---- Stage A, the study's procedure: real contacts on the contact radii, time steps ----
  if (prog.phase <= CompactionProgress::final_shells && prm.procedure == Procedure::dynamic) {
    // The real material with its damping on particle pairs and walls, no core repulsion: the
    // cores meet only where a shell overlap exceeds two shells (then stage B separates them).
    m.core_repulsion_E_star_Pa = 0;
    m.materials[0] = real;
    for (auto& b : m.bodies) b.restitution = prm.dynamic_restitution;
    m.finalize_pairs(prm.dynamic_restitution, 0.0);
    m.viscous_damping_per_s = prm.dynamic_damping_per_s;
    if (fresh) s.use_contact_radius = true;
    // A fixed step, stable for the densest shell packing (so a resumed run has the same one).
    m.dt_s = dense_shell_dt(m, s);
    std::optional<Engine> eng;
    if (fresh) eng.emplace(m, s);
    else eng.emplace(m, s, Engine::Resume{});
    if (fresh) prog.phase = CompactionProgress::compress;
    for (std::int64_t st = prog.stages_done + 1;
         prog.phase == CompactionProgress::compress && st <= stages; ++st) {
      affine_stage(m, s, box, prm.target_box_m, f, st == stages);
      for (int k = 0; k < prm.dynamic_stage_steps; ++k) eng->step();
      rep.shell_iterations += prm.dynamic_stage_steps;
      ++rep.stages;
      prog.stages_done = st;
      report_stage(st);
      if (st == stages) prog.phase = CompactionProgress::final_shells, prog.iterations_done = 0;
      at_safe_point();
    }
    if (prog.phase == CompactionProgress::compress) prog.phase = CompactionProgress::final_shells;
    // Settling at the target box, until the largest force is small or the steps run out.
    while (prog.phase == CompactionProgress::final_shells) {
      bool settled = false;
      for (int k = 0; k < 200 && prog.iterations_done < prm.dynamic_final_steps; ++k) {
        eng->step();
        ++prog.iterations_done;
        ++rep.shell_iterations;
        if (max_force(s.particles) < prm.stage_force_tol_N) {
          settled = true;
          break;
        }
      }
      if (settled || prog.iterations_done >= prm.dynamic_final_steps) {
        at_rest(s.particles);
        prog.phase = CompactionProgress::soft_cores;
        prog.iterations_done = 0;
        soft_fresh = true;
        break;
      }
      at_safe_point();
    }
    m.viscous_damping_per_s = 0;
  }
  // The real law on the contact radii leaves deep physical overlaps, between particles and into
  // the walls (docs/generator.md, "Procedures"): too stiff for the real cores to undo in one go.
  // They are first pushed apart by cores of the generation-only modulus, shells off, until the
  // deepest overlap is below 2 % of a radius; stage B then finishes with the real material.
  if (prog.phase == CompactionProgress::soft_cores) {
    m.materials[0] = real;
    for (auto& b : m.bodies) b.restitution = 1.0;
    set_modulus(m, real, prm.core_modulus_Pa);
    m.bodies_on_contact_radius = false;
    if (soft_fresh) {
      s.use_contact_radius = false;
      std::int64_t touching = 0;
      double f_unused = 0;
      physical_overlaps(m, s, rep.stage_a_overlap_rel, f_unused, touching);
      rep.stage_a_wall_overlap_rel = wall_overlap_rel(s.particles, box);
      rep.stage_a_contact_pairs = contact_radius_pairs(s.particles);
      if (prm.verbose)
        fmt::print("  end of dynamic compression: {} pairs with overlapping contact radii, max "
                   "physical overlap {:.3g} r, {} touching pairs, deepest wall penetration "
                   "{:.3g} r\n",
                   rep.stage_a_contact_pairs, rep.stage_a_overlap_rel, touching,
                   rep.stage_a_wall_overlap_rel);
    }
    std::optional<Engine> eng;
    if (soft_fresh) eng.emplace(m, s);
    else eng.emplace(m, s, Engine::Resume{});
    FireParams fp;
    fp.dt_max_factor = 1.0;
    // The step is stable, and also short enough that the first kick of the deepest overlaps
    // moves no sphere by more than 2 % of its radius (F/m dt^2/2 <= 0.02 r): these forces are
    // large, and the engine stops a run whose spheres move more than 0.1 r in one step.
    double dt0 = prog.fire.dt0_s;
    if (soft_fresh) {
      dt0 = estimate_time_step(m, s, 0.3, 0.01).dt_s;
      const Particles& p = s.particles;
      for (std::size_t a = 0; a < p.size(); ++a) {
        const double fa = std::sqrt(p.fx[a] * p.fx[a] + p.fy[a] * p.fy[a] + p.fz[a] * p.fz[a]);
        if (fa > 0) dt0 = std::min(dt0, std::sqrt(0.04 * p.radius[a] * p.mass(a) / fa));
      }
    }
    Fire fire(m, *eng, dt0, fp);
    if (!soft_fresh) fire.restore(prog.fire);
    auto deepest = [&] {
      double rel = 0, f_unused = 0;
      std::int64_t t = 0;
      physical_overlaps(m, s, rel, f_unused, t);
      return std::max(rel, wall_overlap_rel(s.particles, box));
    };
    while (deepest() > 0.02 && prog.iterations_done < prm.core_max_iterations) {
      for (int k = 0; k < 200; ++k, ++prog.iterations_done) fire.iterate();
      rep.core_iterations = fire.iterations();
      prog.fire = fire.save();
      at_safe_point();
    }
    at_rest(s.particles);
    prog.phase = CompactionProgress::cores;
    prog.iterations_done = 0;
    b_fresh = true;
  }

  // ---- Stage A: affine compression with soft shells ----
  if (prog.phase <= CompactionProgress::final_shells) {
    set_modulus(m, real, prm.shell_modulus_Pa);
    // Cores repel with a generation-only modulus, walls act on the cores with it too.
    {
      Material core = real;
      core.shear_modulus_Pa = prm.core_modulus_Pa / (2.0 * (1.0 + real.poisson));
      const PairParams cp = make_pair_params(core, core, 1.0, 0.0);
      m.core_repulsion_E_star_Pa = cp.E_star_Pa;
      for (auto& bp : m.body_pairs) bp = cp;
    }
    if (fresh) s.use_contact_radius = true;
    std::optional<Engine> eng;
    if (fresh) eng.emplace(m, s);
    else eng.emplace(m, s, Engine::Resume{});
    FireParams fp;
    fp.dt_max_factor = 3.0;
    Fire fire(m, *eng, fresh ? dense_shell_dt(m, s) : prog.fire.dt0_s, fp);
    if (!fresh) fire.restore(prog.fire);
    if (fresh) prog.phase = CompactionProgress::compress;
    for (std::int64_t st = prog.stages_done + 1;
         prog.phase == CompactionProgress::compress && st <= stages; ++st) {
      affine_stage(m, s, box, prm.target_box_m, f, st == stages);
      fire.restart();
      for (int it = 0; it < prm.stage_iterations; ++it)
        if (fire.iterate() < prm.stage_force_tol_N) break;
      ++rep.stages;
      prog.stages_done = st;
      report_stage(st);
      if (st == stages) {
        // The shells' final relaxation starts from rest with a fresh FIRE step.
        fire.restart();
        prog.phase = CompactionProgress::final_shells;
        prog.iterations_done = 0;
      }
      prog.fire = fire.save();
      at_safe_point();
    }
    if (stages <= 0 && prog.phase == CompactionProgress::compress) {
      fire.restart();
      prog.phase = CompactionProgress::final_shells;
      prog.iterations_done = 0;
    }
    while (prog.phase == CompactionProgress::final_shells) {
      bool converged = false;
      for (int k = 0; k < 200 && prog.iterations_done < prm.final_shell_iterations; ++k) {
        ++prog.iterations_done;
        if (fire.iterate() < prm.stage_force_tol_N) {
          converged = true;
          break;
        }
      }
      rep.shell_iterations = fire.iterations();
      if (converged || prog.iterations_done >= prm.final_shell_iterations) {
        prog.phase = CompactionProgress::cores;
        prog.iterations_done = 0;
        b_fresh = true;
        break;  // stage B's safe points follow; its FIRE state is not this one
      }
      prog.fire = fire.save();
      at_safe_point();
    }
  }

  // ---- Stage B: real cores, no shells, walls fixed at the target ----
  m.core_repulsion_E_star_Pa = 0;
  m.bodies_on_contact_radius = false;
  for (auto& b : m.bodies) b.restitution = 1.0;
  set_modulus(m, real, real.youngs_modulus_Pa());
  if (prog.phase == CompactionProgress::cores) {
    s.use_contact_radius = false;
    std::optional<Engine> eng;
    if (b_fresh) eng.emplace(m, s);
    else eng.emplace(m, s, Engine::Resume{});
    double max_rel = 0, max_f = 0;
    std::int64_t touching = 0;
    physical_overlaps(m, s, max_rel, max_f, touching);
    FireParams fp;
    // FIRE may grow its step to 3 times the stable one while the overlaps are shallow (the
    // soft-shell procedure leaves at most ~0.05 r); deep ones (the dynamic procedure leaves up to
    // ~0.2 r) stiffen too fast for that, so there it keeps the stable step. On resume the
    // overlaps are those of the safe point, which were never deeper than at the start.
    fp.dt_max_factor = max_rel > 0.05 ? 1.0 : 3.0;
    Fire fire(m, *eng, b_fresh ? estimate_time_step(m, s, 0.3, 0.01).dt_s : prog.fire.dt0_s, fp);
    if (!b_fresh) fire.restore(prog.fire);
    if (prm.verbose && b_fresh)
      fmt::print("  core relaxation: start max overlap {:.3g} r, {} touching pairs\n", max_rel,
                 touching);
    if (b_fresh) {
      prog.fire = fire.save();
      at_safe_point();
    }
    while (max_rel > 0.5 * prm.overlap_bound && prog.iterations_done < prm.core_max_iterations) {
      for (int k = 0; k < 200; ++k, ++prog.iterations_done) fire.iterate();
      physical_overlaps(m, s, max_rel, max_f, touching);
      if (prm.verbose && prog.iterations_done % 10000 == 0)
        fmt::print("  core relaxation: {} iterations, max overlap {:.3g} r, {} touching pairs\n",
                   prog.iterations_done, max_rel, touching);
      rep.core_iterations = fire.iterations();
      prog.fire = fire.save();
      at_safe_point();
    }
    rep.core_iterations = fire.iterations();
    // Remove the walls' last kick: the state is meant to be at rest.
    at_rest(s.particles);
    prog.phase = CompactionProgress::done;
  }
  s.use_contact_radius = false;
  physical_overlaps(m, s, rep.max_overlap_rel, rep.max_contact_force_N, rep.touching_pairs);
  rep.reached = rep.max_overlap_rel <= prm.overlap_bound;
  rep.box_m = box;
  m.bodies.clear();
  s.bodies.clear();
  m.finalize_pairs(1.0, 0.0);
  return rep;
}

}  // namespace flexdem::specimen
