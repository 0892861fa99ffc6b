#include "specimen/generation.hpp"

#include <algorithm>
#include <numbers>
#include <optional>
#include <stdexcept>

#include <fmt/format.h>

#include "core/errors.hpp"
#include "core/portable_math.hpp"
#include "core/version.hpp"
#include "integrate/time_step.hpp"
#include "io/checkpoint_state.hpp"
#include "io/packing_csv.hpp"
#include "specimen/placement.hpp"
#include "step/engine.hpp"

namespace flexdem::specimen {

Generation::Generation(const GenerationSpec& spec, std::string dir,
                       std::chrono::steady_clock::time_point started)
    : spec_(spec), dir_(std::move(dir)), started_(started) {
  m_.materials.push_back(spec_.material);
  m_.finalize_pairs(1.0, 0.0);
  // Surface gap up to which pairs are bonded: two shells (spec §3), unless bond.target_bonds
  // relaxes it.
  ck_.bond_gap_m = 2 * spec_.shell_m;
}

void Generation::draw() {
  std::vector<double>& d = ck_.diameters;
  ck_.rng.seed(spec_.seed);
  ck_.box_m = spec_.box_m;
  if (spec_.import_csv) {
    io::read_packing_csv(spec_.import_file, spec_.import_unit_m, spec_.shell_m,
                         spec_.material.density_kg_m3, s_.particles);
    // Centre the physical envelope at the origin (the frame of the bending test, spec §5).
    Particles& p = s_.particles;
    std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (std::size_t k = 0; k < p.size(); ++k) {
      const double q[3] = {p.x[k], p.y[k], p.z[k]};
      for (int a = 0; a < 3; ++a)
        lo[a] = std::min(lo[a], q[a] - p.radius[k]), hi[a] = std::max(hi[a], q[a] + p.radius[k]);
    }
    const Vec3 centre{0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
    for (std::size_t k = 0; k < p.size(); ++k) p.set_pos(k, p.pos(k) - centre);
    if (spec_.box_from_particles)
      for (int a = 0; a < 3; ++a) ck_.box_m[a] = hi[a] - lo[a];
    for (std::size_t k = 0; k < p.size(); ++k) d.push_back(2 * p.radius[k]);
  }
  n_ = spec_.import_csv ? d.size() : spec_.n;
  check_box();
  if (!spec_.import_csv) {
    d = draw_diameters(spec_.psd, n_, ck_.rng);
    const double target_volume = spec_.solid_volume_m3;
    if (target_volume > 0) {
      if (target_volume >= box_volume_m3())
        throw InputError(fmt::format(
            "{}: key 'specimen.solid_volume' = {:g} m^3 is not smaller than the box volume {:g} "
            "m^3 (specimen.box)",
            spec_.source_name, target_volume, box_volume_m3()));
      rescale_to_solid_volume(d, target_volume);
    }
  }
  check();
}

void Generation::resume(const io::CheckpointReader& r) {
  // What the start drew or read comes from the checkpoint; the rest is recomputed from the spec
  // exactly as the first start computed it.
  resumed_ = true;
  io::load_state(r, s_);
  ck_.load(r);
  wall_before_ = ck_.wall_s;
  if (ck_.diameters.size() != s_.particles.size())
    throw io::CheckpointError(r.name() + ": 'gen.diameters' and the particles disagree in size");
  n_ = ck_.diameters.size();
  check_box();
  check();
}

void Generation::check_box() const {
  const auto& box = ck_.box_m;
  for (int k = 0; k < 3; ++k)
    if (!(box[k] > 0))
      throw InputError(fmt::format("{}: key 'specimen.box' = [{:g}, {:g}, {:g}] m must be "
                                   "positive in every direction",
                                   spec_.source_name, box[0], box[1], box[2]));
}

void Generation::check() {
  const std::string& src = spec_.source_name;
  const auto& box = ck_.box_m;
  const std::vector<double>& d = ck_.diameters;
  vsolid_ = 0, dmin_ = 1e300, dmax_ = 0;
  for (double x : d)
    vsolid_ += std::numbers::pi / 6 * x * x * x, dmin_ = std::min(dmin_, x),
        dmax_ = std::max(dmax_, x);
  if (vsolid_ >= box_volume_m3())
    throw InputError(fmt::format("{}: the particles' solid volume {:g} m^3 exceeds the box volume "
                                 "{:g} m^3 (specimen.box, specimen.n, psd)",
                                 src, vsolid_, box_volume_m3()));
  if (!spec_.import_csv && spec_.shell_m >= 0.5 * dmin_)
    throw InputError(fmt::format("{}: key 'specimen.shell' = {:g} m is not smaller than the "
                                 "smallest radius {:g} m",
                                 src, spec_.shell_m, 0.5 * dmin_));
  if (dmax_ > *std::min_element(box.begin(), box.end()))
    throw InputError(fmt::format("{}: the box ({:g} x {:g} x {:g} m, specimen.box) is smaller "
                                 "than the largest particle ({:g} m)",
                                 src, box[0], box[1], box[2], dmax_));
  // The packing-density cuboids depend only on the box and d50: check them before any work.
  d50_ = mass_quantile(d, 0.5);
  const std::vector<double>& fr = spec_.packing_fractions;
  for (double f : fr)
    if (!(f > 0 && f <= 1))
      throw InputError(fmt::format("{}: key 'packing.fractions' holds {:g}: entries are "
                                   "fractions in (0, 1] of the box less the wall margins",
                                   src, f));
  try {
    cuboids_ = default_cuboids(box, d50_);
  } catch (const std::invalid_argument& e) {
    throw InputError(fmt::format("{}: the box (specimen.box = [{:g}, {:g}, {:g}] m) is too "
                                 "small to measure the bulk packing density: every side must "
                                 "be longer than 4 d50,3 = {:g} m ({})",
                                 src, box[0], box[1], box[2], 4 * d50_, e.what()));
  }
  if (!fr.empty()) {
    cuboids_.clear();
    for (double f : fr)
      cuboids_.push_back(
          {f * (box[0] - 4 * d50_), f * (box[1] - 4 * d50_), f * (box[2] - 4 * d50_)});
  }
}

std::string Generation::resume_point() const {
  const CompactionProgress& p = ck_.progress;
  if (ck_.stage == GenerationCheckpoint::relax) return "relaxation after bonding";
  if (p.phase <= CompactionProgress::compress)
    return fmt::format("compression stage {}", p.stages_done + 1);
  if (p.phase == CompactionProgress::final_shells)
    return spec_.procedure == "dynamic" ? "settling at the target box" : "relaxation with shells";
  if (p.phase == CompactionProgress::soft_cores) return "separation of the cores";
  return "core relaxation";
}

void Generation::run(const std::function<void()>& safe_point) {
  CompactionReport& rep = ck_.progress.rep;
  const auto& box = ck_.box_m;
  at_ = &ck_.progress;
  if (ck_.stage == GenerationCheckpoint::compaction) {
    if (spec_.import_csv) {
      // An imported packing is measured and bonded as it is: its overlaps are reported, not
      // fixed.
      physical_overlaps(m_, s_, rep.max_overlap_rel, rep.max_contact_force_N, rep.touching_pairs);
      rep.reached = rep.max_overlap_rel <= spec_.compaction.overlap_bound;
      rep.box_m = box;
    } else {
      // ---- place ----
      const double scale = pmath::cbrt(spec_.initial_box_ratio * vsolid_ / box_volume_m3());
      const std::array<double, 3> box0{box[0] * scale, box[1] * scale, box[2] * scale};
      if (!resumed_) {
        place_random(ck_.diameters, spec_.shell_m, box0, spec_.material.density_kg_m3, ck_.rng,
                     s_.particles);
        fmt::print("placed at random in {:.4g} x {:.4g} x {:.4g} mm (V_box/V_particles = {:g})\n",
                   box0[0] * 1e3, box0[1] * 1e3, box0[2] * 1e3, spec_.initial_box_ratio);
      }
      // ---- compress ----
      CompactionParams cp = spec_.compaction;
      cp.target_box_m = box;
      compact(m_, s_, box0, cp, ck_.progress, [&](const CompactionProgress& pr) {
        at_ = &pr;
        safe_point();
      });
      at_ = &ck_.progress;
    }
  }
  measure_and_bond();
  relax(safe_point);
}

void Generation::measure_and_bond() {
  BondSpec bs = spec_.bond;
  bs.rule = "contact_radius";
  s_.use_contact_radius = false;
  if (ck_.stage == GenerationCheckpoint::compaction) {
    pd_ = nested_cuboid_density(s_.particles, Vec3{0, 0, 0}, cuboids_);
    if (spec_.target_bonds > 0) {
      // The study's bond count at the cost of its bonding rule: bond the target_bonds closest
      // pairs by surface gap (docs/generator.md, "Matching the study's bond count").
      try {
        ck_.bond_gap_m = gap_for_bond_count(
            s_.particles, static_cast<std::size_t>(spec_.target_bonds), 0.5 * (dmin_ + dmax_));
      } catch (const std::invalid_argument& e) {
        throw InputError(fmt::format("{}: key 'bond.target_bonds' = {}: no bonding gap up to a "
                                     "mean diameter gives that many bonds ({})",
                                     spec_.source_name, spec_.target_bonds, e.what()));
      }
      bs.rule = "gap";
      bs.max_gap_m = ck_.bond_gap_m;
    }
    create_bonds(m_, s_, bs);
    if (spec_.import_csv && spec_.target_bonds == 0) {
      // An imported packing may bring its own contact radii: report the widest gap bonded.
      const Particles& p = s_.particles;
      double gap = 0;
      const Bonds& pb = s_.bonds.parallel();
      for (std::size_t q = 0; q < pb.size(); ++q) {
        const auto i = pb.i[q], j = pb.j[q];
        gap = std::max(gap, norm(p.pos(j) - p.pos(i)) - p.radius[i] - p.radius[j]);
      }
      ck_.bond_gap_m = gap;
    }
  } else {
    // The packing was measured before the bonds and the relaxation; the checkpoint kept it.
    pd_.mean = ck_.pd_f64[0];
    pd_.density.assign(ck_.pd_f64.begin() + 1, ck_.pd_f64.end());
    const std::vector<double>& c = ck_.pd_cuboids;
    for (std::size_t k = 0; k + 2 < c.size(); k += 3)
      pd_.cuboids_m.push_back({c[k], c[k + 1], c[k + 2]});
  }
  ck_.pd_f64.assign(1, pd_.mean);
  ck_.pd_f64.insert(ck_.pd_f64.end(), pd_.density.begin(), pd_.density.end());
  ck_.pd_cuboids.clear();
  for (const auto& q : pd_.cuboids_m)
    ck_.pd_cuboids.insert(ck_.pd_cuboids.end(), q.begin(), q.end());
}

void Generation::relax(const std::function<void()>& safe_point) {
  // ---- release: walls are gone; a brief damped relaxation with the bonds (spec §4.5) ----
  if (spec_.relax_steps <= 0) return;
  m_.viscous_damping_per_s = spec_.relax_damping_per_s;
  m_.bond_hertz = true;
  m_.neighbor_skin_m = 0.1 * dmin_;
  m_.finalize_pairs(0.9, 0.0);
  std::optional<Engine> eng;
  if (ck_.stage == GenerationCheckpoint::relax) {
    eng.emplace(m_, s_, Engine::Resume{});
    m_.dt_s = ck_.dt_s;
  } else {
    eng.emplace(m_, s_);
    m_.dt_s = estimate_time_step(m_, s_, 0.3, 0.01).dt_s;
    ck_.relax_done = 0;
  }
  ck_.stage = GenerationCheckpoint::relax;
  while (ck_.relax_done < spec_.relax_steps) {
    eng->step();
    ++ck_.relax_done;
    safe_point();
  }
  for (std::size_t k = 0; k < s_.particles.size(); ++k) {
    s_.particles.set_vel(k, {0, 0, 0});
    s_.particles.set_omega(k, {0, 0, 0});
  }
  m_.viscous_damping_per_s = 0;
}

void Generation::write_checkpoint() const {
  io::CheckpointWriter cw;
  cw.put_text("run.kind", "generate");
  cw.put_text("run.flexdem_version", version());
  io::save_state(cw, s_);
  // The sections as they stand at this safe point: the compaction's progress there.
  GenerationCheckpoint ck = ck_;
  ck.progress = *at_;
  if (ck.stage == GenerationCheckpoint::compaction) ck.relax_done = 0;
  ck.dt_s = m_.dt_s;
  ck.wall_s = wall_s();
  ck.save(cw);
  cw.write_atomic(dir_ + "/checkpoint.bin");
}

double Generation::wall_s() const {
  return wall_before_ +
         std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
}

bool Generation::bounds_met() const {
  const CompactionReport& rep = ck_.progress.rep;
  return rep.reached && rep.max_contact_force_N <= spec_.force_bound_N;
}

}  // namespace flexdem::specimen
