// Categorical (C51) value distributions for FQE-DD (§4.2.2, Eq. 4.6-4.8; Bellemare, Dabney,
// Munos 2017, arXiv:1707.06887, Alg. 1): a fixed support of K equally spaced atoms
// z_j = v_min + j dz on [v_min, v_max], a softmax pmf over the atoms, and the projection of the
// distributional Bellman target r + disc z onto the support (thesis_code_differences.md §8).
#pragma once

#include <Eigen/Core>

#include <string>

namespace f1ope::ope::fqe {

/// Support of the categorical distribution. Defaults: 101 atoms on [0, 100] (dz = 1, §8).
struct Support {
  float v_min = 0.0f;
  float v_max = 100.0f;
  int num_atoms = 101;

  float delta() const { return (v_max - v_min) / static_cast<float>(num_atoms - 1); }
  float atom(int j) const { return v_min + static_cast<float>(j) * delta(); }
  /// The atoms z_0..z_{K-1} as a column vector.
  Eigen::VectorXf atoms() const;
  /// Ceres-style validation (num_atoms >= 2, finite v_min < v_max); message names the field.
  [[nodiscard]] bool validate(std::string* error) const;
};

/// C51 projection of the Bellman target distribution onto `support` (thesis_code_differences.md §8):
/// for every column n and atom j,
///   Tz = clamp(r_n + disc_n z_j, v_min, v_max),  b = (Tz - v_min) / dz,  l = floor b, u = ceil b,
///   out(l, n) += p(j, n) (u + [l == u] - b),  out(u, n) += p(j, n) (b - l)
/// (the [l == u] term keeps the whole mass when Tz lands exactly on an atom). Mass is conserved:
/// every column of `out` sums to the column sum of `probs`. No clamping of the result.
///  - probs:    K x n, pmf of the target network at (s', a') (columns sum to 1)
///  - rewards:  n, r_n
///  - discount: n, disc_n = gamma (1 - d_n) (0 on terminal transitions: the target is the point
///              mass at r_n, projected)
///  - out:      K x n (overwritten; must not alias probs)
/// Throws ShapeError (ope.E1608) on inconsistent sizes, ConfigError (ope.E1609) on an invalid support.
void c51_project(const Eigen::Ref<const Eigen::MatrixXf>& probs, const Eigen::Ref<const Eigen::VectorXf>& rewards,
                 const Eigen::Ref<const Eigen::VectorXf>& discount, const Support& support,
                 Eigen::Ref<Eigen::MatrixXf> out);

/// Column-wise softmax of `logits` (K x n) into `out` (same shape; may alias), max-subtracted.
void softmax_columns(const Eigen::Ref<const Eigen::MatrixXf>& logits, Eigen::Ref<Eigen::MatrixXf> out);

}  // namespace f1ope::ope::fqe
