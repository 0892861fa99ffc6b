#pragma once
// Compression of a random placement into the target cuboid (spec §4.3), frictionless.
//
// What we do (documented in docs/generator.md):
//  A. Affine compression with shells. The box (six frictionless planes acting on the physical
//     radii) and all particle centres are shrunk together by a small strain per stage; after each
//     stage FIRE relaxes the packing. Particle contacts use the contact radii (r + shell) with a
//     generation-only Hertz modulus, soft enough that the shells can be compressed deeply; the
//     physical cores (and the walls) repel with a stiffer generation-only modulus, so that the
//     shells cannot be squeezed through to deep core overlaps.
//  B. Core relaxation. At the target box the shells are switched off and the particles are given
//     the real material; FIRE then relaxes the Hertz contacts of the physical cores (walls fixed)
//     until the largest physical overlap is below the bound. Below jamming this removes every
//     overlap while moving particles by a fraction of their gap.
// The affine shrink replaces wall-driven compression because the box is 18 mm long at the start:
// pushing particles millimetres through wall contact alone would take far more steps.
#include <array>
#include <cstdint>
#include <functional>
#include <string>

#include "core/model.hpp"
#include "core/state.hpp"
#include "specimen/fire.hpp"

namespace flexdem::specimen {

/// How stage A is done (generation.procedure; docs/generator.md, "Procedures").
enum class Procedure {
  soft_shells,  // soft shells, stiff core repulsion, FIRE relaxation after each affine stage
  dynamic,      // the study's own, taken literally: real Hertz law with damping on the contact
                // radii, no core repulsion, explicit time steps after each affine stage
};

struct CompactionParams {
  Procedure procedure = Procedure::soft_shells;
  // Walls act on the contact radii (r + shell) instead of the physical radii during stage A; the
  // physical spheres then fill a box 2 shells smaller in each direction (spec §4.3 argues against
  // it; generation.walls).
  bool walls_on_contact_radius = false;
  std::array<double, 3> target_box_m{4.27e-3, 235e-6, 256e-6};
  double shell_modulus_Pa = 1e7;      // Young's modulus of the shells during stage A
  double core_modulus_Pa = 1e9;       // Young's modulus of the core repulsion (and walls), stage A
  double stage_strain = 0.004;        // linear shrink per stage
  int stage_iterations = 60;          // FIRE iterations per stage (at most)
  double stage_force_tol_N = 1e-7;    // a stage ends early when max |F| is below this
  int final_shell_iterations = 4000;  // FIRE iterations at the target box with shells
  // Procedure::dynamic: time steps after each stage, at most this many steps at the target box
  // (the settling ends earlier when max |F| is below stage_force_tol_N), the coefficient of
  // restitution of the particle and wall contacts, and an extra mass-proportional damping rate.
  int dynamic_stage_steps = 200;
  std::int64_t dynamic_final_steps = 20000;
  double dynamic_restitution = 0.9;
  double dynamic_damping_per_s = 0;
  double overlap_bound = 1e-4;        // stage B goal: max physical overlap / smaller radius
  std::int64_t core_max_iterations = 200000;
  bool verbose = true;
};

struct CompactionReport {
  std::array<double, 3> box_m{};
  double max_overlap_rel = 0;      // largest physical overlap / smaller radius at the end
  // At the end of stage A, before any core relaxation: the largest physical overlap of a pair
  // and the deepest wall penetration of a physical sphere, both relative to the (smaller) radius.
  double stage_a_overlap_rel = 0, stage_a_wall_overlap_rel = 0;
  // Pairs whose contact radii overlap at the end of stage A: the bonds the study's procedure
  // would create there, before any core relaxation moved the particles (Procedure::dynamic).
  std::int64_t stage_a_contact_pairs = 0;
  double max_contact_force_N = 0;  // largest physical particle–particle Hertz force at the end
  std::int64_t touching_pairs = 0; // pairs whose physical radii overlap
  std::int64_t stages = 0, shell_iterations = 0, core_iterations = 0;
  bool reached = false;            // overlap bound met
};

/// Where a compaction stands: enough, with the State, to continue it exactly (a checkpoint holds
/// it; specimen/generation_checkpoint.hpp).
struct CompactionProgress {
  // soft_cores (Procedure::dynamic only) runs between final_shells and cores; its number is 5 so
  // that checkpoints written before it existed keep their phase numbers.
  enum Phase : std::int64_t {
    start = 0, compress = 1, final_shells = 2, cores = 3, done = 4, soft_cores = 5
  };
  std::int64_t phase = start;
  std::int64_t stages_done = 0;       // stage A: compression stages finished
  std::int64_t iterations_done = 0;   // final_shells / cores: FIRE iterations (time steps of
                                      // Procedure::dynamic at the target box) of this phase
  std::array<double, 3> box_m{};      // current box
  FireState fire;                     // the FIRE minimiser of the current phase
  CompactionReport rep;               // counters so far; the measures once done
};

/// Called at each safe point (after a compression stage, every 200 FIRE iterations of the other
/// phases) with the progress so far; the State is then complete. It may write a checkpoint, and
/// it may throw to stop the compaction there.
using SafePoint = std::function<void(const CompactionProgress&)>;

/// Runs stages A and B on `s`, whose particles were placed in the box `initial_box_m` centred at
/// the origin. `m` must hold the real material (index 0); the walls are created here and removed
/// at the end (s.bodies and m.bodies are left empty). Frictionless throughout.
///
/// With `prog.phase == start` it starts afresh. Otherwise `s` and `prog` must be what a safe
/// point saw (restored from a checkpoint), and `m` the real material as at the start: the model
/// of that phase is rebuilt and the run continues bit for bit as if it had not stopped.
CompactionReport compact(Model& m, State& s, const std::array<double, 3>& initial_box_m,
                         const CompactionParams& prm, CompactionProgress& prog,
                         const SafePoint& safe_point = {});

/// Deepest penetration of a physical sphere into the faces of `box` (centred at the origin),
/// relative to its radius; 0 when every sphere is inside.
double wall_overlap_rel(const Particles& p, const std::array<double, 3>& box);

/// Number of pairs whose contact radii overlap (brute force over a cell list).
std::int64_t contact_radius_pairs(const Particles& p);

/// Largest physical overlap (relative to the smaller radius), largest physical Hertz force and the
/// number of physically overlapping pairs of the current state (brute force over a cell list).
void physical_overlaps(const Model& m, const State& s, double& max_rel, double& max_force_N,
                       std::int64_t& touching);

}  // namespace flexdem::specimen
