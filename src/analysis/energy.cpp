#include "analysis/energy.hpp"

#include <bit>
#include <cmath>

#include <fmt/format.h>

#include "bodies/body_contacts.hpp"
#include "core/reduce.hpp"
#include "laws/hertz_mindlin.hpp"
#include "laws/bond_pair.hpp"

namespace flexdem {

namespace {
void energies(const Model& m, State& s, const std::vector<std::uint8_t>* owned) {
  const Particles& p = s.particles;
  auto own = [&](std::size_t a) { return !owned || (*owned)[a] != 0; };
  const auto k = deterministic_sum<2>(p.size(), [&](std::size_t a, std::array<double, 2>& acc) {
    if (!own(a)) return;
    acc[0] += 0.5 / p.inv_mass[a] * (p.vx[a] * p.vx[a] + p.vy[a] * p.vy[a] + p.vz[a] * p.vz[a]);
    acc[1] += 0.5 / p.inv_inertia[a] * (p.wx[a] * p.wx[a] + p.wy[a] * p.wy[a] + p.wz[a] * p.wz[a]);
  });
  s.energy.kinetic_translational = k[0];
  s.energy.kinetic_rotational = k[1];
  double bond_elastic = 0;
  s.bonds.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    const typename L::Context x = L::context(m, L::cache(b));
    const auto eb = deterministic_sum<1>(b.size(), [&](std::size_t q, std::array<double, 1>& acc) {
      if (!b.intact[q] || !own(b.i[q])) return;
      acc[0] += L::spring_energy_at(b.col, q);
      const std::uint32_t i = b.i[q], j = b.j[q];
      const double dist = std::sqrt(std::pow(p.x[j] - p.x[i], 2) + std::pow(p.y[j] - p.y[i], 2) +
                                    std::pow(p.z[j] - p.z[i], 2));
      acc[0] += L::contact_energy_at(b.col, q, p.radius[i] + p.radius[j] - dist, x);
    });
    bond_elastic += eb[0];
  });
  s.energy.bond_elastic = bond_elastic;
  const Contacts& c = s.contacts;
  const avec<double>& r = s.use_contact_radius ? p.contact_radius : p.radius;
  const auto ec = deterministic_sum<1>(c.size(), [&](std::size_t q, std::array<double, 1>& acc) {
    const std::uint32_t i = c.i[q], j = c.j[q];
    if (!own(i)) return;
    const PairParams& pp = m.pp(p.material[i], p.material[j]);
    const laws::HertzMindlin::Params prm{pp.E_star_Pa, pp.G_star_Pa, pp.beta, pp.friction};
    const laws::HertzMindlin::Geometry g{p.x[j] - p.x[i], p.y[j] - p.y[i], p.z[j] - p.z[i], r[i],
                                         r[j], 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    acc[0] += laws::HertzMindlin::energy(g, prm, {c.dtx[q], c.dty[q], c.dtz[q]});
  });
  s.energy.contact_elastic = ec[0];
  // Body contacts store elastic energy too (8/15 E* sqrt(R_e) d^(5/2)); it counts as contact.
  const double ebody = body_elastic_energy(m, s, owned);
  s.energy.contact_elastic += ebody;
}
}  // namespace

void update_energy(const Model& m, State& s) { energies(m, s, nullptr); }

void update_energy(const Model& m, State& s, const std::vector<std::uint8_t>& owned) {
  energies(m, s, &owned);
}

namespace {
struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void add(std::uint64_t v) {
    for (int k = 0; k < 8; ++k) {
      h ^= (v >> (8 * k)) & 0xffu;
      h *= 1099511628211ull;
    }
  }
  void add(double d) { add(std::bit_cast<std::uint64_t>(d)); }
};
}  // namespace

std::uint64_t state_hash(const State& s) {
  const Particles& p = s.particles;
  Fnv f;
  f.add(static_cast<std::uint64_t>(s.step));
  for (std::uint32_t a : p.index_by_id_sorted()) {
    f.add(static_cast<std::uint64_t>(p.id[a]));
    for (const avec<double>* v : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz,
                                  &p.qw, &p.qx, &p.qy, &p.qz})
      f.add((*v)[a]);
  }
  s.bonds.for_each([&](const auto& b) {
    using L = typename std::decay_t<decltype(b)>::Law;
    // A table of a law after the first is marked by its name, so that its rows never hash like
    // another law's; the parallel bonds (first) and empty tables add nothing, so the hashes of
    // every run with parallel bonds alone are the ones they were before tables per law.
    if (b.size() > 0 && BondSet::index_of<L>() > 0)
      for (char ch : L::name) f.add(static_cast<std::uint64_t>(static_cast<unsigned char>(ch)));
    for (std::size_t q = 0; q < b.size(); ++q) {
      f.add(static_cast<std::uint64_t>(b.id_i[q]));
      f.add(static_cast<std::uint64_t>(b.id_j[q]));
      // The law's history columns, in their order (parameters are not state).
      for (std::size_t col = 0; col < L::fields.size(); ++col)
        if (L::fields[col].kind == laws::FieldKind::history) f.add(b.col[col][q]);
      // A broken bond is marked; all intact (every run without failure) adds nothing, so those
      // hashes are the ones they were before bonds could break.
      if (!b.intact[q]) f.add(std::uint64_t{0xb20c});
    }
  });
  const Contacts& c = s.contacts;
  for (std::size_t q = 0; q < c.size(); ++q) {
    if (c.dtx[q] == 0 && c.dty[q] == 0 && c.dtz[q] == 0) continue;  // list content is not state
    f.add(static_cast<std::uint64_t>(p.id[c.i[q]]));
    f.add(static_cast<std::uint64_t>(p.id[c.j[q]]));
    f.add(c.dtx[q]), f.add(c.dty[q]), f.add(c.dtz[q]);
  }
  for (const auto& bs : s.bodies) {
    f.add(bs.position.x), f.add(bs.position.y), f.add(bs.position.z);
    f.add(bs.force.x), f.add(bs.force.y), f.add(bs.force.z);
  }
  return f.h;
}

std::string hash_hex(std::uint64_t h) { return fmt::format("{:016x}", h); }

}  // namespace flexdem
