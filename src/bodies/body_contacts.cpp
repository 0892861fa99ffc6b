#include "bodies/body_contacts.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/reduce.hpp"
#include "laws/hertz_mindlin.hpp"

namespace flexdem {

double body_overlap(const BodyShape& sh, const BodyState& bs, double x, double y, double z,
                    double r) {
  double dn = 0, Re = 0;
  Vec3 n;
  return body_geometry(sh, bs, x, y, z, r, dn, n, Re) ? dn : 0.0;
}

BodyStepEnergy body_contacts(const Model& m, State& s) {
  Particles& p = s.particles;
  const std::size_t n = p.size(), nbody = m.bodies.size();
  BodyStepEnergy e;
  for (auto& b : s.bodies) b.force = Vec3{}, b.torque = Vec3{};
  if (nbody == 0) return e;
  // Per block: per body force(3), torque(3), then dissipated and work; summed in block order.
  const std::size_t stride = 6 * nbody + 2;
  const std::size_t nblk = (n + kReduceBlock - 1) / kReduceBlock;
  std::vector<double> part(nblk * stride, 0.0);
  const double dt = m.dt_s;
  const avec<double>& radius = body_contact_radii(m, s);
  parallel::for_each_block(nblk, [&](std::size_t blk) {
    double* acc = &part[blk * stride];
    const std::size_t a1 = std::min(n, (blk + 1) * kReduceBlock);
    // Groups of 64 particles, consecutive in storage and so close in space (the generator numbers
    // them along a Morton curve): the bodies none of a group's spheres can reach are skipped for
    // the whole group. Most particles of a specimen touch no wall; the test per particle and body
    // was a sixth of a generation step.
    constexpr std::size_t kGroup = 64;
    std::uint64_t near = ~std::uint64_t{0};
    for (std::size_t a = blk * kReduceBlock; a < a1; ++a) {
      if ((a - blk * kReduceBlock) % kGroup == 0 && nbody <= 64) {
        const std::size_t g1 = std::min(a1, a + kGroup);
        // The group's box as vector reductions. A minimum or maximum does not depend on the
        // order of its terms (up to the sign of a zero, which no comparison below sees), so the
        // box decides as the serial loop's did; that loop ran as seven dependent chains.
        const double *__restrict px = p.x.data(), *__restrict py = p.y.data(),
                     *__restrict pz = p.z.data(), *__restrict pr = radius.data();
        double lx = px[a], ly = py[a], lz = pz[a], hx = lx, hy = ly, hz = lz, rm = 0;
#pragma omp simd reduction(min : lx, ly, lz) reduction(max : hx, hy, hz, rm)
        for (std::size_t b = a; b < g1; ++b) {
          lx = px[b] < lx ? px[b] : lx, hx = px[b] > hx ? px[b] : hx;
          ly = py[b] < ly ? py[b] : ly, hy = py[b] > hy ? py[b] : hy;
          lz = pz[b] < lz ? pz[b] : lz, hz = pz[b] > hz ? pz[b] : hz;
          rm = pr[b] > rm ? pr[b] : rm;
        }
        const double lo[3] = {lx, ly, lz}, hi[3] = {hx, hy, hz};
        near = 0;
        for (std::size_t k = 0; k < nbody; ++k)
          if (body_may_touch_box(m.bodies[k], s.bodies[k], lo, hi, rm))
            near |= std::uint64_t{1} << k;
      }
      if (near == 0) continue;
      // The particle's force in registers, the bodies' terms added in body order as before: with
      // no store inside the body loop the bodies' fields stay in registers too.
      double fxa = p.fx[a], fya = p.fy[a], fza = p.fz[a];
      const double xa = p.x[a], ya = p.y[a], za = p.z[a], ra = radius[a];
      for (std::size_t k = 0; k < nbody; ++k) {
        if (nbody <= 64 && !(near >> k & 1u)) continue;
        const BodyShape& sh = m.bodies[k];
        const BodyState& bs = s.bodies[k];
        double dn, Re;
        Vec3 nrm;
        if (!body_geometry(sh, bs, xa, ya, za, ra, dn, nrm, Re)) continue;
        const PairParams& pp = m.bp(k, p.material[a]);
        const Vec3 vrel = p.vel(a) - bs.velocity;
        const double vn = dot(vrel, nrm);
        double Sn;
        const double fn = laws::HertzBody::normal_force(pp.E_star_Pa, pp.beta, Re, dn,
                                                        p.mass(a), vn, Sn);
        const Vec3 f = nrm * fn;  // on the particle
        fxa += f.x, fya += f.y, fza += f.z;
        // Contact point on the particle surface towards the body.
        const Vec3 cp = Vec3{xa, ya, za} - nrm * (ra - 0.5 * dn);
        const Vec3 tq = cross(cp - bs.position, -f);
        double* ab = acc + 6 * k;
        ab[0] -= f.x, ab[1] -= f.y, ab[2] -= f.z;
        ab[3] += tq.x, ab[4] += tq.y, ab[5] += tq.z;
        const double fd = fn - (2.0 / 3.0) * Sn * dn;  // damping part
        acc[6 * nbody] += -fd * vn * dt;
        acc[6 * nbody + 1] += dot(f, bs.velocity) * dt;
      }
      p.fx[a] = fxa, p.fy[a] = fya, p.fz[a] = fza;
    }
  });
  std::vector<double> tot(stride, 0.0);
  for (std::size_t blk = 0; blk < nblk; ++blk)
    for (std::size_t q = 0; q < stride; ++q) tot[q] += part[blk * stride + q];
  for (std::size_t k = 0; k < nbody; ++k) {
    s.bodies[k].force = Vec3{tot[6 * k], tot[6 * k + 1], tot[6 * k + 2]};
    s.bodies[k].torque = Vec3{tot[6 * k + 3], tot[6 * k + 4], tot[6 * k + 5]};
    s.bodies[k].work_J += dot(s.bodies[k].force, s.bodies[k].velocity) * -dt;
  }
  e.dissipated = tot[6 * nbody];
  e.work = tot[6 * nbody + 1];
  return e;
}

double body_elastic_energy(const Model& m, const State& s, const std::vector<std::uint8_t>* owned) {
  const Particles& p = s.particles;
  const avec<double>& radius = body_contact_radii(m, s);
  const auto r = deterministic_sum<1>(p.size(), [&](std::size_t a, std::array<double, 1>& acc) {
    if (owned && !(*owned)[a]) return;
    for (std::size_t k = 0; k < m.bodies.size(); ++k) {
      double dn, Re;
      Vec3 nrm;
      if (!body_geometry(m.bodies[k], s.bodies[k], p.x[a], p.y[a], p.z[a], radius[a], dn, nrm,
                         Re))
        continue;
      acc[0] += laws::HertzBody::elastic_energy(m.bp(k, p.material[a]).E_star_Pa, Re, dn);
    }
  });
  return r[0];
}

}  // namespace flexdem
