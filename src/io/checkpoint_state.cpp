#include "io/checkpoint_state.hpp"

#include <algorithm>

#include <cstring>

#include <fmt/format.h>

namespace flexdem::io {

namespace {

using PA = avec<double> Particles::*;
constexpr PA kParticleF64[] = {
    &Particles::x,  &Particles::y,  &Particles::z,  &Particles::vx, &Particles::vy,
    &Particles::vz, &Particles::wx, &Particles::wy, &Particles::wz, &Particles::fx,
    &Particles::fy, &Particles::fz, &Particles::tx, &Particles::ty, &Particles::tz,
    &Particles::radius, &Particles::contact_radius, &Particles::inv_mass,
    &Particles::inv_inertia, &Particles::qw, &Particles::qx, &Particles::qy, &Particles::qz};
constexpr const char* kParticleF64Names[] = {
    "x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "fx", "fy", "fz", "tx", "ty", "tz",
    "radius", "contact_radius", "inv_mass", "inv_inertia", "qw", "qx", "qy", "qz"};


using CA = avec<double> Contacts::*;
constexpr CA kContactF64[] = {&Contacts::dtx, &Contacts::dty, &Contacts::dtz};
constexpr const char* kContactF64Names[] = {"dtx", "dty", "dtz"};
constexpr CA kContactRef[] = {&Contacts::ref_x, &Contacts::ref_y, &Contacts::ref_z};
constexpr const char* kContactRefNames[] = {"ref_x", "ref_y", "ref_z"};

constexpr int kBodyDoubles = 13;  // position, velocity, force, torque, work

void check_size(const CheckpointReader& r, const std::string& name, std::size_t got,
                std::size_t want) {
  if (got != want)
    throw CheckpointError(fmt::format("{}: checkpoint section '{}' holds {} entries, expected {}",
                                      r.name(), name, got, want));
}

template <class L>
std::string bond_prefix() {
  return BondSet::index_of<L>() == 0 ? std::string("bonds.") : "bonds." + std::string(L::name) + ".";
}

template <class L>
void save_bond_table(CheckpointWriter& w, const BondTable<L>& b) {
  const bool first = BondSet::index_of<L>() == 0;
  if (!first && b.size() == 0) return;
  const std::string pre = bond_prefix<L>();
  w.put(pre + "id_i", b.id_i);
  w.put(pre + "id_j", b.id_j);
  // The parallel bonds keep the per-bond law numbers (all 0) of the first checkpoint layout, so
  // a checkpoint keeps its bytes and its state_bits_hash (the golden bending hash).
  if (first) w.put("bonds.law", std::vector<std::uint8_t>(b.size(), 0));
  w.put(pre + "i", b.i);
  w.put(pre + "j", b.j);
  w.put(pre + "intact", b.intact);
  // The law's columns, one section each. A column added after the first format
  // (Field::since_version > 1) that holds only its absent value is left out, so the checkpoint
  // of a run that does not use it has the bytes (and the state_bits_hash) it had before the
  // column existed; load_state fills it back in.
  for (std::size_t c = 0; c < L::n_columns; ++c) {
    const laws::Field& f = L::fields[c];
    if (f.since_version > 1 &&
        std::all_of(b.col[c].begin(), b.col[c].end(), [&](double v) { return v == f.absent_value; }))
      continue;
    w.put(pre + std::string(f.name), b.col[c]);
  }
}

template <class L>
void load_bond_table(const CheckpointReader& r, std::size_t n, BondTable<L>& b) {
  const bool first = BondSet::index_of<L>() == 0;
  const std::string pre = bond_prefix<L>();
  b = BondTable<L>{};
  if (!first && !r.has(pre + "id_i")) return;  // no bonds of this law
  r.get(pre + "id_i", b.id_i);
  const std::size_t nb = b.id_i.size();
  r.get(pre + "id_j", b.id_j);
  check_size(r, pre + "id_j", b.id_j.size(), nb);
  if (first && r.has("bonds.law")) {
    std::vector<std::uint8_t> law;
    r.get("bonds.law", law);
    check_size(r, "bonds.law", law.size(), nb);
    for (std::size_t k = 0; k < nb; ++k)
      if (law[k] != 0)
        throw CheckpointError(fmt::format("{}: bond law {} unknown", r.name(), law[k]));
  }
  r.get(pre + "i", b.i);
  r.get(pre + "j", b.j);
  r.get(pre + "intact", b.intact);
  check_size(r, pre + "i", b.i.size(), nb);
  check_size(r, pre + "j", b.j.size(), nb);
  check_size(r, pre + "intact", b.intact.size(), nb);
  for (std::size_t k = 0; k < nb; ++k)
    if (b.i[k] >= n || b.j[k] >= n)
      throw CheckpointError(fmt::format("{}: {} bond {} refers to particle storage index {} of {}",
                                        r.name(), L::name, k, std::max(b.i[k], b.j[k]), n));
  for (std::size_t c = 0; c < L::n_columns; ++c) {
    const std::string name = pre + std::string(L::fields[c].name);
    if (L::fields[c].since_version > 1 && !r.has(name)) {
      b.col[c].assign(nb, L::fields[c].absent_value);
      continue;
    }
    r.get(name, b.col[c]);
    check_size(r, name, b.col[c].size(), nb);
  }
}

}  // namespace

void save_state(CheckpointWriter& w, const State& s) {
  const Particles& p = s.particles;
  for (std::size_t k = 0; k < std::size(kParticleF64); ++k)
    w.put(std::string("particles.") + kParticleF64Names[k], p.*kParticleF64[k]);
  w.put("particles.id", p.id);
  std::vector<std::int64_t> mat(p.material.begin(), p.material.end());
  w.put("particles.material", mat);
  std::vector<std::uint8_t> motion(p.size());
  for (std::size_t k = 0; k < p.size(); ++k) motion[k] = static_cast<std::uint8_t>(p.motion[k]);
  w.put("particles.motion", motion);

  // One group of sections per law: "bonds.<column>" for the parallel bonds (the first table,
  // as in every checkpoint before tables per law), "bonds.<law>.<column>" for every other law
  // that has bonds.
  s.bonds.for_each([&](const auto& b) { save_bond_table(w, b); });

  const Contacts& c = s.contacts;
  w.put("contacts.i", c.i);
  w.put("contacts.j", c.j);
  for (std::size_t k = 0; k < 3; ++k) {
    w.put(std::string("contacts.") + kContactF64Names[k], c.*kContactF64[k]);
    w.put(std::string("contacts.") + kContactRefNames[k], c.*kContactRef[k]);
  }
  w.put_scalar("contacts.built_with_contact_radius",
               static_cast<std::int64_t>(c.built_with_contact_radius));
  w.put_scalar("contacts.affine_since_build", c.affine_since_build);
  w.put_scalar("contacts.builds", c.builds);

  std::vector<double> bodies;
  for (const BodyState& bs : s.bodies)
    for (double v : {bs.position.x, bs.position.y, bs.position.z, bs.velocity.x, bs.velocity.y,
                     bs.velocity.z, bs.force.x, bs.force.y, bs.force.z, bs.torque.x, bs.torque.y,
                     bs.torque.z, bs.work_J})
      bodies.push_back(v);
  w.put("bodies", bodies);

  const Energy& e = s.energy;
  w.put("energy", std::vector<double>{e.kinetic_translational, e.kinetic_rotational,
                                      e.bond_elastic, e.contact_elastic, e.dissipated,
                                      e.body_work});
  // Written only once a bond has broken, for the same reason as the late bond columns.
  if (e.fracture != 0) w.put_scalar("energy.fracture", e.fracture);
  w.put_scalar("step", s.step);
  w.put_scalar("time_s", s.time_s);
  w.put_scalar("use_contact_radius", static_cast<std::int64_t>(s.use_contact_radius));
}

void load_state(const CheckpointReader& r, State& s) {
  Particles& p = s.particles;
  r.get("particles.id", p.id);
  const std::size_t n = p.id.size();
  for (std::size_t k = 0; k < std::size(kParticleF64); ++k) {
    const std::string name = std::string("particles.") + kParticleF64Names[k];
    r.get(name, p.*kParticleF64[k]);
    check_size(r, name, (p.*kParticleF64[k]).size(), n);
  }
  std::vector<std::int64_t> mat;
  r.get("particles.material", mat);
  check_size(r, "particles.material", mat.size(), n);
  p.material.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (mat[k] < 0 || mat[k] > 65535)
      throw CheckpointError(fmt::format("{}: particle material {} out of range", r.name(), mat[k]));
    p.material[k] = static_cast<std::uint16_t>(mat[k]);
  }
  std::vector<std::uint8_t> motion;
  r.get("particles.motion", motion);
  check_size(r, "particles.motion", motion.size(), n);
  p.motion.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (motion[k] > 1)
      throw CheckpointError(fmt::format("{}: particle motion flag {} unknown", r.name(), motion[k]));
    p.motion[k] = static_cast<Motion>(motion[k]);
  }

  s.bonds.for_each([&](auto& b) { load_bond_table(r, n, b); });

  Contacts& c = s.contacts;
  r.get("contacts.i", c.i);
  r.get("contacts.j", c.j);
  const std::size_t nc = c.i.size();
  check_size(r, "contacts.j", c.j.size(), nc);
  for (std::size_t k = 0; k < nc; ++k)
    if (c.i[k] >= n || c.j[k] >= n)
      throw CheckpointError(fmt::format("{}: contact {} refers to particle storage index {} of {}",
                                        r.name(), k, std::max(c.i[k], c.j[k]), n));
  for (std::size_t k = 0; k < 3; ++k) {
    const std::string h = std::string("contacts.") + kContactF64Names[k];
    r.get(h, c.*kContactF64[k]);
    check_size(r, h, (c.*kContactF64[k]).size(), nc);
    const std::string rf = std::string("contacts.") + kContactRefNames[k];
    r.get(rf, c.*kContactRef[k]);
    const std::size_t nr = (c.*kContactRef[k]).size();
    if (nr != 0) check_size(r, rf, nr, n);
  }
  c.built_with_contact_radius = r.scalar_i64("contacts.built_with_contact_radius") != 0;
  c.affine_since_build = r.scalar_f64("contacts.affine_since_build");
  c.builds = r.scalar_i64("contacts.builds");

  std::vector<double> bodies;
  r.get("bodies", bodies);
  if (bodies.size() % kBodyDoubles != 0)
    throw CheckpointError(fmt::format("{}: checkpoint section 'bodies' is malformed", r.name()));
  s.bodies.resize(bodies.size() / kBodyDoubles);
  for (std::size_t k = 0; k < s.bodies.size(); ++k) {
    const double* v = bodies.data() + k * kBodyDoubles;
    BodyState& bs = s.bodies[k];
    bs.position = {v[0], v[1], v[2]}, bs.velocity = {v[3], v[4], v[5]};
    bs.force = {v[6], v[7], v[8]}, bs.torque = {v[9], v[10], v[11]}, bs.work_J = v[12];
  }
  std::vector<double> e;
  r.get("energy", e);
  check_size(r, "energy", e.size(), 6);
  s.energy = {e[0], e[1], e[2], e[3], e[4], e[5]};
  s.energy.fracture = r.has("energy.fracture") ? r.scalar_f64("energy.fracture") : 0.0;
  s.step = r.scalar_i64("step");
  s.time_s = r.scalar_f64("time_s");
  s.use_contact_radius = r.scalar_i64("use_contact_radius") != 0;
}

std::uint64_t state_bits_hash(const State& s) {
  CheckpointWriter w;
  save_state(w, s);
  // FNV-1a over the archive bytes: every bit of the state, in a fixed order.
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : w.bytes()) h = (h ^ ch) * 1099511628211ull;
  return h;
}

}  // namespace flexdem::io
