#include "specimen/generation_checkpoint.hpp"

#include <sstream>
#include <string>

#include <fmt/format.h>

namespace flexdem::specimen {

namespace {

void put_progress(io::CheckpointWriter& w, const CompactionProgress& p) {
  w.put_scalar("gen.c.phase", p.phase);
  w.put_scalar("gen.c.stages_done", p.stages_done);
  w.put_scalar("gen.c.iterations_done", p.iterations_done);
  w.put("gen.c.box", std::vector<double>{p.box_m[0], p.box_m[1], p.box_m[2]});
  w.put("gen.c.fire_f64", std::vector<double>{p.fire.dt_s, p.fire.dt0_s, p.fire.alpha});
  w.put("gen.c.fire_i64", std::vector<std::int64_t>{p.fire.n_pos, p.fire.iterations});
  const CompactionReport& r = p.rep;
  w.put("gen.c.rep_f64", std::vector<double>{r.box_m[0], r.box_m[1], r.box_m[2],
                                             r.max_overlap_rel, r.max_contact_force_N});
  w.put("gen.c.rep_i64", std::vector<std::int64_t>{r.touching_pairs, r.stages,
                                                   r.shell_iterations, r.core_iterations,
                                                   r.reached ? 1 : 0});
  w.put("gen.c.rep_stage_a_f64",
        std::vector<double>{r.stage_a_overlap_rel, r.stage_a_wall_overlap_rel,
                            static_cast<double>(r.stage_a_contact_pairs)});
}

std::vector<double> get_f64(const io::CheckpointReader& r, const std::string& name,
                            std::size_t n) {
  std::vector<double> v;
  r.get(name, v);
  if (v.size() != n)
    throw io::CheckpointError(fmt::format("{}: section '{}' holds {} values, expected {}",
                                          r.name(), name, v.size(), n));
  return v;
}

std::vector<std::int64_t> get_i64(const io::CheckpointReader& r, const std::string& name,
                                  std::size_t n) {
  std::vector<std::int64_t> v;
  r.get(name, v);
  if (v.size() != n)
    throw io::CheckpointError(fmt::format("{}: section '{}' holds {} values, expected {}",
                                          r.name(), name, v.size(), n));
  return v;
}

CompactionProgress get_progress(const io::CheckpointReader& r) {
  CompactionProgress p;
  p.phase = r.scalar_i64("gen.c.phase");
  if (p.phase < CompactionProgress::start ||
      p.phase > CompactionProgress::soft_cores)
    throw io::CheckpointError(fmt::format("{}: unknown compaction phase {}", r.name(), p.phase));
  p.stages_done = r.scalar_i64("gen.c.stages_done");
  p.iterations_done = r.scalar_i64("gen.c.iterations_done");
  const auto b = get_f64(r, "gen.c.box", 3);
  p.box_m = {b[0], b[1], b[2]};
  const auto ff = get_f64(r, "gen.c.fire_f64", 3);
  const auto fi = get_i64(r, "gen.c.fire_i64", 2);
  p.fire = FireState{ff[0], ff[1], ff[2], fi[0], fi[1]};
  const auto rf = get_f64(r, "gen.c.rep_f64", 5);
  const auto ri = get_i64(r, "gen.c.rep_i64", 5);
  CompactionReport& q = p.rep;
  q.box_m = {rf[0], rf[1], rf[2]};
  q.max_overlap_rel = rf[3], q.max_contact_force_N = rf[4];
  q.touching_pairs = ri[0], q.stages = ri[1], q.shell_iterations = ri[2];
  q.core_iterations = ri[3], q.reached = ri[4] != 0;
  if (r.has("gen.c.rep_stage_a_f64")) {  // absent in checkpoints of earlier versions
    const auto ra = get_f64(r, "gen.c.rep_stage_a_f64", 3);
    q.stage_a_overlap_rel = ra[0], q.stage_a_wall_overlap_rel = ra[1];
    q.stage_a_contact_pairs = static_cast<std::int64_t>(ra[2]);
  }
  return p;
}

}  // namespace

void GenerationCheckpoint::save(io::CheckpointWriter& cw) const {
  cw.put_scalar("gen.stage", static_cast<std::int64_t>(stage));
  cw.put("gen.diameters", diameters);
  std::ostringstream rs;
  rs << rng;
  cw.put_text("gen.rng", rs.str());
  cw.put("gen.box", std::vector<double>{box_m[0], box_m[1], box_m[2]});
  put_progress(cw, progress);
  cw.put_scalar("gen.relax_done", relax_done);
  cw.put_scalar("gen.dt", dt_s);
  cw.put("gen.pd_f64", pd_f64);
  cw.put("gen.pd_cuboids", pd_cuboids);
  cw.put_scalar("gen.bond_gap", bond_gap_m);
  cw.put_scalar("gen.wall_s", wall_s);
}

void GenerationCheckpoint::load(const io::CheckpointReader& r) {
  r.get("gen.diameters", diameters);
  std::istringstream rs(r.text("gen.rng"));
  rs >> rng;
  if (rs.fail()) throw io::CheckpointError(r.name() + ": section 'gen.rng' is malformed");
  const auto b = get_f64(r, "gen.box", 3);
  box_m = {b[0], b[1], b[2]};
  stage = static_cast<Stage>(r.scalar_i64("gen.stage"));
  if (stage != compaction && stage != relax)
    throw io::CheckpointError(fmt::format("{}: unknown stage {}", r.name(),
                                          static_cast<std::int64_t>(stage)));
  progress = get_progress(r);
  wall_s = r.scalar_f64("gen.wall_s");
  if (stage == relax) {
    relax_done = r.scalar_i64("gen.relax_done");
    dt_s = r.scalar_f64("gen.dt");
    // The packing was measured before the bonds and the relaxation; the checkpoint kept it.
    r.get("gen.pd_f64", pd_f64);
    r.get("gen.pd_cuboids", pd_cuboids);
    if (r.has("gen.bond_gap")) bond_gap_m = r.scalar_f64("gen.bond_gap");
    if (pd_f64.empty() || pd_cuboids.size() != 3 * (pd_f64.size() - 1))
      throw io::CheckpointError(r.name() + ": the packing-density sections are malformed");
  }
}

}  // namespace flexdem::specimen
