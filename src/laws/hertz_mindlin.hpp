#pragma once
// Hertz–Mindlin (no slip) contact with Tsuji-type damping and a Coulomb limit.
//   H. Hertz (1882); R.D. Mindlin (1949); Y. Tsuji, T. Tanaka, T. Ishida, Powder Technol. 71
//   (1992) 239–250 for the damping from the restitution. Restated in spec §2 (model.md).
// The total normal force is deliberately NOT clamped at zero (spec §2): with this law a head-on
// collision rebounds with a velocity ratio close to e.
//
// Pure: geometry, parameters and history in, loads out. No I/O, no allocation, no virtual call.
#include <algorithm>
#include <cmath>
#include <limits>
#include <cstddef>

#include "laws/contact_pair.hpp"
#include "laws/pair_stiffness.hpp"

namespace flexdem::laws {

struct HertzMindlin {
  /// sqrt(5/6) * 2, the Tsuji damping prefactor of spec §2.
  static constexpr double kDamp = 1.8257418583505538;  // 2 sqrt(5/6)

  struct Params {
    double E_star;   // effective Young's modulus [Pa]
    double G_star;   // effective shear modulus [Pa]
    double beta;     // ln e / sqrt(ln^2 e + pi^2), <= 0
    double mu;       // Coulomb friction coefficient
  };
  using Geometry = ContactGeometry;  // laws/contact_pair.hpp
  /// Tangential displacement d_t [m], kept in the tangent plane.
  struct History {
    double tx, ty, tz;
  };
  using Load = ContactLoad;

  // ---- what the generic contact stage needs (laws/contact_pair.hpp, step/contact_stage.hpp) ----
  /// From the model's pair table (core/model.hpp, PairParams).
  template <class PP>
  static Params params(const PP& pp) {
    return {pp.E_star_Pa, pp.G_star_Pa, pp.beta, pp.friction};
  }
  /// The tangential displacement lives in the contact list's dtx, dty, dtz (core/contacts.hpp),
  /// which the Verlet rebuild carries over by particle ids.
  template <class C>
  static History history_at(const C& c, std::size_t k) {
    return {c.dtx[k], c.dty[k], c.dtz[k]};
  }
  template <class C>
  static void store_history(C& c, std::size_t k, const History& h) {
    c.dtx[k] = h.tx, c.dty[k] = h.ty, c.dtz[k] = h.tz;
  }

  [[gnu::always_inline]] static inline void eval(const Geometry& g, const Params& p, History& h,
                                                 double dt, Load& out) {
    const double dist2 = g.dx * g.dx + g.dy * g.dy + g.dz * g.dz;
    const double rsum = g.ri + g.rj;
    if (dist2 >= rsum * rsum) {  // no contact: no load, history forgotten
      out = Load{0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
      h = History{0, 0, 0};
      return;
    }
    const double dist = std::sqrt(dist2);
    const double inv = 1.0 / dist;
    const double nx = g.dx * inv, ny = g.dy * inv, nz = g.dz * inv;
    const double dn = rsum - dist;  // overlap d_n > 0
    const double Rs = g.ri * g.rj / rsum;
    const double a = std::sqrt(Rs * dn);  // contact radius
    const double Sn = 2.0 * p.E_star * a, St = 8.0 * p.G_star * a;
    // Arms from the centres to the contact point (the middle of the overlap).
    const double li = g.ri - 0.5 * dn, lj = g.rj - 0.5 * dn;
    // Relative velocity of the contact point, j relative to i.
    const double sx = lj * g.wjx + li * g.wix, sy = lj * g.wjy + li * g.wiy,
                 sz = lj * g.wjz + li * g.wiz;
    const double vx = g.dvx - (sy * nz - sz * ny);
    const double vy = g.dvy - (sz * nx - sx * nz);
    const double vz = g.dvz - (sx * ny - sy * nx);
    const double vn = vx * nx + vy * ny + vz * nz;  // > 0 separating
    const double vtx = vx - vn * nx, vty = vy - vn * ny, vtz = vz - vn * nz;

    // Normal: elastic 4/3 E* sqrt(R*) d^(3/2) = 2/3 S_n d_n, damping 2 sqrt(5/6) beta sqrt(S_n m*) v_n.
    const double fn_el = (2.0 / 3.0) * Sn * dn;
    const double fn_d = kDamp * p.beta * std::sqrt(Sn * g.m_eff) * vn;
    const double fn = fn_el + fn_d;
    double diss = -fn_d * vn * dt;

    // Tangential: bring d_t into the current tangent plane keeping its length, then add v_t dt.
    double tx = h.tx, ty = h.ty, tz = h.tz;
    const double old2 = tx * tx + ty * ty + tz * tz;
    double ftx = 0, fty = 0, ftz = 0;
    if (p.mu > 0.0) {
      if (old2 > 0.0) {
        const double tn = tx * nx + ty * ny + tz * nz;
        tx -= tn * nx, ty -= tn * ny, tz -= tn * nz;
        const double new2 = tx * tx + ty * ty + tz * tz;
        const double s = new2 > 0.0 ? std::sqrt(old2 / new2) : 0.0;
        tx *= s, ty *= s, tz *= s;
      }
      tx += vtx * dt, ty += vty * dt, tz += vtz * dt;
      const double cd = kDamp * p.beta * std::sqrt(St * g.m_eff);
      ftx = -St * tx + cd * vtx, fty = -St * ty + cd * vty, ftz = -St * tz + cd * vtz;
      const double ft2 = ftx * ftx + fty * fty + ftz * ftz;
      const double lim = p.mu * std::fabs(fn);
      if (ft2 > lim * lim) {
        // Slip: put the force on the Coulomb cone, and rescale d_t so the spring force alone
        // sits on the cone (spec §2). The elastic energy the spring loses is dissipated.
        const double s = lim / std::sqrt(ft2);
        ftx *= s, fty *= s, ftz *= s;
        const double t2 = tx * tx + ty * ty + tz * tz;
        const double fs = St * std::sqrt(t2);
        if (fs > lim) {
          const double r = lim / fs;
          tx *= r, ty *= r, tz *= r;
        }
      }
      // Tangential dissipation = work the tangential force takes out of the relative motion,
      // -F_t.v_t dt, less what went into the spring, 1/2 S_t (|d_t|^2 - |d_t,old|^2). It covers
      // damping and slip together (the slip rescale above changes the spring energy).
      const double new2 = tx * tx + ty * ty + tz * tz;
      diss += -(ftx * vtx + fty * vty + ftz * vtz) * dt - 0.5 * St * (new2 - old2);
    } else {
      tx = ty = tz = 0.0;  // frictionless: no tangential force, no history
    }
    out.fx = fn * nx + ftx, out.fy = fn * ny + fty, out.fz = fn * nz + ftz;
    // M_i = a_i x F_i = -li n x F_t, M_j = a_j x F_j = -lj n x F_t (normal part has no arm).
    const double cx = ny * ftz - nz * fty, cy = nz * ftx - nx * ftz, cz = nx * fty - ny * ftx;
    out.mix = -li * cx, out.miy = -li * cy, out.miz = -li * cz;
    out.mjx = -lj * cx, out.mjy = -lj * cy, out.mjz = -lj * cz;
    out.dissipated = diss;
    h = History{tx, ty, tz};
  }

  /// True when the pair is elastic (e = 1, beta = 0) and frictionless: then eval reduces to
  /// eval_elastic_frictionless, which needs neither the velocities nor the effective mass, and
  /// the history stays zero.
  static inline bool is_elastic_frictionless(const Params& p) {
    return p.beta == 0.0 && p.mu == 0.0;
  }
  /// eval for a pair with is_elastic_frictionless(p): the same force to the bit. The damping
  /// force beta(...)v_n is a signed zero that leaves F_n = 2/3 S_n d_n unchanged, and the
  /// tangential force is +0 (`+ ft` turns a -0 component into +0, as eval's `+ ftx` does). The
  /// moments and the dissipated energy are zero (eval's are signed zeros; any sum of them from +0
  /// is +0). The specimen generator's compaction runs this law frictionless with e = 1, where
  /// eval's velocity reads, m* and sqrt(S_n m*) were a third of the contact stage.
  /// Branch-free, so that the stage's loop over pairs vectorises: every lane computes the
  /// contact's numbers and the result is selected; for a touching pair they are eval's
  /// operations in eval's order (max(x, 0) leaves a positive x as it is). Returns true when the
  /// spheres touch, with `dist` = |d|; the force on j in f.
  [[gnu::always_inline]] static inline bool eval_elastic_frictionless(double dx, double dy,
                                                                      double dz, double ri,
                                                                      double rj, const Params& p,
                                                                      double& dist, double& fx,
                                                                      double& fy, double& fz) {
    const double dist2 = dx * dx + dy * dy + dz * dz;
    const double rsum = ri + rj;
    const bool touching = dist2 < rsum * rsum;
    dist = std::sqrt(dist2);
    const double inv = 1.0 / dist;
    const double nx = dx * inv, ny = dy * inv, nz = dz * inv;
    const double dn = rsum - dist;
    const double Rs = ri * rj / rsum;
    const double a = std::sqrt(std::max(Rs * dn, 0.0));
    const double Sn = 2.0 * p.E_star * a;
    const double fn = (2.0 / 3.0) * Sn * dn;
    const double ft = 0.0;
    fx = touching ? fn * nx + ft : 0.0;
    fy = touching ? fn * ny + ft : 0.0;
    fz = touching ? fn * nz + ft : 0.0;
    return touching;
  }

  /// Normal stiffness S_n = 2 E* a of a contact with R* [m] at overlap dn [m], a = sqrt(R* dn)
  /// the contact radius [N/m] (spec §2).
  static inline double normal_stiffness(double E_star, double R_star, double dn) {
    return 2.0 * E_star * std::sqrt(R_star * dn);
  }
  /// Tangential stiffness S_t = 8 G* a [N/m] (spec §2).
  static inline double tangential_stiffness(double G_star, double R_star, double dn) {
    return 8.0 * G_star * std::sqrt(R_star * dn);
  }
  /// Elastic normal force 4/3 E* sqrt(R*) dn^(3/2) [N]: eval's 2/3 S_n dn, to rounding.
  static inline double elastic_normal_force(double E_star, double R_star, double dn) {
    return 4.0 / 3.0 * E_star * std::sqrt(R_star) * dn * std::sqrt(dn);
  }
  /// Tangent stiffness of a contact with unit normal n, radii ri, rj and overlap dn > 0: S_n
  /// along n, S_t across it when there is friction (no slip), no rolling or twisting springs;
  /// the contact point is the middle of the overlap. As a pair point (laws/pair_stiffness.hpp),
  /// and expanded to its 12 x 12 block.
  static inline PairPoint tangent_point(const double (&n)[3], double ri, double rj, double dn,
                                        const Params& p) {
    const double Rs = ri * rj / (ri + rj);
    const PairSprings k{normal_stiffness(p.E_star, Rs, dn),
                        p.mu > 0 ? tangential_stiffness(p.G_star, Rs, dn) : 0.0, 0.0, 0.0};
    return PairPoint{{n[0], n[1], n[2]}, ri - 0.5 * dn, rj - 0.5 * dn, k};
  }
  /// tangent_point of a contact at geometry g from its committed history h0 (what eval starts
  /// from, advanced over dt): while it sticks, the stick spring S_t. While it slides, the
  /// consistent (return-mapping) tangent of F_t = -mu F_n t/|t|, t the trial (elastic)
  /// tangential displacement: d F_t / d t = -(mu F_n / |t|) (I - t t^T/|t|^2). Across the slip
  /// that is mu F_n/|t| < S_t; along it, zero. A pair point has one shear spring for both
  /// directions, so a sliding contact gets mu F_n/|t| in both: exact across the slip, where
  /// leaving it out let a Newton solve overshoot and alternate (a debris grain held by sliding
  /// contacts, docs/static-solver.md "Debris"), and an overstatement along it that vanishes
  /// as the slip grows (the stick spring there made a Newton solve crawl). The trial is eval's
  /// own, with the Coulomb limit lifted.
  static inline PairPoint tangent_point_at(const Geometry& g, const Params& p, const History& h0,
                                           double dt) {
    const double dist = std::sqrt(g.dx * g.dx + g.dy * g.dy + g.dz * g.dz);
    const double n[3] = {g.dx / dist, g.dy / dist, g.dz / dist};
    const double dn = g.ri + g.rj - dist;
    PairPoint pt = tangent_point(n, g.ri, g.rj, dn, p);
    if (p.mu > 0) {
      Params stick = p;
      stick.mu = std::numeric_limits<double>::infinity();
      History t = h0;
      Load l;
      eval(g, stick, t, dt, l);
      const double t_len = std::sqrt(t.tx * t.tx + t.ty * t.ty + t.tz * t.tz);
      const double fn = l.fx * n[0] + l.fy * n[1] + l.fz * n[2];  // F_t is across n
      const double lim = p.mu * std::fabs(fn);
      if (pt.k.shear * t_len > lim) pt.k.shear = lim / t_len;
    }
    return pt;
  }
  static inline void tangent_stiffness(const double (&n)[3], double ri, double rj, double dn,
                                       const Params& p, double (&K)[12][12]) {
    pair_tangent(tangent_point(n, ri, rj, dn, p), K);
  }

  /// Elastic energy of a contact [J]: 8/15 E* sqrt(R*) d^(5/2) normal, 1/2 S_t |d_t|^2 tangential.
  static inline double energy(const Geometry& g, const Params& p, const History& h) {
    const double dist = std::sqrt(g.dx * g.dx + g.dy * g.dy + g.dz * g.dz);
    const double dn = g.ri + g.rj - dist;
    if (dn <= 0) return 0.0;
    const double Rs = g.ri * g.rj / (g.ri + g.rj);
    const double a = std::sqrt(Rs * dn);
    const double t2 = h.tx * h.tx + h.ty * h.ty + h.tz * h.tz;
    return (8.0 / 15.0) * p.E_star * a * dn * dn + 0.5 * 8.0 * p.G_star * a * t2;
  }
};

/// Hertz normal contact of a sphere against an analytic body (spec §2 particle–support contact):
/// equivalent radius R_e, no tangential force (supports are frictionless rollers by default).
struct HertzBody {
  /// Normal stiffness 2 E* sqrt(R_e dn) [N/m].
  static inline double normal_stiffness(double E_star, double Re, double dn) {
    return 2.0 * E_star * std::sqrt(Re * dn);
  }
  /// Elastic energy 8/15 E* sqrt(R_e) dn^(5/2) [J].
  static inline double elastic_energy(double E_star, double Re, double dn) {
    return (8.0 / 15.0) * E_star * std::sqrt(Re) * dn * dn * std::sqrt(dn);
  }
  static inline double normal_force(double E_star, double beta, double Re, double dn,
                                    double m, double vn, double& Sn_out) {
    const double a = std::sqrt(Re * dn);
    const double Sn = 2.0 * E_star * a;
    Sn_out = Sn;
    return (2.0 / 3.0) * Sn * dn + HertzMindlin::kDamp * beta * std::sqrt(Sn * m) * vn;
  }
};

}  // namespace flexdem::laws
