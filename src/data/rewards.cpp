#include "f1ope/data/rewards.hpp"

#include <cmath>
#include <sstream>

#include "f1ope/core/error.hpp"

namespace f1ope::data {

bool RewardOptions::validate(std::string* error) const {
  std::ostringstream os;
  auto bad = [&](const char* field, double v, const char* constraint) {
    os << "RewardOptions::" << field << " = " << v << ": " << constraint;
    if (error) *error = os.str();
    return false;
  };
  if (!std::isfinite(progress_scale)) return bad("progress_scale", progress_scale, "must be finite");
  if (!(seam_threshold > 0.0 && seam_threshold < 1.0)) return bad("seam_threshold", seam_threshold, "must be in (0, 1)");
  if (num_checkpoints < 1) return bad("num_checkpoints", num_checkpoints, "must be >= 1");
  if (!std::isfinite(checkpoint_reward)) return bad("checkpoint_reward", checkpoint_reward, "must be finite");
  if (!std::isfinite(lifetime_reward)) return bad("lifetime_reward", lifetime_reward, "must be finite");
  if (!(steer_max > 0.0) || !std::isfinite(steer_max)) return bad("steer_max", steer_max, "must be > 0");
  if (!(window_forward_m > 0.0)) return bad("window_forward_m", window_forward_m, "must be > 0");
  if (!(window_back_m >= 0.0)) return bad("window_back_m", window_back_m, "must be >= 0");
  if (!(projection_spacing_m >= 0.0)) return bad("projection_spacing_m", projection_spacing_m, "must be >= 0");
  return true;
}

namespace {
void check_options(const RewardOptions& o) {
  std::string err;
  if (!o.validate(&err)) F1OPE_THROW(ConfigError, "data.E202", "invalid reward options: ", err);
}
}  // namespace

Eigen::VectorXd trajectory_progress(const map::Track& track, const Eigen::Ref<const Eigen::VectorXd>& x,
                                    const Eigen::Ref<const Eigen::VectorXd>& y, const RewardOptions& options) {
  if (x.size() != y.size())
    F1OPE_THROW(ShapeError, "data.E201", "trajectory_progress: x has ", x.size(), " entries, y has ", y.size());
  check_options(options);
  const Eigen::Index n = x.size();
  Eigen::VectorXd p(n);
  if (n == 0) return p;
  const int segs = track.size();
  const double mean_seg = track.length() / segs;
  const int back = static_cast<int>(std::ceil(options.window_back_m / mean_seg));
  const int fwd = static_cast<int>(std::ceil(options.window_forward_m / mean_seg));
  const int window = back + fwd;
  map::TrackProjection pr = track.project(x(0), y(0));  // reset: global nearest segment
  p(0) = pr.progress;
  for (Eigen::Index t = 1; t < n; ++t) {
    const int hint = ((pr.segment - back) % segs + segs) % segs;
    pr = track.project(x(t), y(t), hint, window);
    p(t) = pr.progress;
  }
  return p;
}

Eigen::VectorXd unwrap_progress(const Eigen::Ref<const Eigen::VectorXd>& progress, double threshold) {
  const Eigen::Index n = progress.size();
  Eigen::VectorXd u(n);
  double laps = 0.0;
  for (Eigen::Index t = 0; t < n; ++t) {
    if (t > 0) {
      const double d = progress(t) - progress(t - 1);
      if (d < -threshold) laps += 1.0;
      if (d > threshold) laps -= 1.0;
    }
    u(t) = progress(t) + laps;
  }
  return u;
}

Eigen::VectorXd progress_reward(const Eigen::Ref<const Eigen::VectorXd>& progress, const RewardOptions& options) {
  check_options(options);
  const Eigen::Index n = progress.size();
  Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
  for (Eigen::Index t = 0; t + 1 < n; ++t) {
    double d = progress(t + 1) - progress(t);
    if (d < -options.seam_threshold) d += 1.0;  // crossed the start/finish line forward
    if (d > options.seam_threshold) d -= 1.0;   // crossed it backward
    if (options.progress_clip_negative && d < 0.0) d = 0.0;
    r(t) = options.progress_scale * d;  // Eq. 3.1
  }
  return r;
}

Eigen::VectorXd checkpoint_reward(const Eigen::Ref<const Eigen::VectorXd>& progress, const RewardOptions& options) {
  check_options(options);
  const Eigen::Index n = progress.size();
  Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
  if (n == 0) return r;
  const Eigen::VectorXd u = unwrap_progress(progress, options.seam_threshold);
  const double k_per_lap = options.num_checkpoints;
  auto pos = [&](long long k) { return static_cast<double>(k) / k_per_lap; };
  // Next unreached checkpoint: the smallest k with k / K > u_0.
  long long next = static_cast<long long>(std::floor(u(0) * k_per_lap));
  while (pos(next) <= u(0)) ++next;
  while (pos(next - 1) > u(0)) --next;
  for (Eigen::Index t = 1; t < n; ++t) {
    while (pos(next) < u(t)) {  // Eq. 3.2: C_c the first time checkpoint `next` is exceeded
      r(t) += options.checkpoint_reward;
      ++next;
    }
  }
  return r;
}

Eigen::VectorXd lifetime_reward(Eigen::Index n, const RewardOptions& options) {
  check_options(options);
  return Eigen::VectorXd::Constant(n, options.lifetime_reward);  // Eq. 3.3 (masked later)
}

Eigen::VectorXd min_action_reward(const Eigen::Ref<const Eigen::VectorXd>& steer_abs, const RewardOptions& options) {
  check_options(options);
  // Eq. 3.4: 1 - (steer / steer_max)^2.
  return (1.0 - (steer_abs.array().abs() / options.steer_max).square()).matrix();
}

void apply_termination(Eigen::Ref<Eigen::VectorXd> r, Eigen::Index termination) {
  if (termination < 0) termination = 0;
  if (termination < r.size()) r.tail(r.size() - termination).setZero();
}

map::Track projection_track(const map::Track& track, const RewardOptions& options) {
  check_options(options);
  const double spacing = track.length() / track.size();
  if (options.projection_spacing_m > 0.0 && spacing < options.projection_spacing_m)
    return track.resampled(options.projection_spacing_m);
  return track;
}

namespace {
RewardColumns rewards_on(const map::Track& proj, const Eigen::Ref<const Eigen::VectorXd>& x,
                         const Eigen::Ref<const Eigen::VectorXd>& y, const Eigen::Ref<const Eigen::VectorXd>& steer_abs,
                         Eigen::Index termination, const RewardOptions& options) {
  const Eigen::VectorXd p = trajectory_progress(proj, x, y, options);
  RewardColumns out;
  out.progress = progress_reward(p, options);
  out.checkpoint = checkpoint_reward(p, options);
  out.lifetime = lifetime_reward(x.size(), options);
  out.min_action = min_action_reward(steer_abs, options);
  for (Reward r : kAllRewards) apply_termination(out[r], termination);
  return out;
}
}  // namespace

RewardColumns compute_rewards(const map::Track& track, const Eigen::Ref<const Eigen::VectorXd>& x,
                              const Eigen::Ref<const Eigen::VectorXd>& y,
                              const Eigen::Ref<const Eigen::VectorXd>& steer_abs, Eigen::Index termination,
                              const RewardOptions& options) {
  if (x.size() != y.size() || x.size() != steer_abs.size())
    F1OPE_THROW(ShapeError, "data.E201", "compute_rewards: x, y, steer_abs have ", x.size(), ", ", y.size(), ", ",
                steer_abs.size(), " entries; expected equal sizes");
  return rewards_on(projection_track(track, options), x, y, steer_abs, termination, options);
}

void compute_dataset_rewards(Dataset& ds, const map::Track& track, const RewardOptions& options) {
  check_options(options);
  std::string err;
  if (!ds.validate(&err)) F1OPE_THROW(ShapeError, "data.E203", "compute_dataset_rewards: invalid dataset: ", err);
  for (Reward r : kAllRewards) ds.rewards[r].setZero(ds.num_rows());
  const map::Track proj = projection_track(track, options);
  const long long nt = static_cast<long long>(ds.trajectories.size());
  // Each trajectory writes only its own rows: the result is independent of the thread count.
#pragma omp parallel for schedule(dynamic, 4)
  for (long long i = 0; i < nt; ++i) {
    const TrajectoryInfo& t = ds.trajectories[static_cast<size_t>(i)];
    const Eigen::Index term = (!t.terminal && options.truncated_last_step_reward) ? t.length : t.termination;
    const Eigen::VectorXd steer = ds.actions_absolute.col(0).segment(t.start, t.length);
    const RewardColumns rc = rewards_on(proj, ds.obs.x.segment(t.start, t.length),
                                             ds.obs.y.segment(t.start, t.length), steer, term, options);
    for (Reward r : kAllRewards) ds.rewards[r].segment(t.start, t.length) = rc[r];
  }
}

double discounted_return(const Eigen::Ref<const Eigen::VectorXd>& rewards, double gamma) {
  double g = 1.0, sum = 0.0;
  for (Eigen::Index t = 0; t < rewards.size(); ++t) {
    sum += g * rewards(t);
    g *= gamma;
  }
  return sum;
}

}  // namespace f1ope::data
