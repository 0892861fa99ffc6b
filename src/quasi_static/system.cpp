#include "quasi_static/system.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "bodies/body_contacts.hpp"
#include "laws/hertz_mindlin.hpp"
#include "laws/pair_stiffness.hpp"
#include "core/parallel.hpp"
#include "neighbor/verlet_list.hpp"
#include "quasi_static/petsc_env.hpp"
#include "step/engine.hpp"

namespace flexdem::quasi_static {

namespace {

/// One bond row copied out of its table, viewed as the law's columns (c[col][k] is the copy for
/// every k): the law's eval_row then reads the committed parameters and history and writes the
/// advanced history into the copy, never into the committed table.
template <std::size_t N>
struct RowCopy {
  struct Column {
    double* v;
    double& operator[](std::size_t) const { return *v; }
  };
  std::array<double, N> value{};
  std::array<Column, N> col;
  RowCopy() {
    for (std::size_t c = 0; c < N; ++c) col[c].v = &value[c];
  }
  RowCopy(const RowCopy&) = delete;
  RowCopy& operator=(const RowCopy&) = delete;
  template <class Table>
  void load(const Table& b, std::size_t k) {
    for (std::size_t c = 0; c < N; ++c) value[c] = b.col[c][k];
  }
};

/// The relative kinematics of bond i -> j at the trial increment q (the law's one step of
/// length 1, with the increments as velocities: system.hpp).
inline laws::BondGeometry trial_bond_geometry(const Particles& pa, const std::vector<double>& q,
                                              std::uint32_t i, std::uint32_t j) {
  const double* qi = &q[6 * std::size_t{i}];
  const double* qj = &q[6 * std::size_t{j}];
  return {(pa.x[j] + qj[0]) - (pa.x[i] + qi[0]), (pa.y[j] + qj[1]) - (pa.y[i] + qi[1]),
          (pa.z[j] + qj[2]) - (pa.z[i] + qi[2]), pa.radius[i], pa.radius[j],
          qj[0] - qi[0], qj[1] - qi[1], qj[2] - qi[2],
          qi[3], qi[4], qi[5], qj[3], qj[4], qj[5]};
}

inline void add_pair_loads(std::vector<double>& load, std::uint32_t i, std::uint32_t j, double fx,
                           double fy, double fz, double mix, double miy, double miz, double mjx,
                           double mjy, double mjz, bool own_i, bool own_j) {
  if (own_i) {
    double* a = &load[6 * std::size_t{i}];
    a[0] -= fx, a[1] -= fy, a[2] -= fz, a[3] += mix, a[4] += miy, a[5] += miz;
  }
  if (own_j) {
    double* a = &load[6 * std::size_t{j}];
    a[0] += fx, a[1] += fy, a[2] += fz, a[3] += mjx, a[4] += mjy, a[5] += mjz;
  }
}

}  // namespace

std::vector<std::uint8_t> held_by_bonds(const State& s) {
  std::vector<std::uint8_t> held(s.particles.size(), 0);
  s.bonds.for_each([&](const auto& b) {
    for (std::size_t k = 0; k < b.size(); ++k)
      if (b.intact[k]) held[b.i[k]] = held[b.j[k]] = 1;
  });
  return held;
}

System::System(const Model& m, const State& committed, const SystemOptions& opt)
    : m_(m), s0_(committed), opt_(opt), n_(committed.particles.size()) {
  if (committed.use_contact_radius)
    throw std::logic_error("quasi_static::System: contact radii are on (a generation's state); "
                           "the static solver works on physical radii");
  // Candidate unbonded pairs, with the committed tangential history carried over by ids.
  contacts_ = committed.contacts;
  verlet_rebuild(committed.particles, intact_bond_partners(committed), opt.contact_margin_m, false,
                 contacts_);
  std::size_t off = 0;
  committed.bonds.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    table_offset_.push_back(off);
    off += b.size();
    contexts_.push_back(std::make_shared<const typename L::Context>(L::context(m_, L::cache(b))));
  });
  contacts_offset_ = off;
  if (!opt.debris.empty() && opt.debris.size() != n_)
    throw std::logic_error("quasi_static::System: the debris flags are not of the particles");
  if (off + contacts_.size() >= kNone)
    throw std::logic_error("quasi_static::System: more than 2^32 - 1 pairs");
}

template <class F>
void System::each_evaluated_pair(const std::vector<std::uint8_t>& owned, F&& f) const {
  auto own = [&](std::uint32_t a) { return owned.empty() || owned[a] != 0; };
  std::size_t t = 0;
  s0_.bonds.for_each([&](const auto& b) {
    const std::size_t off = table_offset_[t++];
    for (std::size_t k = 0; k < b.size(); ++k)
      if (b.intact[k] && (own(b.i[k]) || own(b.j[k])))
        f(static_cast<std::uint32_t>(off + k), b.i[k], b.j[k]);
  });
  for (std::size_t k = 0; k < contacts_.size(); ++k)
    if (own(contacts_.i[k]) || own(contacts_.j[k]))
      f(static_cast<std::uint32_t>(contacts_offset_ + k), contacts_.i[k], contacts_.j[k]);
}

MeanPairStiffness mean_pair_stiffness(const std::vector<PairTangent>& pairs) {
  double kt = 0, kr = 0, np = 0;
  for (const PairTangent& b : pairs) {
    double t, r;
    laws::pair_tangent_traces(b.point, t, r);
    if (t <= 0) continue;
    kt += t / 3, kr += r / 3, np += 1;
  }
  kt = mpi_sum(kt), kr = mpi_sum(kr), np = mpi_sum(np);
  MeanPairStiffness out;
  out.pairs = np;
  if (np > 0) out.translational = kt / np, out.rotational = kr / np;
  return out;
}

const System::Blocks& System::blocks_for(const std::vector<std::uint8_t>& owned) const {
  Blocks& B = blocks_;
  if (B.made && B.owned == owned) return B;
  auto own = [&](std::uint32_t a) { return owned.empty() || owned[a] != 0; };
  // The evaluation's entries: every evaluated pair once, in id order.
  B.slot.assign(contacts_offset_ + contacts_.size(), kNone);
  B.slots = 0;
  each_evaluated_pair(owned, [&](std::uint32_t id, std::uint32_t, std::uint32_t) {
    B.slot[id] = static_cast<std::uint32_t>(B.slots++);
  });
  // The rows are the particles (storage order); a pair belongs to the blocks of its owned ends.
  B.rows = RowBlocks::make(n_, [&](auto&& emit) {
    each_evaluated_pair(owned, [&](std::uint32_t id, std::uint32_t i, std::uint32_t j) {
      emit(id, own(i) ? i : RowBlocks::kNoRow, own(j) ? j : RowBlocks::kNoRow);
    });
  });
  B.owned = owned;
  B.made = true;
  return B;
}

void System::evaluate(const std::vector<double>& q, bool tangent, Evaluation& out,
                      const std::vector<std::uint8_t>& owned) const {
  run(q, tangent, out, owned, nullptr, nullptr);
}

double System::support_approach(const std::vector<double>& q, const std::vector<double>& dq) const {
  const Particles& p = s0_.particles;
  double worst = 0;
  for (std::size_t a = 0; a < n_; ++a) {
    const double* qa = &q[6 * a];
    const double* da = &dq[6 * a];
    const double d2 = da[0] * da[0] + da[1] * da[1] + da[2] * da[2];
    for (std::size_t bi = 0; bi < m_.bodies.size(); ++bi) {
      // Only a particle that the step could bring into contact: within the step's length.
      double dn0 = 0, dn1 = 0, Re;
      Vec3 nr;
      if (!body_geometry(m_.bodies[bi], s0_.bodies[bi], p.x[a] + qa[0], p.y[a] + qa[1],
                         p.z[a] + qa[2], p.radius[a], dn0, nr, Re, std::sqrt(d2)))
        continue;
      if (!body_geometry(m_.bodies[bi], s0_.bodies[bi], p.x[a] + qa[0] + da[0],
                         p.y[a] + qa[1] + da[1], p.z[a] + qa[2] + da[2], p.radius[a], dn1, nr, Re,
                         0.0))
        continue;
      worst = std::max(worst, dn1 - std::max(dn0, 0.0));
    }
  }
  return worst;
}

template <class Mine, class Writes>
std::size_t System::eval_pairs(const std::vector<double>& q, bool tangent, const std::uint32_t* p,
                               const std::uint32_t* pe, const Mine& mine, const Writes& writes,
                               const std::vector<std::uint32_t>* slot, Evaluation& out,
                               BondSet* bonds_out, Contacts* contacts_out) const {
  const Particles& pa = s0_.particles;
  auto X = [&](std::uint32_t a, int c) {
    const double base = c == 0 ? pa.x[a] : c == 1 ? pa.y[a] : pa.z[a];
    return base + q[6 * std::size_t{a} + c];
  };

  // ---- bonds of every law: the law's incremental update for the relative increment ----
  std::size_t t = 0;
  s0_.bonds.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    const std::size_t off = table_offset_[t];
    const typename L::Context& x = *static_cast<const typename L::Context*>(contexts_[t].get());
    ++t;
    const std::size_t end = off + b.size();
    if (p == pe || *p >= end) return;
    RowCopy<L::n_columns> row;
    BondTable<L>* out_table = bonds_out ? &bonds_out->template of<L>() : nullptr;
    L::with_variant(x, [&](auto variant) {
      for (; p < pe && *p < end; ++p) {
        const std::size_t k = *p - off;
        const std::uint32_t i = b.i[k], j = b.j[k];
        const laws::BondGeometry g = trial_bond_geometry(pa, q, i, j);
        row.load(b, k);
        laws::BondLoad ld;
        double mn = 0, ms = 0;
        L::template eval_row<false>(row.col, k, g, x, variant, 1.0, ld, mn, ms);
        add_pair_loads(out.load, i, j, ld.fx, ld.fy, ld.fz, ld.mix, ld.miy, ld.miz, ld.mjx,
                       ld.mjy, ld.mjz, mine(i), mine(j));
        if (out_table)
          for (std::size_t c = 0; c < L::n_columns; ++c)
            if (L::fields[c].kind == laws::FieldKind::history) out_table->col[c][k] = row.value[c];
        if (tangent && writes(i, j)) {
          const double dist = std::sqrt(g.dx * g.dx + g.dy * g.dy + g.dz * g.dz);
          const double nv[3] = {g.dx / dist, g.dy / dist, g.dz / dist};
          double li, lj;
          laws::bond_arms(dist, g.ri, g.rj, li, lj);
          // The tangent springs at the committed history (they depend on the parameters and the
          // trial overlap only). A contact part (the parallel bond's Hertz force where the
          // physical radii overlap) resists only while it touches, like any contact.
          const double ov = g.ri + g.rj - dist;
          out.pairs[(*slot)[*p]] = PairTangent{
              i, j, laws::PairPoint{{nv[0], nv[1], nv[2]}, li, lj, L::tangent_springs_at(b.col, k, ov, x)}};
        }
      }
    });
  });

  // ---- unbonded Hertz–Mindlin contacts, without damping ----
  std::size_t touching = 0;
  const Contacts& c = contacts_;
  for (; p < pe; ++p) {
    const std::size_t k = *p - contacts_offset_;
    const std::uint32_t i = c.i[k], j = c.j[k];
    const double* qi = &q[6 * std::size_t{i}];
    const double* qj = &q[6 * std::size_t{j}];
    laws::HertzMindlin::Params prm = laws::HertzMindlin::params(m_.pp(pa.material[i], pa.material[j]));
    prm.beta = 0.0;
    // Debris has frictionless contacts (SystemOptions::debris).
    if (!opt_.debris.empty() && (opt_.debris[i] || opt_.debris[j])) prm.mu = 0.0;
    const double mi = pa.mass(i), mj = pa.mass(j);
    const laws::ContactGeometry g{X(j, 0) - X(i, 0), X(j, 1) - X(i, 1), X(j, 2) - X(i, 2),
                                  pa.radius[i], pa.radius[j],
                                  qj[0] - qi[0], qj[1] - qi[1], qj[2] - qi[2],
                                  qi[3], qi[4], qi[5], qj[3], qj[4], qj[5], mi * mj / (mi + mj)};
    const laws::HertzMindlin::History h0 = laws::HertzMindlin::history_at(c, k);
    laws::HertzMindlin::History h = h0;
    laws::ContactLoad ld;
    laws::HertzMindlin::eval(g, prm, h, 1.0, ld);
    add_pair_loads(out.load, i, j, ld.fx, ld.fy, ld.fz, ld.mix, ld.miy, ld.miz, ld.mjx, ld.mjy,
                   ld.mjz, mine(i), mine(j));
    if (contacts_out) laws::HertzMindlin::store_history(*contacts_out, k, h);
    if (tangent && writes(i, j)) {
      // Every candidate has its entry (a fixed pattern over the Newton iterations); an open one
      // has zero springs, hence a zero block.
      PairTangent& tp = out.pairs[(*slot)[*p]];
      tp = PairTangent{i, j, laws::PairPoint{}};
      const double dist = std::sqrt(g.dx * g.dx + g.dy * g.dy + g.dz * g.dz);
      const double dn = g.ri + g.rj - dist;
      if (dn > 0) {
        ++touching;
        // (Sliding, the consistent shear stiffness: the law's tangent from its history.)
        tp.point = laws::HertzMindlin::tangent_point_at(g, prm, h0, 1.0);
      }
    }
  }
  return touching;
}

template <class Mine>
void System::eval_supports(const std::vector<double>& q, bool tangent, std::uint32_t r0,
                           std::uint32_t r1, const Mine& mine, Evaluation& out) const {
  const Particles& p = s0_.particles;
  auto X = [&](std::uint32_t a, int c) {
    const double base = c == 0 ? p.x[a] : c == 1 ? p.y[a] : p.z[a];
    return base + q[6 * std::size_t{a} + c];
  };
  // ---- Hertz contacts with the supports, at their prescribed positions ----
  for (std::uint32_t a = r0; a < r1; ++a) {
    if (!mine(a)) continue;
    SelfBlock* self = nullptr;
    for (std::size_t bi = 0; bi < m_.bodies.size(); ++bi) {
      double dn, Re;
      Vec3 nr;
      if (!body_geometry(m_.bodies[bi], s0_.bodies[bi], X(a, 0), X(a, 1), X(a, 2), p.radius[a], dn,
                         nr, Re, 0.0))
        continue;
      const double E_star = m_.bp(bi, p.material[a]).E_star_Pa;
      if (dn > 0) {
        double Sn;
        const double fn = laws::HertzBody::normal_force(E_star, 0.0, Re, dn, p.mass(a), 0.0, Sn);
        double* la = &out.load[6 * std::size_t{a}];
        la[0] += fn * nr.x, la[1] += fn * nr.y, la[2] += fn * nr.z;
        // As the explicit stage records it: the force on the body, its torque about the body's
        // position from the contact point on the particle's surface.
        const Vec3 f = nr * fn;
        const Vec3 at{X(a, 0), X(a, 1), X(a, 2)};
        const Vec3 cp = at - nr * (p.radius[a] - 0.5 * dn);
        out.body_force[bi] -= f;
        out.body_torque[bi] += cross(cp - s0_.bodies[bi].position, -f);
        ++out.support_contacts;
      }
      // The contact's spring always (the factored tangent's support update needs it at every
      // trial point), its block with the tangent.
      const double k = laws::HertzBody::normal_stiffness(E_star, Re, dn);
      out.springs.push_back(
          SupportSpring{a, static_cast<std::uint32_t>(bi), k, {nr.x, nr.y, nr.z}});
      if (tangent) {
        if (!self) {
          self = &out.selves.emplace_back();
          self->i = a;
          std::fill(&self->K[0][0], &self->K[0][0] + 36, 0.0);
        }
        const double nv[3] = {nr.x, nr.y, nr.z};
        for (int r = 0; r < 3; ++r)
          for (int s = 0; s < 3; ++s) self->K[r][s] += k * nv[r] * nv[s];
      }
    }
  }
}

void System::run(const std::vector<double>& q, bool tangent, Evaluation& out,
                 const std::vector<std::uint8_t>& owned_in, BondSet* bonds_out,
                 Contacts* contacts_out) const {
  const std::size_t n = n_;
  if (q.size() != 6 * n) throw std::logic_error("quasi_static::System: q has the wrong size");
  // Every particle owned is the same as no flags (one process): one set of blocks for both.
  const bool all = std::all_of(owned_in.begin(), owned_in.end(), [](std::uint8_t v) { return v != 0; });
  static const std::vector<std::uint8_t> none;
  const std::vector<std::uint8_t>& owned = all ? none : owned_in;
  auto own = [&](std::uint32_t a) { return owned.empty() || owned[a] != 0; };
  out.load.resize(6 * n);
  out.pairs.clear();
  out.selves.clear();
  out.springs.clear();
  out.body_force.assign(m_.bodies.size(), Vec3{});
  out.body_torque.assign(m_.bodies.size(), Vec3{});
  out.active_contacts = out.support_contacts = 0;
  if (bonds_out || contacts_out) {
    // Commit: one pass over every pair in id order (it writes the histories in place, which
    // two blocks evaluating the same pair would race on).
    if (tangent) throw std::logic_error("quasi_static::System: no tangent with the histories");
    std::fill(out.load.begin(), out.load.end(), 0.0);
    std::vector<std::uint32_t> ids;
    ids.reserve(contacts_offset_ + contacts_.size());
    each_evaluated_pair(owned, [&](std::uint32_t id, std::uint32_t, std::uint32_t) { ids.push_back(id); });
    eval_pairs(q, false, ids.data(), ids.data() + ids.size(), own,
               [](std::uint32_t, std::uint32_t) { return false; }, nullptr, out, bonds_out,
               contacts_out);
  } else {
    const Blocks& B = blocks_for(owned);
    if (tangent) out.pairs.resize(B.slots);  // (PairTangent: not zeroed, each block fills its own)
    const std::size_t nb = B.rows.blocks();
    std::vector<std::size_t> touching(nb, 0);
    parallel::for_each_block(nb, [&](std::size_t blk) {
      const std::size_t r0 = B.rows.first_row(blk), r1 = B.rows.end_row(blk, n);
      std::fill(out.load.begin() + static_cast<std::ptrdiff_t>(6 * r0),
                out.load.begin() + static_cast<std::ptrdiff_t>(6 * r1), 0.0);
      auto mine = [&](std::uint32_t a) { return a >= r0 && a < r1 && own(a); };
      // The tangent entry of a pair is written by the block of its first owned end.
      auto writes = [&](std::uint32_t i, std::uint32_t j) { return own(i) ? mine(i) : mine(j); };
      touching[blk] = eval_pairs(q, tangent, B.rows.items.data() + B.rows.start[blk],
                                 B.rows.items.data() + B.rows.start[blk + 1], mine, writes, &B.slot, out,
                                 nullptr, nullptr);
    });
    for (std::size_t v : touching) out.active_contacts += v;
  }
  // The supports after the pairs, as each row summed them in one pass, and in particle order for
  // the bodies' reactions (a few contacts per particle at the faces: one thread).
  eval_supports(q, tangent, 0, static_cast<std::uint32_t>(n), own, out);
}

void System::bond_ratios(const std::vector<double>& q, const std::vector<std::uint8_t>& owned,
                         std::vector<laws::FailureRatio>& out) const {
  if (q.size() != 6 * n_) throw std::logic_error("quasi_static::System: q has the wrong size");
  const laws::FailureRatio none{-std::numeric_limits<double>::infinity(), laws::BondFailure::none};
  out.assign(contacts_offset_, none);
  const Particles& pa = s0_.particles;
  std::size_t t = 0;
  s0_.bonds.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    const std::size_t off = table_offset_[t];
    const typename L::Context& x = *static_cast<const typename L::Context*>(contexts_[t].get());
    ++t;
    const std::size_t nb = b.size();
    // Each bond on its own: blocks of consecutive rows, each writing only its own ratios.
    constexpr std::size_t kRows = 4096;
    parallel::for_each_block((nb + kRows - 1) / kRows, [&](std::size_t blk) {
      RowCopy<L::n_columns> row;
      const std::size_t k1 = std::min(nb, (blk + 1) * kRows);
      L::with_variant(x, [&](auto variant) {
        for (std::size_t k = blk * kRows; k < k1; ++k) {
          const std::uint32_t i = b.i[k], j = b.j[k];
          if (!b.intact[k] || !(owned.empty() || owned[i] != 0)) continue;
          const laws::BondGeometry g = trial_bond_geometry(pa, q, i, j);
          row.load(b, k);
          laws::BondLoad ld;
          double mn = 0, ms = 0;
          L::template eval_row<false>(row.col, k, g, x, variant, 1.0, ld, mn, ms);
          out[off + k] = L::failure_ratio_at(row.col, 0);
        }
      });
    });
  });
}

void System::commit(const std::vector<double>& q, State& s,
                    const std::vector<std::uint8_t>& owned) const {
  if (&s != &s0_) throw std::logic_error("quasi_static::System::commit: not its committed state");
  Evaluation ev;
  // The bonds' histories advance in place: run() reads each bond's committed row into a copy
  // before it writes that row back, and no other bond reads it (a copy of the whole table took
  // about 1 KiB per particle at every increment).
  Contacts contacts = contacts_;
  run(q, false, ev, owned, &s.bonds, &contacts);
  s.contacts = std::move(contacts);
  Particles& p = s.particles;
  for (std::size_t a = 0; a < n_; ++a) {
    const double* qa = &q[6 * a];
    p.x[a] += qa[0], p.y[a] += qa[1], p.z[a] += qa[2];
    p.vx[a] = p.vy[a] = p.vz[a] = 0.0;
    p.wx[a] = p.wy[a] = p.wz[a] = 0.0;
    p.fx[a] = ev.load[6 * a], p.fy[a] = ev.load[6 * a + 1], p.fz[a] = ev.load[6 * a + 2];
    p.tx[a] = ev.load[6 * a + 3], p.ty[a] = ev.load[6 * a + 4], p.tz[a] = ev.load[6 * a + 5];
    // Orientation: turn by the small rotation theta (first order, then normalised; the
    // orientation of a sphere enters no force).
    const double hx = 0.5 * qa[3], hy = 0.5 * qa[4], hz = 0.5 * qa[5];
    const double w = p.qw[a], x = p.qx[a], y = p.qy[a], z = p.qz[a];
    double nw = w - hx * x - hy * y - hz * z, nx = x + hx * w + hy * z - hz * y,
           ny = y - hx * z + hy * w + hz * x, nz = z + hx * y - hy * x + hz * w;
    const double inv = 1.0 / std::sqrt(nw * nw + nx * nx + ny * ny + nz * nz);
    p.qw[a] = nw * inv, p.qx[a] = nx * inv, p.qy[a] = ny * inv, p.qz[a] = nz * inv;
  }
  for (std::size_t b = 0; b < s.bodies.size(); ++b) {
    s.bodies[b].force = ev.body_force[b];
    s.bodies[b].torque = ev.body_torque[b];
    s.bodies[b].velocity = Vec3{};
  }
}

}  // namespace flexdem::quasi_static
