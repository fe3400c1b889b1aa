// A policy family defined outside the library (issue 19's test family): a linear policy on the
// 54 normalised rays. Registered by the tests that include this header with
// F1OPE_REGISTER_POLICY_FAMILY(test::linear_rays_family()); nothing in the library knows it.
//
//   steer target g_s = k_s * (mean of rays 28..53 (left) - mean of rays 0..26 (right))  [rad]
//   speed target g_v = v0 + k_v * ray 27                                                  [m/s]
//   delta mean  mu_d = clip(g_d - prev_d, lo_d, hi_d) (feasible interval of delta_action.hpp,
//                      thesis limits), delta ~ TruncatedNormal(mu_d, sigma_d, lo_d, hi_d).
// Name: "linear_rays_{k_s}_{v0}_{k_v}"; YAML: family: linear_rays, parameters: {k_s, v0, k_v}.
// It implements the raw StochasticAgent interface (not the thesis agents' base class).
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>

#include "f1ope/agents/delta_action.hpp"
#include "f1ope/agents/policy_family.hpp"
#include "f1ope/agents/truncated_normal.hpp"
#include "f1ope/core/error.hpp"

namespace f1ope::test {

class LinearRaysPolicy final : public agents::StochasticAgent {
 public:
  LinearRaysPolicy(double k_steer, double v0, double k_speed) : k_s_(k_steer), v0_(v0), k_v_(k_speed) {}
  static constexpr double kSigma[2] = {0.05, 0.15};

  std::string name() const override {
    char b[128];
    std::snprintf(b, sizeof b, "linear_rays_%.17g_%.17g_%.17g", k_s_, v0_, k_v_);
    return b;
  }
  /// Row i: mean, lo, hi per dim.
  void row(const sim::ObservationBatch& obs, Eigen::Index i, double mean[2], double lo[2], double hi[2]) const {
    double left = 0, right = 0;
    for (int k = 0; k < 27; ++k) right += obs.scans(i, k);
    for (int k = 28; k < 54; ++k) left += obs.scans(i, k);
    const double g[2] = {k_s_ * (left / 26.0 - right / 27.0), v0_ + k_v_ * obs.scans(i, 27)};
    const agents::DeltaLimits lim;
    agents::steer_delta_bounds(obs.prev_steer[i], lim, &lo[0], &hi[0]);
    agents::speed_delta_bounds(obs.prev_speed[i], lim, &lo[1], &hi[1]);
    mean[0] = agents::np_clip(g[0] - obs.prev_steer[i], lo[0], hi[0]);
    mean[1] = agents::np_clip(g[1] - obs.prev_speed[i], lo[1], hi[1]);
  }
  void mean_action(const sim::ObservationBatch& obs, sim::ActionsX* delta) const override {
    delta->resize(obs.size(), 2);
    for (Eigen::Index i = 0; i < obs.size(); ++i) {
      double m[2], lo[2], hi[2];
      row(obs, i, m, lo, hi);
      (*delta)(i, 0) = m[0];
      (*delta)(i, 1) = m[1];
    }
  }
  void log_prob(const sim::ObservationBatch& obs, const Eigen::Ref<const sim::ActionsX>& delta,
                agents::LogProbsX* per_dim) const override {
    per_dim->resize(obs.size(), 2);
    for (Eigen::Index i = 0; i < obs.size(); ++i) {
      double m[2], lo[2], hi[2];
      row(obs, i, m, lo, hi);
      for (int d = 0; d < 2; ++d)
        (*per_dim)(i, d) = hi[d] > lo[d] ? agents::TruncatedNormal(m[d], kSigma[d], lo[d], hi[d]).log_prob(delta(i, d)) : 0.0;
    }
  }
  void sample(const sim::ObservationBatch& obs, Rng& rng, sim::ActionsX* delta, agents::LogProbsX* lp) const override {
    draw(obs, [&](Eigen::Index) -> Rng& { return rng; }, delta, lp);
  }
  void sample(const sim::ObservationBatch& obs, Rng* rngs, sim::ActionsX* delta, agents::LogProbsX* lp) const override {
    draw(obs, [&](Eigen::Index i) -> Rng& { return rngs[i]; }, delta, lp);
  }

 private:
  template <typename RngOf>
  void draw(const sim::ObservationBatch& obs, RngOf rng_of, sim::ActionsX* delta, agents::LogProbsX* lp) const {
    delta->resize(obs.size(), 2);
    if (lp) lp->resize(obs.size(), 2);
    for (Eigen::Index i = 0; i < obs.size(); ++i) {
      double m[2], lo[2], hi[2];
      row(obs, i, m, lo, hi);
      for (int d = 0; d < 2; ++d) {
        double x = m[d], l = 0.0;
        if (hi[d] > lo[d]) {
          const agents::TruncatedNormal tn(m[d], kSigma[d], lo[d], hi[d]);
          x = tn.sample(rng_of(i));
          l = tn.log_prob(x);
        }
        (*delta)(i, d) = x;
        if (lp) (*lp)(i, d) = l;
      }
    }
  }
  double k_s_, v0_, k_v_;
};

inline agents::PolicyFamily linear_rays_family() {
  agents::PolicyFamily f;
  f.id = "linear_rays";
  f.label = "LIN";
  f.docs = "test-only linear policy on the 54 rays";
  static const std::string prefix = "linear_rays_";
  const auto parse = [](const std::string& name, double p[3]) {
    std::istringstream in(name.substr(prefix.size()));
    char sep1 = 0, sep2 = 0;
    if (!(in >> p[0] >> sep1 >> p[1] >> sep2 >> p[2]) || sep1 != '_' || sep2 != '_' || !in.eof())
      F1OPE_THROW(ConfigError, "agents.E002", "agent name '", name, "': expected linear_rays_{k_s}_{v0}_{k_v}");
  };
  f.claims_name = [](const std::string& name) { return name.rfind(prefix, 0) == 0; };
  f.canonical_name = [parse](const std::string& name) {
    double p[3];
    parse(name, p);
    return LinearRaysPolicy(p[0], p[1], p[2]).name();
  };
  f.read_yaml = [](const std::string& text, const std::filesystem::path&) {
    const YAML::Node p = YAML::Load(text)["parameters"];
    return LinearRaysPolicy(p["k_s"].as<double>(), p["v0"].as<double>(), p["k_v"].as<double>()).name();
  };
  f.make = [parse](const std::string& name, const agents::PolicyContext&) -> std::unique_ptr<agents::StochasticAgent> {
    double p[3];
    parse(name, p);
    return std::make_unique<LinearRaysPolicy>(p[0], p[1], p[2]);
  };
  return f;
}

}  // namespace f1ope::test
