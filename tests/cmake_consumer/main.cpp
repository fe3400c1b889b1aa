// A downstream program built with the installed f1ope package (find_package(f1ope), no -march):
// reads a dataset, builds a TrajectoryBatch, runs TPDWIS for one target agent, one MLP
// forward/backward/Adam step and a lidar scan, and checks each against an independent value: the
// installed CLI's estimate and scan (files given on the command line) and naive loops for the MLP.
// Usage: consumer TRAIN.h5 EVAL.h5 MAP.yaml CLI_ESTIMATES.json CLI_SCAN.csv
// (CLI_ESTIMATES.json: `f1ope_cli estimate --method tpdwis --all-eval --reward progress
// --group-fallback nearest --out ...`; CLI_SCAN.csv: `f1ope_cli map scan --map MAP --start 0`.)
#include <f1ope/f1ope.hpp>
#include <f1ope/nn/cpu_dispatch.hpp>

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

namespace {

int failures = 0;
void check(bool ok, const std::string& what) {
  std::cout << (ok ? "ok   " : "FAIL ") << what << "\n";
  if (!ok) ++failures;
}

Eigen::MatrixXd starts_of(const f1ope::data::Dataset& ds, const std::vector<Eigen::Index>& trajectories) {
  Eigen::MatrixXd s(static_cast<Eigen::Index>(trajectories.size()), 2);
  for (std::size_t k = 0; k < trajectories.size(); ++k) {
    const Eigen::Index r = ds.trajectories[trajectories[k]].start;
    s(static_cast<Eigen::Index>(k), 0) = ds.obs.x(r);
    s(static_cast<Eigen::Index>(k), 1) = ds.obs.y(r);
  }
  return s;
}

// TPDWIS of `target` on the training data, as `f1ope_cli estimate --method tpdwis --reward progress
// --group-fallback nearest`.
double tpdwis(const f1ope::data::Dataset& train, const f1ope::data::Dataset& eval, const std::string& map,
              const std::string& target) {
  using namespace f1ope;
  std::shared_ptr<const map::TrackMap> track;
  const agents::RacelineResolver resolver = [&](const std::string& name) -> const map::Raceline& {
    if (!track) track = data::load_dataset_map(eval.meta, map, "consumer");
    return track->raceline(name);
  };
  const auto agent = agents::make_agent(agents::resolve_agent_spec(target), resolver);
  agents::LogProbsX lp;
  agent->log_prob(train.obs, train.actions, &lp);
  Eigen::VectorXi lengths(train.num_trajectories());
  std::vector<Eigen::Index> all;
  for (Eigen::Index i = 0; i < lengths.size(); ++i) {
    lengths(i) = static_cast<int>(train.trajectories[static_cast<std::size_t>(i)].length);
    all.push_back(i);
  }
  const ope::TrajectoryBatch batch =
      ope::build_trajectory_batch(lp, train.log_probs, train.rewards[data::Reward::kProgress], lengths, 0.99);
  ope::StartGroupOptions gopt;  // as the CLI's --group-fallback nearest (a tiny dataset)
  gopt.fallback = ope::GroupFallback::kNearest;
  const auto groups =
      ope::group_by_start(starts_of(train, all), starts_of(eval, eval.agent_trajectories(target)), gopt);
  return ope::is::estimate_agent(ope::is::Method::kTpdwis, batch, groups).value;
}

// One forward/backward/Adam step of a 3-16-2 MLP against naive double-precision loops.
void mlp_step() {
  using namespace f1ope::nn;
  Mlp net(MlpShape{3, {16}, 2}, 7);
  Eigen::MatrixXf X(3, 5);
  for (Eigen::Index j = 0; j < X.cols(); ++j)
    for (Eigen::Index i = 0; i < X.rows(); ++i) X(i, j) = 0.1f * static_cast<float>(i + 1) - 0.07f * static_cast<float>(j);
  MlpWorkspace ws;
  const Eigen::MatrixXf y = forward(net, X, ws);
  // Naive: y = W1 relu(W0 x + b0) + b1; loss = sum(y) -> dL/db1 = n per output, dL/dW1 = sum_j h_j.
  double max_err = 0.0, grad_err = 0.0;
  Eigen::MatrixXd h(16, X.cols());
  for (Eigen::Index j = 0; j < X.cols(); ++j) {
    for (int r = 0; r < 16; ++r) {
      double z = net.bias(0)(r);
      for (int k = 0; k < 3; ++k) z += double(net.weight(0)(r, k)) * X(k, j);
      h(r, j) = std::max(z, 0.0);
    }
    for (int o = 0; o < 2; ++o) {
      double z = net.bias(1)(o);
      for (int r = 0; r < 16; ++r) z += double(net.weight(1)(o, r)) * h(r, j);
      max_err = std::max(max_err, std::abs(z - y(o, j)));
    }
  }
  Eigen::VectorXf grad(net.num_params());
  backward(net, Eigen::MatrixXf::Ones(2, X.cols()), ws, grad);
  const auto& s1 = net.slots()[2];  // W1
  for (int o = 0; o < 2; ++o)
    for (int r = 0; r < 16; ++r)
      grad_err = std::max(grad_err, std::abs(grad(s1.offset + o + 2 * r) - h.row(r).sum()));
  check(max_err < 1e-5, "MLP forward equals naive loops (max error " + std::to_string(max_err) + ", kernel path " +
                            kernel_path() + ")");
  check(grad_err < 1e-5, "MLP backward equals naive loops (max error " + std::to_string(grad_err) + ")");
  AdamState state(net);
  const Eigen::VectorXf before = net.params();
  Adam().step(net, grad, state);
  const float lr = static_cast<float>(AdamOptions{}.lr);
  // First Adam step: every parameter with a nonzero gradient moves by ~lr against its sign.
  double step_err = 0.0;
  for (Eigen::Index i = 0; i < grad.size(); ++i)
    if (std::abs(grad(i)) > 1e-3f)
      step_err = std::max(step_err, std::abs(double(before(i) - net.params()(i)) - lr * (grad(i) > 0 ? 1 : -1)));
  check(step_err < 1e-3 * lr, "Adam's first step moves each parameter by lr");
}

// The lidar scan from centerline start 0, as `f1ope_cli map scan --map MAP --start 0`.
void lidar_scan(const std::string& map_yaml, const std::string& cli_csv) {
  namespace fm = f1ope::map;
  auto grid = std::make_shared<const fm::OccupancyGrid>(fm::load_occupancy_grid(map_yaml));
  auto dist = std::make_shared<const fm::DistanceField>(fm::compute_distance_field(*grid));
  const fm::Track track = fm::Track::from_csv(fm::find_centerline_csv(map_yaml), dist.get());
  const f1ope::Pose2 pose = track.start_points(10)[0];
  const fm::Lidar lidar(fm::LidarConfig{}, grid, dist);
  f1ope::PosesX poses(1, 3);
  poses << pose.x, pose.y, pose.theta;
  f1ope::RangesXf ranges(1, fm::LidarConfig{}.num_beams);
  lidar.scan(poses, ranges);
  std::ifstream in(cli_csv);
  std::string line;
  std::getline(in, line);  // header
  int n = 0;
  double max_err = 0.0;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string beam, angle, range;
    std::getline(ls, beam, ',');
    std::getline(ls, angle, ',');
    std::getline(ls, range, ',');
    const double cli = std::stod(range), got = ranges(0, std::stoi(beam));
    max_err = std::max(max_err, std::abs(cli - got) / std::max(1.0, std::abs(cli)));
    ++n;
  }
  check(n == ranges.cols() && max_err < 1e-6, "lidar scan equals the CLI's (" + std::to_string(n) +
                                                  " beams, max relative difference " + std::to_string(max_err) + ")");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 6) {
    std::cerr << "usage: consumer TRAIN.h5 EVAL.h5 MAP.yaml CLI_ESTIMATES.json CLI_SCAN.csv\n";
    return 2;
  }
  std::cout << "f1ope " << f1ope::version() << " (" << f1ope::build_info().commit << "), kernel path "
            << f1ope::nn::kernel_path() << "\n";
  const f1ope::data::Dataset train = f1ope::data::read_dataset(argv[1]), eval = f1ope::data::read_dataset(argv[2]);
  const auto cli = f1ope::eval::read_estimates(argv[4]);
  check(!cli.agents.empty(), "the CLI's estimates file lists agents");
  for (const auto& a : cli.agents) {
    const double mine = tpdwis(train, eval, argv[3], a.agent);
    std::ostringstream os;
    os.precision(17);
    os << "TPDWIS of " << a.agent << " equals the CLI's (" << mine << " vs " << a.mean << ")";
    check(mine == a.mean, os.str());
  }
  mlp_step();
  lidar_scan(argv[3], argv[5]);
  return failures == 0 ? 0 : 1;
}
