#pragma once
// Affine (Voigt) upper bound of the elastic stiffness of a bonded specimen (issue "bending test",
// spec §6): every bond deforms with one uniform strain, so
//   C_ijkl = (1/V) sum_b L_b^2 [ K_n n_i n_j n_k n_l + K_t (T_ijkl - n_i n_j n_k n_l) ],
//   T_ijkl = 1/4 (d_ik n_j n_l + d_il n_j n_k + d_jk n_i n_l + d_jl n_i n_k)  (the symmetric part
//   of d_ik n_j n_l), with K_n = kn A (+ the Hertz stiffness S_n = 2 E* sqrt(R* d) of a bonded
// pair whose physical radii overlap by d), K_t = kt A, L_b the centre distance, n the bond
// direction and V the nominal volume. Unbonded physically overlapping pairs add S_n normally.
// E_voigt along x is 1 / S_xxxx with S the inverse of C (Voigt 6x6 form).
#include <array>

#include "core/model.hpp"
#include "core/state.hpp"

namespace flexdem {

struct VoigtBound {
  std::array<std::array<double, 6>, 6> C{};  // Voigt form, order xx yy zz yz xz xy [Pa]
  double E_x_Pa = 0;                          // 1 / S_xxxx
};

VoigtBound voigt_bound(const Model& m, const State& s, double volume_m3);

}  // namespace flexdem
