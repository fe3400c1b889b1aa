#include "f1ope/ope/fqe/c51.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "f1ope/core/error.hpp"

namespace f1ope::ope::fqe {

Eigen::VectorXf Support::atoms() const {
  Eigen::VectorXf z(num_atoms);
  for (int j = 0; j < num_atoms; ++j) z(j) = atom(j);
  return z;
}

bool Support::validate(std::string* error) const {
  std::ostringstream os;
  if (num_atoms < 2) {
    os << "Support::num_atoms = " << num_atoms << ": must be >= 2";
  } else if (!std::isfinite(v_min) || !std::isfinite(v_max) || !(v_min < v_max)) {
    os << "Support::[v_min, v_max] = [" << v_min << ", " << v_max << "]: must be finite with v_min < v_max";
  } else {
    return true;
  }
  if (error) *error = os.str();
  return false;
}

void c51_project(const Eigen::Ref<const Eigen::MatrixXf>& probs, const Eigen::Ref<const Eigen::VectorXf>& rewards,
                 const Eigen::Ref<const Eigen::VectorXf>& discount, const Support& support,
                 Eigen::Ref<Eigen::MatrixXf> out) {
  std::string err;
  if (!support.validate(&err)) F1OPE_THROW(ConfigError, "ope.E1609", "c51_project: ", err);
  const int K = support.num_atoms;
  const Eigen::Index n = probs.cols();
  if (probs.rows() != K || rewards.size() != n || discount.size() != n || out.rows() != K || out.cols() != n)
    F1OPE_THROW(ShapeError, "ope.E1608", "c51_project: probs ", probs.rows(), "x", probs.cols(), ", rewards ",
                rewards.size(), ", discount ", discount.size(), ", out ", out.rows(), "x", out.cols(),
                "; expected probs/out ", K, " x n and rewards/discount n");
  const float vmin = support.v_min, vmax = support.v_max, dz = support.delta();
  const float kmax = static_cast<float>(K - 1);
  const Eigen::VectorXf z = support.atoms();
  // Per column: a vectorisable pass for b, l, u and the two weights, then the scatter-add.
  Eigen::ArrayXf b(K), lf(K), uf(K), wl(K), wu(K);
  out.setZero();
  for (Eigen::Index c = 0; c < n; ++c) {
    const float r = rewards(c), g = discount(c);
    // Eq. 4.7: T z_j = clamp(r + gamma m z_j), b = (T z_j - v_min) / dz.
    b = (((r + g * z.array()).max(vmin).min(vmax) - vmin) / dz).max(0.0f).min(kmax);
    lf = b.floor();
    uf = b.ceil();
    const auto p = probs.col(c).array();
    wl = p * (uf + (lf == uf).cast<float>() - b);  // [l == u]: the whole mass stays on the atom
    wu = p * (b - lf);
    for (int j = 0; j < K; ++j) {
      out(static_cast<Eigen::Index>(lf(j)), c) += wl(j);
      out(static_cast<Eigen::Index>(uf(j)), c) += wu(j);
    }
  }
}

void softmax_columns(const Eigen::Ref<const Eigen::MatrixXf>& logits, Eigen::Ref<Eigen::MatrixXf> out) {
  if (out.rows() != logits.rows() || out.cols() != logits.cols())
    F1OPE_THROW(ShapeError, "ope.E1608", "softmax_columns: logits ", logits.rows(), "x", logits.cols(), ", out ",
                out.rows(), "x", out.cols());
  for (Eigen::Index c = 0; c < logits.cols(); ++c) {
    const float m = logits.col(c).maxCoeff();
    out.col(c) = (logits.col(c).array() - m).exp().matrix();
    out.col(c) /= out.col(c).sum();
  }
}

}  // namespace f1ope::ope::fqe
