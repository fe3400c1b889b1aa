// `f1ope_cli map scan`: what the lidar sees from a pose (CSV, one beam per line) — for users
// debugging a map, a pose convention or a caster.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <string>

#include "cli_common.hpp"
#include "command_registry.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/map_io.hpp"
#include "f1ope/map/track.hpp"
#include "f1ope/map/track_map.hpp"

namespace {

struct ScanArgs {
  std::string map, pose, caster = "raymarch";
  int start = -1;
  int beams = 1080;
  double max_range = 30.0;
  double noise_std = 0.0;
  std::uint64_t seed = 0;
  bool preprocess = false;
  bool summary = false;
};

constexpr int kNumStarts = 10;  // thesis §3.3: ten start points along the centerline

void run_scan(const ScanArgs& a) {
  namespace fm = f1ope::map;
  const fm::CasterKind kind = fm::parse_caster_kind(a.caster);
  auto grid = std::make_shared<const fm::OccupancyGrid>(fm::load_occupancy_grid(a.map));
  auto dist = std::make_shared<const fm::DistanceField>(fm::compute_distance_field(*grid));

  f1ope::Pose2 pose;
  if (!a.pose.empty()) {
    pose = f1ope::cli::parse_pose(a.pose, "--pose");
  } else {
    if (a.start < 0 || a.start >= kNumStarts)
      F1OPE_THROW(ConfigError, "cli.E1601", "--start ", a.start, ": must be in 0..", kNumStarts - 1);
    const auto csv = fm::find_centerline_csv(a.map);
    if (csv.empty())
      F1OPE_THROW(ConfigError, "cli.E102", "--start needs a centerline CSV next to ", a.map,
                  " (<stem>_centerline.csv); none found, use --pose x,y,theta");
    const fm::Track track = fm::Track::from_csv(csv, dist.get());
    pose = track.start_points(kNumStarts)[static_cast<size_t>(a.start)];
  }

  fm::LidarConfig cfg;
  cfg.num_beams = a.beams;
  cfg.max_range_m = a.max_range;
  cfg.range_noise_std_m = a.noise_std;
  std::string err;
  if (!cfg.validate(&err)) F1OPE_THROW(ConfigError, "cli.E103", "map scan: ", err);
  if (a.preprocess && a.beams <= (fm::kPreprocessedRays - 1) * fm::kBeamSubsample)
    F1OPE_THROW(ConfigError, "cli.E104", "--preprocess keeps beams 0, 20, ..., 1060: needs --beams >= 1061, got ",
                a.beams);
  const fm::Lidar lidar(cfg, grid, dist, kind);

  f1ope::PosesX poses(1, 3);
  poses << pose.x, pose.y, pose.theta;
  f1ope::RangesXf ranges(1, cfg.num_beams);
  if (a.noise_std > 0.0) {
    lidar.scan_noisy(poses, a.seed, ranges);
  } else {
    lidar.scan(poses, ranges);
  }
  if (grid->blocked_world(pose.x, pose.y))
    std::cerr << "f1ope_cli: warning: pose (" << pose.x << ", " << pose.y
              << ") is in a blocked cell or off the map: all ranges are 0\n";

  // Values and angles to print: raw beams, or the 54 normalised rays of Table 3.1.
  Eigen::VectorXf values, angles;
  double full = cfg.max_range_m;
  if (a.preprocess) {
    values = fm::preprocess_scans(ranges).row(0).transpose();
    angles = fm::preprocessed_ray_angles();
    full = 1.0;
  } else {
    values = ranges.row(0).transpose();
    angles = lidar.beam_angles();
  }

  std::cout << std::setprecision(7);
  if (a.summary) {
    double lo = values[0], hi = values[0], sum = 0.0;
    int at_max = 0;
    for (Eigen::Index i = 0; i < values.size(); ++i) {
      lo = std::min<double>(lo, values[i]);
      hi = std::max<double>(hi, values[i]);
      sum += values[i];
      at_max += values[i] >= static_cast<float>(full);
    }
    const char* unit = a.preprocess ? "" : "_m";
    std::cout << "map: " << a.map << "\n"
              << "pose: " << pose.x << "," << pose.y << "," << pose.theta << "\n"
              << "caster: " << fm::to_string(kind) << "\n"
              << (a.preprocess ? "rays: " : "beams: ") << values.size() << "\n"
              << "min" << unit << ": " << lo << "\n"
              << "mean" << unit << ": " << sum / static_cast<double>(values.size()) << "\n"
              << "max" << unit << ": " << hi << "\n"
              << "max_range_count: " << at_max << "\n";
    return;
  }
  std::cout << (a.preprocess ? "ray,angle_rad,range_norm\n" : "beam,angle_rad,range_m\n");
  for (Eigen::Index i = 0; i < values.size(); ++i) std::cout << i << ',' << angles[i] << ',' << values[i] << '\n';
}

}  // namespace

F1OPE_REGISTER_COMMANDS(11, [](CLI::App& root) {
  CLI::App* group = f1ope::cli::map_group(root);
  auto* c = group->add_subcommand(
      "scan", "Print the lidar ranges seen from a pose (CSV beam,angle_rad,range_m; car-frame angles)");
  auto a = std::make_shared<ScanArgs>();
  c->add_option("--map", a->map, "map YAML (ROS map_server format)")->required();
  auto* pose = c->add_option("--pose", a->pose, "pose x,y,theta (world frame: m, m, rad)");
  auto* start = c->add_option("--start", a->start, "start point K (0..9) of the track's centerline instead of --pose");
  pose->excludes(start);
  start->excludes(pose);
  c->add_option("--caster", a->caster, "ray caster: bresenham | raymarch")->capture_default_str();
  c->add_option("--beams", a->beams, "number of beams (angle -135 deg + 0.25 deg * i)")->capture_default_str();
  c->add_option("--max-range", a->max_range, "max range [m]")->capture_default_str();
  c->add_flag("--preprocess", a->preprocess, "print the 54 normalised rays of the thesis (every 20th beam, /10 m)");
  c->add_flag("--summary", a->summary, "print min/mean/max range and the count of max-range beams instead");
  c->add_option("--noise-std", a->noise_std, "additive Gaussian range noise std [m]")->capture_default_str();
  c->add_option("--seed", a->seed, "noise seed")->capture_default_str();
  c->callback([a, pose, start] {
    if (pose->count() == 0 && start->count() == 0)
      F1OPE_THROW(ConfigError, "cli.E100", "map scan: give --pose x,y,theta or --start K");
    run_scan(*a);
  });
});
