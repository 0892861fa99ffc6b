#pragma once
// Potyondy–Cundall parallel bond, linear elastic, incremental form.
//   D.O. Potyondy, P.A. Cundall, "A bonded-particle model for rock", Int. J. Rock Mech. Min. Sci.
//   41 (2004) 1329–1364. Restated in spec §3 (model.md); equation labels below refer to it.
// Between bonded particles the elastic Hertz normal force also acts while the physical radii
// overlap (spec §2 "Bonded pairs"); it is evaluated here so a bonded pair needs no contact entry.
//
// Pure: geometry, parameters and history in, loads out. No I/O, no allocation, no virtual call.
// Written so that a loop over bonds in struct-of-arrays form vectorises (no branches).
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string_view>
#include <type_traits>

#include "laws/bond_pair.hpp"
#include "laws/field.hpp"
#include "laws/pair_stiffness.hpp"

namespace flexdem::laws {

struct ParallelBond {
  /// The law's columns in the bond table (core/bonds.hpp), in file order: the parameters, then
  /// the history (the loads acting on j and the previous normal). Names are those of the state
  /// file and the checkpoint.
  enum Column : std::size_t {
    col_kn, col_kt, col_rb, col_hertz_k,                          // Params
    col_sigma_c, col_tau_c,                                       // Strength
    col_tension, col_fsx, col_fsy, col_fsz, col_mn, col_msx, col_msy, col_msz,
    col_nx, col_ny, col_nz,                                       // History
    n_columns
  };
  static constexpr std::array<Field, n_columns> fields{{
      {"kn", "N/m^3", FieldKind::parameter},
      {"kt", "N/m^3", FieldKind::parameter},
      {"rb", "m", FieldKind::parameter, "bond_radius"},
      {"hertz_k", "N/m^1.5", FieldKind::parameter},
      // Strengths (spec §8); +inf never breaks. State files before version 2 lack them.
      {.name = "sigma_c", .unit = "Pa", .kind = FieldKind::parameter, .since_version = 2,
       .absent_value = std::numeric_limits<double>::infinity(), .infinite_ok = true},
      {.name = "tau_c", .unit = "Pa", .kind = FieldKind::parameter, .since_version = 2,
       .absent_value = std::numeric_limits<double>::infinity(), .infinite_ok = true},
      {"tension", "N", FieldKind::history, "tension"},
      {"fsx", "N", FieldKind::history, "shear_force"},
      {"fsy", "N", FieldKind::history, "shear_force"},
      {"fsz", "N", FieldKind::history, "shear_force"},
      {"mn", "N m", FieldKind::history, "twisting_moment"},
      {"msx", "N m", FieldKind::history, "bending_moment"},
      {"msy", "N m", FieldKind::history, "bending_moment"},
      {"msz", "N m", FieldKind::history, "bending_moment"},
      {"nx", "1", FieldKind::history},
      {"ny", "1", FieldKind::history},
      {"nz", "1", FieldKind::history},
  }};

  /// Per-bond parameters.
  struct Params {
    double kn;       // normal stiffness per unit area [N/m^3]
    double kt;       // tangential stiffness per unit area [N/m^3]
    double rb;       // bond radius [m]
    double hertz_k;  // 4/3 E* sqrt(R*) [N/m^1.5]; 0 disables the bonded-pair Hertz force
  };
  /// Relative kinematics of the two particles; i -> j (laws/bond_pair.hpp).
  using Geometry = BondGeometry;
  /// Loads carried by the bond, acting on j, plus the normal at the previous step.
  struct History {
    double T;                // tension [N]
    double fsx, fsy, fsz;    // shear force [N]
    double mn;               // twisting moment [N m]
    double msx, msy, msz;    // bending moment [N m]
    double nx, ny, nz;       // previous unit normal
  };
  /// Params and History of row k of a table of columns (cols[c][k], c a Column).
  template <class Cols>
  static Params params_at(const Cols& c, std::size_t k) {
    return {c[col_kn][k], c[col_kt][k], c[col_rb][k], c[col_hertz_k][k]};
  }
  template <class Cols>
  static History history_at(const Cols& c, std::size_t k) {
    return {c[col_tension][k], c[col_fsx][k], c[col_fsy][k], c[col_fsz][k], c[col_mn][k],
            c[col_msx][k],     c[col_msy][k], c[col_msz][k], c[col_nx][k],  c[col_ny][k],
            c[col_nz][k]};
  }
  /// Force on j (force on i is its negative) and moments on i and j.
  using Load = BondLoad;

  [[gnu::always_inline]] static inline void eval(const Geometry& g, const Params& p, History& h,
                                                 double dt, Load& out) {
    const double dist = std::sqrt(g.dx * g.dx + g.dy * g.dy + g.dz * g.dz);
    const double inv = 1.0 / dist;
    const double nx = g.dx * inv, ny = g.dy * inv, nz = g.dz * inv;
    // Geometry (§3): gap g, bond point in the middle of the gap, arms a_i = li n, a_j = -lj n.
    const double gap = dist - g.ri - g.rj;
    const double li = g.ri + 0.5 * gap, lj = g.rj + 0.5 * gap;

    // Step 1a: rotate the shear force and bending moment by the rotation taking the old normal o
    // onto n (Rodrigues with the unnormalised axis k = o x n, c = o.n):
    //   R v = c v + k x v + (k.v)/(1+c) k,   exact and length-preserving for unit o, n.
    const double ox = h.nx, oy = h.ny, oz = h.nz;
    const double kx = oy * nz - oz * ny, ky = oz * nx - ox * nz, kz = ox * ny - oy * nx;
    const double c = ox * nx + oy * ny + oz * nz;
    const double inv1c = 1.0 / (1.0 + c);
    auto rot1 = [&](double& vx, double& vy, double& vz) __attribute__((always_inline)) {
      const double kv = (kx * vx + ky * vy + kz * vz) * inv1c;
      const double rx = c * vx + (ky * vz - kz * vy) + kv * kx;
      const double ry = c * vy + (kz * vx - kx * vz) + kv * ky;
      const double rz = c * vz + (kx * vy - ky * vx) + kv * kz;
      vx = rx, vy = ry, vz = rz;
    };
    // Step 1b: spin about n by phi = 1/2 (w_i + w_j).n dt. The Cayley form
    // cos = (1-t^2)/(1+t^2), sin = 2t/(1+t^2), t = phi/2, is an exact rotation (length kept to
    // rounding) by an angle phi + O(phi^3); phi ~ 1e-9 here, so the difference is far below
    // rounding, and it costs no trigonometric call.
    const double phi = 0.5 * ((g.wix + g.wjx) * nx + (g.wiy + g.wjy) * ny + (g.wiz + g.wjz) * nz) * dt;
    const double t = 0.5 * phi, t2 = t * t, den = 1.0 / (1.0 + t2);
    const double cs = (1.0 - t2) * den, sn = 2.0 * t * den, omc = 1.0 - cs;
    auto rot2 = [&](double& vx, double& vy, double& vz) __attribute__((always_inline)) {
      const double nv = (nx * vx + ny * vy + nz * vz) * omc;
      const double rx = cs * vx + sn * (ny * vz - nz * vy) + nv * nx;
      const double ry = cs * vy + sn * (nz * vx - nx * vz) + nv * ny;
      const double rz = cs * vz + sn * (nx * vy - ny * vx) + nv * nz;
      vx = rx, vy = ry, vz = rz;
    };
    double fsx = h.fsx, fsy = h.fsy, fsz = h.fsz, msx = h.msx, msy = h.msy, msz = h.msz;
    rot1(fsx, fsy, fsz);
    rot1(msx, msy, msz);
    rot2(fsx, fsy, fsz);
    rot2(msx, msy, msz);

    // Step 2: relative velocity of the bond point,
    //   v_rel = (v_j + w_j x a_j) - (v_i + w_i x a_i) = dv - (lj w_j + li w_i) x n.
    const double sx = lj * g.wjx + li * g.wix, sy = lj * g.wjy + li * g.wiy,
                 sz = lj * g.wjz + li * g.wiz;
    const double dux = (g.dvx - (sy * nz - sz * ny)) * dt;
    const double duy = (g.dvy - (sz * nx - sx * nz)) * dt;
    const double duz = (g.dvz - (sx * ny - sy * nx)) * dt;
    const double dun = dux * nx + duy * ny + duz * nz;
    const double tx = (g.wjx - g.wix) * dt, ty = (g.wjy - g.wiy) * dt, tz = (g.wjz - g.wiz) * dt;
    const double thn = tx * nx + ty * ny + tz * nz;

    // Step 3: increments with the bond's springs (kn A, kt A, kt J, kn I_b).
    const PairSprings k = springs(p);
    const double knA = k.normal, ktA = k.shear, ktJ = k.twist, knI = k.bend;
    const double T = h.T + knA * dun;
    fsx -= ktA * (dux - dun * nx);
    fsy -= ktA * (duy - dun * ny);
    fsz -= ktA * (duz - dun * nz);
    const double mn = h.mn - ktJ * thn;
    msx -= knI * (tx - thn * nx);
    msy -= knI * (ty - thn * ny);
    msz -= knI * (tz - thn * nz);

    // Bonded-pair Hertz (spec §2): 4/3 E* sqrt(R*) d^(3/2) while the physical radii overlap.
    const double ov = (gap < 0.0 ? -gap : 0.0);
    const double fh = p.hertz_k * ov * std::sqrt(ov);

    // Step 4: loads. F_j = -T n + Fs (+ Hertz along +n); M_j = Mn n + Ms + a_j x F_j;
    // M_i = -(Mn n + Ms) + a_i x F_i, with a_i x F_i = -li n x F_j and a_j x F_j = -lj n x F_j.
    const double fn = fh - T;
    out.fx = fn * nx + fsx;
    out.fy = fn * ny + fsy;
    out.fz = fn * nz + fsz;
    const double cx = ny * fsz - nz * fsy, cy = nz * fsx - nx * fsz, cz = nx * fsy - ny * fsx;
    const double bx = mn * nx + msx, by = mn * ny + msy, bz = mn * nz + msz;
    out.mjx = bx - lj * cx, out.mjy = by - lj * cy, out.mjz = bz - lj * cz;
    out.mix = -bx - li * cx, out.miy = -by - li * cy, out.miz = -bz - li * cz;

    h.T = T, h.fsx = fsx, h.fsy = fsy, h.fsz = fsz;
    h.mn = mn, h.msx = msx, h.msy = msy, h.msz = msz;
    h.nx = nx, h.ny = ny, h.nz = nz;
  }

  // ---- what the generic bond stage needs (laws/bond_pair.hpp, step/bond_stage.hpp) ----
  static constexpr std::string_view name = "parallel";
  /// Turns a row around when its ends are swapped: the normal i -> j flips. (Rows are added
  /// with zero loads; a loaded row would need its loads turned too.)
  template <class Row>
  static void swap_ends(Row& r) {
    r[col_nx] = -r[col_nx], r[col_ny] = -r[col_ny], r[col_nz] = -r[col_nz];
  }
  /// Derived from the table when its bonds change: kn, kt and rb when every bond has the same
  /// (the usual case: a specimen bonded with one set), so the loop reads three arrays fewer per
  /// bond, a few per cent of its time (bench/README.md).
  struct Cached {
    bool uniform = false;
    double kn = 0, kt = 0, rb = 0;  // [N/m^3], [N/m^3], [m]
  };
  template <class Table>
  static Cached cache(const Table& b) {
    Cached u;
    if (b.size() == 0) return u;
    const auto &kn = b.col[col_kn], &kt = b.col[col_kt], &rb = b.col[col_rb];
    u.kn = kn[0], u.kt = kt[0], u.rb = rb[0];
    for (std::size_t k = 1; k < b.size(); ++k)
      if (kn[k] != u.kn || kt[k] != u.kt || rb[k] != u.rb) return Cached{};
    u.uniform = true;
    return u;
  }
  /// Per evaluation: the cached values and the model's switch of the bonded-pair Hertz force.
  struct Context {
    Cached u;
    double hertz_on;  // 1 or 0
  };
  template <class M>
  static Context context(const M& model, const Cached& c) {
    return {c, model.bond_hertz ? 1.0 : 0.0};
  }
  /// Calls f with std::true_type when the parameters are uniform, else std::false_type: the
  /// loop is compiled once for each, so the choice costs nothing per bond.
  template <class F>
  static void with_variant(const Context& x, F&& f) {
    if (x.u.uniform) f(std::true_type{});
    else f(std::false_type{});
  }
  /// One bond of the vectorised loop: parameters and history from the columns, eval, history
  /// back; with Fail the failure margins (failure_margins). Same arithmetic as eval itself, so
  /// the loop's results are those of the law, bit for bit.
  template <bool Fail, class Variant, class Cols>
  [[gnu::always_inline]] static inline void eval_row(Cols& c, std::size_t k, const Geometry& g,
                                                     const Context& x, Variant, double dt,
                                                     Load& out, double& margin_normal,
                                                     double& margin_shear) {
    constexpr bool U = Variant::value;
    const Params prm{U ? x.u.kn : c[col_kn][k], U ? x.u.kt : c[col_kt][k],
                     U ? x.u.rb : c[col_rb][k], c[col_hertz_k][k] * x.hertz_on};
    History h{c[col_tension][k], c[col_fsx][k], c[col_fsy][k], c[col_fsz][k], c[col_mn][k],
              c[col_msx][k],     c[col_msy][k], c[col_msz][k], c[col_nx][k],  c[col_ny][k],
              c[col_nz][k]};
    eval(g, prm, h, dt, out);
    c[col_tension][k] = h.T, c[col_fsx][k] = h.fsx, c[col_fsy][k] = h.fsy, c[col_fsz][k] = h.fsz;
    c[col_mn][k] = h.mn, c[col_msx][k] = h.msx, c[col_msy][k] = h.msy, c[col_msz][k] = h.msz;
    c[col_nx][k] = h.nx, c[col_ny][k] = h.ny, c[col_nz][k] = h.nz;
    if constexpr (Fail) {
      const Margins mg = failure_margins(rim_stress(prm, h), {c[col_sigma_c][k], c[col_tau_c][k]});
      margin_normal = mg.normal, margin_shear = mg.shear;
    }
  }
  static constexpr bool can_fail = true;
  /// Some intact bond has a finite strength.
  template <class Table>
  static bool failure_possible(const Table& b) {
    for (std::size_t k = 0; k < b.size(); ++k)
      if (b.intact[k] && (std::isfinite(b.col[col_sigma_c][k]) || std::isfinite(b.col[col_tau_c][k])))
        return true;
    return false;
  }

  /// Cross-section of the bond (spec §3): area A = pi rb^2 [m^2], I_b = A rb^2/4 and
  /// J = 2 I_b [m^4].
  struct Section {
    double A, Ib, J;
  };
  [[gnu::always_inline]] static inline Section section(double rb) {
    const double r2 = rb * rb;
    const double A = std::numbers::pi * r2, Ib = 0.25 * A * r2;
    return {A, Ib, 2.0 * Ib};
  }
  /// The bond's springs: normal kn A and shear kt A [N/m], twisting kt J and bending kn I_b
  /// [N m/rad] (spec §3, step 3).
  [[gnu::always_inline]] static inline PairSprings springs(const Params& p) {
    const Section s = section(p.rb);
    return {p.kn * s.A, p.kt * s.A, p.kt * s.J, p.kn * s.Ib};
  }
  /// Arms from the centres to the bond point in the middle of the gap [m] (spec §3 geometry).
  static inline void arms(double dist, double ri, double rj, double& li, double& lj) {
    bond_arms(dist, ri, rj, li, lj);
  }

  /// Params::hertz_k of a pair: 4/3 E* sqrt(R*) [N/m^1.5] from the pair's effective modulus and
  /// the physical radii's R* = r_i r_j/(r_i + r_j) (spec §2).
  static inline double hertz_coefficient(double E_star, double R_star) {
    return 4.0 / 3.0 * E_star * std::sqrt(R_star);
  }
  /// Bonded-pair Hertz force [N] (compressive) at physical overlap ov [m]: hertz_k ov^(3/2).
  static inline double hertz_force(const Params& p, double ov) {
    return ov > 0 ? p.hertz_k * ov * std::sqrt(ov) : 0.0;
  }
  /// Its stiffness d(force)/d(ov) = 3/2 hertz_k ov^(1/2) [N/m].
  static inline double hertz_stiffness(const Params& p, double ov) {
    return ov > 0 ? 1.5 * p.hertz_k * std::sqrt(ov) : 0.0;
  }
  /// Its elastic energy 2/5 hertz_k ov^(5/2) [J].
  static inline double hertz_energy(const Params& p, double ov) {
    return ov > 0 ? 0.4 * p.hertz_k * ov * ov * std::sqrt(ov) : 0.0;
  }
  /// Normal force of the pair [N], positive in compression, at physical overlap ov [m] (< 0 for
  /// a gap): the Hertz force minus the tension.
  static inline double compressive_force(const Params& p, const History& h, double ov) {
    return -h.T + hertz_force(p, ov);
  }

  /// Elastic energy stored in the bond springs [J]: T^2/(2 kn A) + |Fs|^2/(2 kt A)
  /// + Mn^2/(2 kt J) + |Ms|^2/(2 kn I_b). The bonded-pair Hertz energy is hertz_energy().
  static inline double energy(const Params& p, const History& h) {
    const Section s = section(p.rb);
    const double A = s.A, Ib = s.Ib, J = s.J;
    const double fs2 = h.fsx * h.fsx + h.fsy * h.fsy + h.fsz * h.fsz;
    const double ms2 = h.msx * h.msx + h.msy * h.msy + h.msz * h.msz;
    return 0.5 * (h.T * h.T / (p.kn * A) + fs2 / (p.kt * A) + h.mn * h.mn / (p.kt * J) +
                  ms2 / (p.kn * Ib));
  }

  /// Largest normal and shear stress at the rim of the bond [Pa], tension-positive (spec §8):
  ///   sigma_max = T/A + |Ms| rb / I_b,   tau_max = |Fs|/A + |Mn| rb / J.
  struct RimStress {
    double sigma_max, tau_max;
  };
  [[gnu::always_inline]] static inline RimStress rim_stress(const Params& p, const History& h) {
    const Section s = section(p.rb);
    const double fs = std::sqrt(h.fsx * h.fsx + h.fsy * h.fsy + h.fsz * h.fsz);
    const double ms = std::sqrt(h.msx * h.msx + h.msy * h.msy + h.msz * h.msz);
    return {h.T / s.A + ms * p.rb / s.Ib, fs / s.A + std::fabs(h.mn) * p.rb / s.J};
  }
  /// Normal and shear strength of a bond [Pa].
  struct Strength {
    double sigma_c, tau_c;
  };
  template <class Cols>
  static Strength strength_of(const Cols& c, std::size_t k) {
    return {c[col_sigma_c][k], c[col_tau_c][k]};
  }
  /// How a bond fails (laws/bond_pair.hpp).
  using Failure = BondFailure;
  /// The failure check (spec §8): the bond breaks when sigma_max >= sigma_c or tau_max >= tau_c;
  /// when both hold, the mode is tension. A bond in compression (T < 0) fails only through its
  /// bending or shear terms, since compressive failure is not modelled.
  static inline Failure failure(const RimStress& r, const Strength& c) {
    const Margins g = failure_margins(r, c);
    return failure_mode(g.normal, g.shear);
  }
  /// The two tests of failure() as margins sigma_max - sigma_c and tau_max - tau_c [Pa]: a test
  /// holds where its margin is >= 0, exactly when sigma_max >= sigma_c (tau_max >= tau_c), since
  /// the difference of two finite doubles is 0 only when they are equal, and an infinite
  /// strength gives -inf. Used inside the vectorised bond loop, hence no branch, and arguments
  /// and result by value: with reference arguments GCC 12 stopped vectorising that loop
  /// (-fopt-info-vec), which made the step three times slower.
  struct Margins {
    double normal, shear;  // [Pa]
  };
  [[gnu::always_inline]] static inline Margins failure_margins(RimStress r, Strength c) {
    return {r.sigma_max - c.sigma_c, r.tau_max - c.tau_c};
  }
  /// The mode from the two margins: tension when the normal test holds, else shear, else none.
  static inline Failure failure_mode(double normal, double shear) {
    return normal >= 0 ? Failure::tension : shear >= 0 ? Failure::shear : Failure::none;
  }

  /// Tangent stiffness [12][12] of the bond at unit normal n, arms li, lj and physical overlap
  /// ov (<= 0 when apart): its four springs plus the bonded-pair Hertz stiffness along n
  /// (laws/pair_stiffness.hpp for the layout and the derivation).
  static inline void tangent_stiffness(const double (&n)[3], double li, double lj,
                                       const Params& p, double ov, double (&K)[12][12]) {
    PairSprings k = springs(p);
    k.normal += hertz_stiffness(p, ov);
    pair_tangent(n, li, lj, k, K);
  }

  // ---- per row, for the consumers of bonds (laws/bond_pair.hpp) ----
  template <class Cols>
  static PairSprings springs_at(const Cols& c, std::size_t k) {
    return springs(params_at(c, k));
  }
  /// The four springs plus the bonded-pair Hertz stiffness along n where the physical radii
  /// overlap by ov (when the model has it on).
  template <class Cols>
  static PairSprings tangent_springs_at(const Cols& c, std::size_t k, double ov, const Context& x) {
    Params p = params_at(c, k);
    p.hertz_k *= x.hertz_on;
    PairSprings s = springs(p);
    s.normal += hertz_stiffness(p, ov);
    return s;
  }
  template <class Cols>
  static double spring_energy_at(const Cols& c, std::size_t k) {
    return energy(params_at(c, k), history_at(c, k));
  }
  template <class Cols>
  static double contact_energy_at(const Cols& c, std::size_t k, double ov, const Context& x) {
    Params p = params_at(c, k);
    p.hertz_k *= x.hertz_on;
    return hertz_energy(p, ov);
  }
  template <class Cols>
  static double compressive_force_at(const Cols& c, std::size_t k, double ov, const Context& x) {
    Params p = params_at(c, k);
    p.hertz_k *= x.hertz_on;
    return compressive_force(p, history_at(c, k), ov);
  }
  template <class Cols>
  static FailureMeasures failure_measures_at(const Cols& c, std::size_t k) {
    const RimStress r = rim_stress(params_at(c, k), history_at(c, k));
    return {r.sigma_max, r.tau_max};
  }
  /// The failure ratio (spec §8 as a ratio): r = max(sigma_max/sigma_c, tau_max/tau_c); the
  /// mode is tension when the normal ratio is the larger (failure() calls a bond past both
  /// strengths broken in tension). An infinite strength gives a ratio of 0.
  static inline FailureRatio failure_ratio(const RimStress& r, const Strength& c) {
    const double rn = r.sigma_max / c.sigma_c, rs = r.tau_max / c.tau_c;
    return rn >= rs ? FailureRatio{rn, Failure::tension} : FailureRatio{rs, Failure::shear};
  }
  template <class Cols>
  static FailureRatio failure_ratio_at(const Cols& c, std::size_t k) {
    return failure_ratio(rim_stress(params_at(c, k), history_at(c, k)), strength_of(c, k));
  }
};

}  // namespace flexdem::laws
