#pragma once
// Visualisation output: VTK XML PolyData (.vtp) snapshots of particles and bonds and a .pvd
// collection tying snapshots into a time series, for ParaView. Arrays are Float64/Int64 in inline
// base64 binary (header_type UInt64, uncompressed), so values are exact and files compact.
// Arrays, units and sign conventions: docs/file-formats.md.
#include <string>
#include <vector>

#include "core/bond_laws.hpp"
#include "core/particles.hpp"

namespace flexdem::io {

/// An extra array written next to the built-in ones, e.g. a per-particle stress tensor.
/// values holds `components` numbers per particle (or per bond), element-major:
/// values[k * components + c]; values.size() must be n * components.
struct Field {
  std::string name;
  int components = 1;
  std::vector<double> values;
};

/// Particles as vertices: points are the centres [m]; point data always has id (Int64),
/// radius [m], velocity [m/s] (3), angular_velocity [rad/s] (3), force [N] (3), then `extra`.
/// Throws std::invalid_argument for a malformed extra field and std::runtime_error (naming the
/// path and strerror) when the file cannot be written. The write is atomic (temp + rename).
void write_particles_vtp(const std::string& path, const Particles& particles,
                         const std::vector<Field>& extra = {});

/// Bonds as lines between particle centres: points are all particle centres (point data: id),
/// one line cell per bond from storage index i to j, every bond written whether intact or not.
/// Cell data: id_i, id_j (Int64), tension [N] (positive stretched), normal_force_N [N]
/// (= -tension: positive in compression, the force-network convention), shear_force [N] (3),
/// twisting_moment [N m], bending_moment [N m] (3), bond_radius [m], intact (UInt8), then
/// `extra` (one tuple per bond, in storage order). Those are the parallel bond's arrays: each
/// law names its own (Field::vtk, laws/). The bonds of every law's table are written, table
/// after table; with bonds of more than one law a `law` array (UInt8, the law's place in
/// core/bond_laws.hpp) is added, and an array of one law is NaN on the bonds of a law that
/// lacks it. Errors and atomicity as for particles.
void write_bonds_vtp(const std::string& path, const Particles& particles, const BondSet& bonds,
                     const std::vector<Field>& extra = {});

/// One snapshot of a time series: simulated time [s] and the file name relative to the .pvd.
struct PvdEntry {
  double time_s;
  std::string file;
};

/// Writes a ParaView collection (.pvd) listing `entries` in the given order. Rewrite it after
/// every snapshot: the write is atomic, so ParaView never reads a half-written list.
void write_pvd(const std::string& path, const std::vector<PvdEntry>& entries);

}  // namespace flexdem::io
