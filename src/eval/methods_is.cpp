// The importance-sampling family (thesis §4.3) in the method registry: is, pdis, wis, phwis,
// hphwis, pdwis-c, pdwis-mean, pdwis-zero, tpdwis. Per target: exact target log-probs on the
// logged training actions and the start groups within r_start of each eval start (§4.3.6,
// prepare_targets); estimate = mean over the eval starts; bootstrap CI by resampling trajectories
// within groups (seeded by the job seed).
#include <optional>

#include "f1ope/eval/methods.hpp"
#include "f1ope/ope/is/estimators.hpp"
#include "f1ope/ope/is/evaluation.hpp"
#include "methods_internal.hpp"

namespace f1ope::eval {

ope::TrajectoryBatch target_batch(const BenchmarkInputs& in, const BenchmarkConfig& cfg, const TargetInputs& t,
                                  data::Reward reward) {
  return ope::build_trajectory_batch(t.target_log_prob, in.train.log_probs, in.train.rewards[reward],
                                     detail::trajectory_lengths(in.train), cfg.gamma,
                                     detail::parse_logprob_clip(cfg.logprob_clip));
}

namespace {

EstimatesFile run_is_job(ope::is::Method m, const BenchmarkInputs& in, const BenchmarkConfig& cfg, const Job& job) {
  const data::Reward reward = data::parse_reward(job.reward);
  ope::is::Options opt;
  opt.variant = ope::is::parse_variant(cfg.variant);
  opt.mean_t_start = cfg.t_start;
  std::optional<ope::BootstrapOptions> boot;
  if (cfg.bootstrap > 0) boot = ope::BootstrapOptions{cfg.bootstrap, job.seed, cfg.level};
  in.train.require_log_probs("benchmark --method " + job.method);
  EstimatesFile file =
      make_estimates_file(job.method, cfg.variant, job.reward, cfg.gamma, cfg.bootstrap, job.seed, cfg.level);
  for (const TargetInputs& t : prepare_targets(in, cfg, job)) {
    const ope::TrajectoryBatch batch = target_batch(in, cfg, t, reward);
    file.agents.push_back(to_estimate_entry(t.name, ope::is::estimate_agent(m, batch, t.groups, opt, boot)));
  }
  return file;
}

}  // namespace

namespace detail {

void add_is_methods(std::vector<MethodInfo>& out) {
  struct Entry {
    ope::is::Method method;
    const char* display;
    const char* doc;
  };
  using M = ope::is::Method;
  const Entry entries[] = {
      {M::kIs, "IS", "trajectory-wise importance sampling (Eq. 4.15)"},
      {M::kPdis, "PDIS", "per-decision importance sampling"},
      {M::kWis, "WIS", "weighted (self-normalised) trajectory-wise IS"},
      {M::kPhwis, "PHWIS", "per-horizon weighted IS (§4.3.3)"},
      {M::kHphwis, "HPHWIS", "horizon-weighted PHWIS (§4.3.3)"},
      {M::kPdwisC, "PDWIS(C)", "per-decision WIS, terminated trajectories kept with constant weight (§4.3.4)"},
      {M::kPdwisMean, "PDWIS(Mean)", "per-decision WIS, mean weight from t_start on (§4.3.4)"},
      {M::kPdwisZero, "PDWIS(Zero)", "per-decision WIS, terminated trajectories drop out (§4.3.4)"},
      {M::kTpdwis, "TPDWIS", "termination-aware per-decision WIS with survival (§4.3.5, Eq. 4.16)"},
  };
  int order = 0;
  for (const Entry& e : entries) {
    MethodInfo info;
    info.name = ope::is::to_string(e.method);
    info.display = e.display;
    info.family = Family::kIs;
    info.order = order++;
    info.doc = e.doc;
    info.settings =
        settings_of({"gamma", "variant", "radius", "min_group", "group_fallback", "t_start", "bootstrap", "level",
                     "logprob_clip"},
                    {seeds_spec("is_seeds")});
    info.seeds_setting = "is_seeds";
    info.needs.training_data = true;
    info.needs.start_groups = true;
    const M m = e.method;
    info.run = [m](const BenchmarkInputs& in, const BenchmarkConfig& c, const Job& j) { return run_is_job(m, in, c, j); };
    out.push_back(std::move(info));
  }
}

}  // namespace detail
}  // namespace f1ope::eval
