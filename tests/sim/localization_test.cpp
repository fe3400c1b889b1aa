// Tests of the Monte-Carlo localisation (sim/localization.hpp) on a fixture map built here: a
// 12 m x 9 m room with a central block (a loop corridor, like a small track) and asymmetric
// pillars and notches, so the pose is observable. Scans are simulated in the test by a naive
// fine-step (1 cm) ray caster on the occupancy grid, independent of the filter's ray marcher;
// the distance field is computed by brute force.
#include "f1ope/sim/localization.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <memory>
#include <vector>

#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/map_io.hpp"
#include "support/test_util.hpp"

#include <fstream>
#include <sstream>

namespace f1ope::sim {
namespace {

constexpr double kRes = 0.05;

void fill_rect(map::OccupancyGrid& g, double x0, double y0, double x1, double y1) {
  for (int r = 0; r < g.geometry.height; ++r)
    for (int c = 0; c < g.geometry.width; ++c) {
      const double x = (c + 0.5) * kRes, y = (r + 0.5) * kRes;
      if (x >= x0 && x <= x1 && y >= y0 && y <= y1)
        g.cells[static_cast<size_t>(g.geometry.index(c, r))] = map::Occupancy::kOccupied;
    }
}

std::shared_ptr<map::OccupancyGrid> make_room() {
  auto g = std::make_shared<map::OccupancyGrid>();
  g->geometry.width = 240;
  g->geometry.height = 180;
  g->geometry.resolution = kRes;
  g->cells.assign(240 * 180, map::Occupancy::kFree);
  fill_rect(*g, 0, 0, 12, 0.1);      // outer walls
  fill_rect(*g, 0, 8.9, 12, 9);
  fill_rect(*g, 0, 0, 0.1, 9);
  fill_rect(*g, 11.9, 0, 12, 9);
  fill_rect(*g, 3, 3, 9, 6);         // central block
  fill_rect(*g, 5.0, 2.6, 5.6, 3.0);  // notches on the block
  fill_rect(*g, 7.2, 6.0, 7.5, 6.5);
  fill_rect(*g, 2.6, 4.0, 3.0, 4.3);
  fill_rect(*g, 2.0, 0.1, 2.3, 0.6);  // pillars / wall features
  fill_rect(*g, 6.5, 0.1, 6.7, 0.9);
  fill_rect(*g, 9.8, 8.2, 10.4, 8.9);
  fill_rect(*g, 4.1, 8.5, 4.3, 8.9);
  fill_rect(*g, 11.3, 2.0, 11.9, 2.4);
  fill_rect(*g, 0.1, 6.0, 0.7, 6.3);
  fill_rect(*g, 11.0, 4.6, 11.3, 4.9);  // free-standing pillars
  fill_rect(*g, 0.6, 2.0, 0.8, 2.2);
  return g;
}

// Brute-force Euclidean distance (cell centre to nearest blocked cell centre), using only
// blocked cells with a free 4-neighbour (the nearest blocked cell is always one of them).
std::shared_ptr<map::DistanceField> brute_force_field(const map::OccupancyGrid& g) {
  auto f = std::make_shared<map::DistanceField>();
  f->geometry = g.geometry;
  const int w = g.geometry.width, h = g.geometry.height;
  std::vector<std::pair<int, int>> boundary;
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      if (g.blocked(c, r) && (!g.blocked(c + 1, r) || !g.blocked(c - 1, r) ||
                              !g.blocked(c, r + 1) || !g.blocked(c, r - 1)))
        boundary.emplace_back(c, r);
  f->dist_m.assign(static_cast<size_t>(w * h), 0.0f);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      if (g.blocked(c, r)) continue;
      double best = 1e30;
      for (const auto& b : boundary) {
        const double dc = c - b.first, dr = r - b.second;
        best = std::min(best, dc * dc + dr * dr);
      }
      f->dist_m[static_cast<size_t>(g.geometry.index(c, r))] =
          static_cast<float>(std::sqrt(best) * kRes);
    }
  return f;
}

// Hokuyo-like full scan: 1081 beams over 270 deg, angle_min -135 deg.
Eigen::VectorXf hokuyo_angles() {
  Eigen::VectorXf a(1081);
  for (int i = 0; i < 1081; ++i) a[i] = static_cast<float>(deg_to_rad(-135.0 + 0.25 * i));
  return a;
}

// Naive fine-step caster on the occupancy grid (1 cm steps), independent of the filter.
double naive_cast(const map::OccupancyGrid& g, double x, double y, double a, double rmax) {
  for (double t = 0.0; t < rmax; t += 0.01)
    if (g.blocked_world(x + t * std::cos(a), y + t * std::sin(a))) return t;
  return rmax;
}

// A scan at the true pose with Gaussian range noise; beams the filter does not read are left at
// the max range (they are never used, which keeps the test fast).
Eigen::VectorXf simulate_scan(const map::OccupancyGrid& g, const Pose2& p, const Eigen::VectorXf& ang,
                              const std::vector<int>& used, double sigma, Rng& rng) {
  Eigen::VectorXf z = Eigen::VectorXf::Constant(ang.size(), 10.0f);
  for (int i : used) {
    double r = naive_cast(g, p.x, p.y, p.theta + ang[i], 10.0);
    if (r < 10.0) r = std::max(0.0, r + sigma * rng.normal());
    z[i] = static_cast<float>(r);
  }
  return z;
}

double pos_err(const Pose2& a, const Pose2& b) { return std::hypot(a.x - b.x, a.y - b.y); }
double ang_err(const Pose2& a, const Pose2& b) { return std::abs(wrap_to_pi(a.theta - b.theta)); }

class MclTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    grid_ = make_room();
    field_ = brute_force_field(*grid_);
    angles_ = new Eigen::VectorXf(hokuyo_angles());
  }
  static void TearDownTestSuite() {
    delete angles_;
    angles_ = nullptr;
  }
  MonteCarloLocalizer make(const MclConfig& c) const {
    return MonteCarloLocalizer(c, grid_, field_, *angles_);
  }
  static std::shared_ptr<map::OccupancyGrid> grid_;
  static std::shared_ptr<map::DistanceField> field_;
  static Eigen::VectorXf* angles_;
};
std::shared_ptr<map::OccupancyGrid> MclTest::grid_;
std::shared_ptr<map::DistanceField> MclTest::field_;
Eigen::VectorXf* MclTest::angles_ = nullptr;

// --- configuration and shape errors ---------------------------------------------------------

TEST_F(MclTest, DefaultConfigIsValid) {
  std::string err;
  EXPECT_TRUE(MclConfig{}.validate(&err)) << err;
}

TEST_F(MclTest, BadConfigValuesAreRejectedWithTheFieldName) {
  struct Case {
    const char* field;
    void (*set)(MclConfig&);
  };
  const Case cases[] = {
      {"num_particles = 0", [](MclConfig& c) { c.num_particles = 0; }},
      {"num_beams_used = 0", [](MclConfig& c) { c.num_beams_used = 0; }},
      {"range_max_m = -1", [](MclConfig& c) { c.range_max_m = -1; }},
      {"lidar_offset_x_m = nan", [](MclConfig& c) { c.lidar_offset_x_m = std::nan(""); }},
      {"z_hit = -0.1", [](MclConfig& c) { c.z_hit = -0.1; }},
      {"z_short = -0.01", [](MclConfig& c) { c.z_short = -0.01; }},
      {"z_max = -0.07", [](MclConfig& c) { c.z_max = -0.07; }},
      {"z_rand = -0.12", [](MclConfig& c) { c.z_rand = -0.12; }},
      {"z_hit + z_short + z_max + z_rand = 0", [](MclConfig& c) {
         c.z_hit = c.z_short = c.z_max = c.z_rand = 0;
       }},
      {"sigma_hit_m = 0", [](MclConfig& c) { c.sigma_hit_m = 0; }},
      {"lambda_short = 0", [](MclConfig& c) { c.lambda_short = 0; }},
      {"squash_factor = 0.5", [](MclConfig& c) { c.squash_factor = 0.5; }},
      {"alpha1 = -1", [](MclConfig& c) { c.alpha1 = -1; }},
      {"alpha2 = -1", [](MclConfig& c) { c.alpha2 = -1; }},
      {"alpha3 = -1", [](MclConfig& c) { c.alpha3 = -1; }},
      {"alpha4 = -1", [](MclConfig& c) { c.alpha4 = -1; }},
      {"dispersion_x_m = -1", [](MclConfig& c) { c.dispersion_x_m = -1; }},
      {"dispersion_y_m = -1", [](MclConfig& c) { c.dispersion_y_m = -1; }},
      {"dispersion_theta_rad = -1", [](MclConfig& c) { c.dispersion_theta_rad = -1; }},
      {"update_min_dist_m = -1", [](MclConfig& c) { c.update_min_dist_m = -1; }},
      {"update_min_angle_rad = -1", [](MclConfig& c) { c.update_min_angle_rad = -1; }},
      {"resample_ess_fraction = 0", [](MclConfig& c) { c.resample_ess_fraction = 0; }},
      {"resample_ess_fraction = 1.5", [](MclConfig& c) { c.resample_ess_fraction = 1.5; }},
      {"init_std_xy_m = -1", [](MclConfig& c) { c.init_std_xy_m = -1; }},
      {"init_std_theta_rad = -1", [](MclConfig& c) { c.init_std_theta_rad = -1; }},
  };
  for (const auto& cs : cases) {
    MclConfig c;
    cs.set(c);
    std::string err;
    EXPECT_FALSE(c.validate(&err)) << cs.field;
    EXPECT_NE(err.find(std::string("MclConfig::") + cs.field), std::string::npos)
        << "got: " << err << "\nexpected field: " << cs.field;
    EXPECT_NE(err.find("Violated constraint"), std::string::npos) << err;
    EXPECT_THROW_MSG(make(c), ConfigError, std::string("[f1ope.sim.E500] Invalid configuration. "
                                                       "MclConfig::") + cs.field);
  }
}

TEST_F(MclTest, NullMapIsRejected) {
  EXPECT_THROW_MSG(MonteCarloLocalizer(MclConfig{}, nullptr, field_, *angles_), ConfigError,
                   "[f1ope.sim.E501]");
  EXPECT_THROW_MSG(MonteCarloLocalizer(MclConfig{}, grid_, nullptr, *angles_), ConfigError,
                   "[f1ope.sim.E501]");
}

TEST_F(MclTest, FieldNotMatchingGridIsRejected) {
  auto f = std::make_shared<map::DistanceField>(*field_);
  f->geometry.width = 100;
  EXPECT_THROW_MSG(MonteCarloLocalizer(MclConfig{}, grid_, f, *angles_), ConfigError,
                   "[f1ope.sim.E502] MonteCarloLocalizer: distance field 100x180");
  auto f2 = std::make_shared<map::DistanceField>(*field_);
  f2->geometry.resolution = 0.1;
  EXPECT_THROW_MSG(MonteCarloLocalizer(MclConfig{}, grid_, f2, *angles_), ConfigError,
                   "[f1ope.sim.E502]");
}

TEST_F(MclTest, TooFewOrNonFiniteScanAnglesAreRejected) {
  MclConfig c;
  c.num_beams_used = 20;
  Eigen::VectorXf few = Eigen::VectorXf::LinSpaced(10, -2.0f, 2.0f);
  EXPECT_THROW_MSG(MonteCarloLocalizer(c, grid_, field_, few), ConfigError,
                   "[f1ope.sim.E503] MonteCarloLocalizer: MclConfig::num_beams_used = 20 exceeds "
                   "the 10 beams of the scan");
  Eigen::VectorXf bad = *angles_;
  bad[7] = std::numeric_limits<float>::infinity();
  EXPECT_THROW_MSG(MonteCarloLocalizer(c, grid_, field_, bad), ConfigError,
                   "[f1ope.sim.E503] MonteCarloLocalizer: scan angle 7 is not finite");
}

TEST_F(MclTest, WrongScanAndParticleShapesAreRejected) {
  auto mcl = make(MclConfig{});
  Rng rng(1);
  mcl.reset(Pose2{1.5, 1.5, 0.0}, rng);
  Eigen::VectorXf short_scan = Eigen::VectorXf::Constant(100, 5.0f);
  EXPECT_THROW_MSG(mcl.update(short_scan, rng), ShapeError,
                   "[f1ope.sim.E504] MonteCarloLocalizer: scan has 100 ranges, expected 1081");
  PosesX p = PosesX::Zero(5, 3);
  EXPECT_THROW_MSG(mcl.set_particles(p), ShapeError,
                   "[f1ope.sim.E505] MonteCarloLocalizer::set_particles: expected 64 rows");
  Eigen::VectorXd out(4);
  Eigen::VectorXf scan = Eigen::VectorXf::Constant(1081, 5.0f);
  EXPECT_THROW_MSG(mcl.log_likelihoods(p, scan, out), ShapeError, "[f1ope.sim.E504]");
}

// --- sensor model ----------------------------------------------------------------------------

// Independent beam-model density (Probabilistic Robotics Eq. 6.4-6.11) with erf normalisers.
double reference_beam(const MclConfig& c, double z, double zs) {
  const double zmax = c.range_max_m, s = c.sigma_hit_m, l = c.lambda_short;
  const bool is_max = z >= zmax;
  if (is_max) z = zmax;
  const double mass = 0.5 * (std::erf((zmax - zs) / (s * std::sqrt(2.0))) + std::erf(zs / (s * std::sqrt(2.0))));
  const double hit = std::exp(-0.5 * (z - zs) * (z - zs) / (s * s)) / (s * std::sqrt(2 * kPi)) / mass;
  const double shrt = z <= zs ? l * std::exp(-l * z) / (1 - std::exp(-l * zs)) : 0.0;
  const double sum = c.z_hit + c.z_short + c.z_max + c.z_rand;  // mixture renormalised
  return (c.z_hit * hit + c.z_short * shrt + (is_max ? c.z_max : c.z_rand / zmax)) / sum;
}

TEST_F(MclTest, BeamModelMatchesIndependentFormula) {
  MclConfig c;
  auto mcl = make(c);
  for (double zs : {0.37, 1.0, 2.513, 4.2, 7.77, 9.95}) {
    for (double z : {0.05, 0.3, 1.1, 2.5, 4.0, 6.0, 9.0, 9.99, 10.0, 12.0}) {
      const double ref = reference_beam(c, z, zs);
      EXPECT_NEAR(mcl.beam_probability(z, zs), ref, 2e-5 * ref) << "z=" << z << " z*=" << zs;
    }
  }
  // Non-finite and non-positive readings are "no return" = max readings.
  EXPECT_DOUBLE_EQ(mcl.beam_probability(std::nan(""), 3.0), mcl.beam_probability(10.0, 3.0));
  EXPECT_DOUBLE_EQ(mcl.beam_probability(0.0, 3.0), mcl.beam_probability(10.0, 3.0));
}

TEST_F(MclTest, BeamModelIsANormalisedMixture) {
  // The continuous part integrates to (z_hit + z_short + z_rand) / sum; z_max / sum is the point
  // mass at zmax.
  MclConfig c;
  auto mcl = make(c);
  for (double zs : {0.5, 3.0, 9.0}) {
    const int n = 200000;
    double integral = 0.0;
    const double h = c.range_max_m / n;
    for (int i = 0; i < n; ++i) integral += mcl.beam_probability((i + 0.5) * h, zs) * h;
    EXPECT_NEAR(integral, (c.z_hit + c.z_short + c.z_rand) / (c.z_hit + c.z_short + c.z_max + c.z_rand),
                2e-4)
        << "z*=" << zs;
  }
}

TEST_F(MclTest, LikelihoodPeaksAtTheTruePose) {
  MclConfig c;
  auto mcl = make(c);
  const Pose2 truth{1.6, 4.4, 1.4};
  Rng rng(3);
  const auto scan = simulate_scan(*grid_, truth, *angles_, mcl.beam_indices(), 0.0, rng);
  // Offsets along x, y, theta: the true pose must score best.
  PosesX poses(7, 3);
  poses << truth.x, truth.y, truth.theta, truth.x + 0.2, truth.y, truth.theta, truth.x - 0.2,
      truth.y, truth.theta, truth.x, truth.y + 0.3, truth.theta, truth.x, truth.y - 0.3,
      truth.theta, truth.x, truth.y, truth.theta + 0.1, truth.x, truth.y, truth.theta - 0.1;
  Eigen::VectorXd ll(7);
  mcl.log_likelihoods(poses, scan, ll);
  for (int i = 1; i < 7; ++i) EXPECT_GT(ll[0], ll[i]) << "offset " << i;
  // And matches the independent model with the naive caster's expected ranges (up to the ray
  // marcher's sub-cell difference, bounded in likelihood terms).
  double ref = 0.0;
  for (size_t k = 0; k < mcl.beam_indices().size(); ++k) {
    const int b = mcl.beam_indices()[k];
    const double zs = naive_cast(*grid_, truth.x, truth.y, truth.theta + (*angles_)[b], 10.0);
    ref += std::log(reference_beam(c, scan[b], zs));
  }
  ref /= c.squash_factor;
  EXPECT_NEAR(ll[0], ref, 0.05 * std::abs(ref) + 0.2);
}

TEST_F(MclTest, KernelEqualsTheSumOfBeamLogProbabilitiesOverTheSquashFactor) {
  // The update kernel (float) against the public double-precision beam model on the expected
  // ranges of the same ray marcher, beam by beam.
  MclConfig c;
  auto mcl = make(c);
  const map::RayMarchCaster rm(field_, static_cast<float>(c.range_max_m));
  Rng rng(9);
  const Pose2 truth{10.4, 6.1, 2.0};
  Eigen::VectorXf scan = simulate_scan(*grid_, truth, *angles_, mcl.beam_indices(), 0.03, rng);
  scan[mcl.beam_indices()[3]] = 0.0f;                                     // invalid echo
  scan[mcl.beam_indices()[5]] = std::numeric_limits<float>::quiet_NaN();  // dropout
  PosesX poses(3, 3);
  poses << truth.x, truth.y, truth.theta, truth.x + 0.3, truth.y - 0.1, truth.theta + 0.2, 4.0,
      7.5, 0.3;
  Eigen::VectorXd ll(3);
  mcl.log_likelihoods(poses, scan, ll);
  for (int i = 0; i < 3; ++i) {
    double ref = 0.0;
    for (int b : mcl.beam_indices()) {
      const float zs = rm.cast(static_cast<float>(poses(i, 0)), static_cast<float>(poses(i, 1)),
                               static_cast<float>(poses(i, 2)) + (*angles_)[b]);
      ref += std::log(mcl.beam_probability(scan[b], zs));
    }
    ref /= c.squash_factor;
    EXPECT_NEAR(ll[i], ref, 1e-3 * std::abs(ref) + 0.02) << "pose " << i;
  }
}

TEST_F(MclTest, LidarOffsetCastsFromAheadOfThePose) {
  MclConfig c0, c1;
  c1.lidar_offset_x_m = 0.3;
  auto m0 = make(c0), m1 = make(c1);
  Rng rng(4);
  const Pose2 truth{6.0, 7.5, kPi};
  const auto scan = simulate_scan(*grid_, truth, *angles_, m0.beam_indices(), 0.02, rng);
  PosesX p(1, 3), q(1, 3);
  p << truth.x, truth.y, truth.theta;
  q << truth.x + 0.3 * std::cos(truth.theta), truth.y + 0.3 * std::sin(truth.theta), truth.theta;
  Eigen::VectorXd a(1), b(1);
  m1.log_likelihoods(p, scan, a);
  m0.log_likelihoods(q, scan, b);
  EXPECT_NEAR(a[0], b[0], 1e-9);
}

// --- estimate, covariance, resampling --------------------------------------------------------

TEST_F(MclTest, EstimateUsesACircularMeanAndCovarianceMatchesNaive) {
  MclConfig c;
  c.num_particles = 4;
  auto mcl = make(c);
  PosesX p(4, 3);
  p << 1.0, 2.0, 6.2, 1.2, 2.2, 0.1, 0.8, 2.1, 6.25, 1.0, 1.7, 0.05;
  mcl.set_particles(p);
  const Pose2 e = mcl.estimate();
  EXPECT_NEAR(e.x, 1.0, 1e-12);
  EXPECT_NEAR(e.y, 2.0, 1e-12);
  // Angles -0.0832, 0.1, -0.0332, 0.05: circular mean by hand.
  const double th[4] = {6.2 - kTwoPi, 0.1, 6.25 - kTwoPi, 0.05};
  double ss = 0, sc = 0;
  for (double t : th) ss += std::sin(t), sc += std::cos(t);
  EXPECT_NEAR(wrap_to_pi(e.theta), std::atan2(ss, sc), 1e-12);
  EXPECT_GE(e.theta, 0.0);
  EXPECT_LT(e.theta, kTwoPi);
  const double mt = std::atan2(ss, sc);
  const double dx[4] = {0.0, 0.2, -0.2, 0.0}, dy[4] = {0.0, 0.2, 0.1, -0.3};
  const Eigen::Matrix3d cov = mcl.covariance();
  double cxx = 0, cxy = 0, ctt = 0, cyt = 0;
  for (int i = 0; i < 4; ++i) {
    cxx += dx[i] * dx[i] / 4;
    cxy += dx[i] * dy[i] / 4;
    ctt += (th[i] - mt) * (th[i] - mt) / 4;
    cyt += dy[i] * (th[i] - mt) / 4;
  }
  EXPECT_NEAR(cov(0, 0), cxx, 1e-12);
  EXPECT_NEAR(cov(0, 1), cxy, 1e-12);
  EXPECT_NEAR(cov(2, 2), ctt, 1e-12);
  EXPECT_NEAR(cov(1, 2), cyt, 1e-12);
  EXPECT_NEAR(mcl.effective_sample_size(), 4.0, 1e-12);
}

TEST_F(MclTest, LowVarianceResamplingKeepsCountsWithinOneOfNw) {
  MclConfig c;
  c.num_particles = 50;
  c.resample_ess_fraction = 1.0;
  c.dispersion_x_m = c.dispersion_y_m = c.dispersion_theta_rad = 0.0;
  auto mcl = make(c);
  Rng rng(11);
  const Pose2 truth{6.0, 1.5, 0.0};
  PosesX p(50, 3);
  for (int i = 0; i < 50; ++i) p.row(i) << truth.x + 0.01 * (i - 25), truth.y + 0.004 * (i % 7), 0.002 * (i % 5);
  mcl.set_particles(p);
  const auto scan = simulate_scan(*grid_, truth, *angles_, mcl.beam_indices(), 0.01, rng);
  Eigen::VectorXd ll(50);
  mcl.log_likelihoods(p, scan, ll);
  // Expected weights by hand: w_i = exp(ll_i) / sum_j exp(ll_j) (equal prior weights).
  double lmax = ll[0], total = 0.0, sum_sq = 0.0;
  for (int i = 1; i < 50; ++i) lmax = std::max(lmax, ll[i]);
  std::vector<double> w(50);
  for (int i = 0; i < 50; ++i) total += (w[static_cast<size_t>(i)] = std::exp(ll[i] - lmax));
  for (double& wi : w) {
    wi /= total;
    sum_sq += wi * wi;
  }
  const auto r = mcl.update(scan, rng);
  ASSERT_TRUE(r.integrated);
  ASSERT_TRUE(r.resampled);
  EXPECT_NEAR(r.ess_before, 1.0 / sum_sq, 1e-9);
  for (int i = 0; i < 50; ++i) {
    int count = 0;
    for (int j = 0; j < 50; ++j) count += (mcl.particles().row(j) == p.row(i)) ? 1 : 0;
    EXPECT_GE(count, std::floor(50 * w[static_cast<size_t>(i)]) - 1e-9) << i;
    EXPECT_LE(count, std::ceil(50 * w[static_cast<size_t>(i)]) + 1e-9) << i;
  }
  for (int j = 0; j < 50; ++j) EXPECT_DOUBLE_EQ(mcl.weights()[j], 1.0 / 50);
}

TEST_F(MclTest, UpdateIsSkippedUntilTheCarMovedEnough) {
  MclConfig c;
  c.update_min_dist_m = 0.2;
  c.update_min_angle_rad = 0.2;
  auto mcl = make(c);
  Rng rng(5);
  const Pose2 truth{1.5, 1.5, 0.0};
  mcl.reset(truth, rng);
  const auto scan = simulate_scan(*grid_, truth, *angles_, mcl.beam_indices(), 0.01, rng);
  EXPECT_TRUE(mcl.update(scan, rng).integrated);  // the first scan is always used
  mcl.predict(Pose2{0, 0, 0}, Pose2{0.1, 0, 0}, rng);
  EXPECT_FALSE(mcl.update(scan, rng).integrated);
  mcl.predict(Pose2{0.1, 0, 0}, Pose2{0.25, 0, 0}, rng);
  EXPECT_TRUE(mcl.update(scan, rng).integrated);
  EXPECT_EQ(mcl.num_updates(), 2);
}

// --- motion model ------------------------------------------------------------------------------

TEST_F(MclTest, NoiseFreePredictAppliesTheOdometryIncrementInEachParticleFrame) {
  MclConfig c;
  c.num_particles = 3;
  c.alpha1 = c.alpha2 = c.alpha3 = c.alpha4 = c.alpha_lateral = 0.0;
  c.dispersion_x_m = c.dispersion_y_m = c.dispersion_theta_rad = 0.0;
  auto mcl = make(c);
  PosesX p(3, 3);
  p << 1.0, 1.0, 0.0, 2.0, 3.0, kPi / 2, 5.0, 1.0, kPi;
  mcl.set_particles(p);
  Rng rng(1);
  // Odometry: from (10, 10, pi/4) move 0.3 m forward and 0.1 m left (car frame), turn +0.2.
  const Pose2 a{10, 10, kPi / 4};
  const double fx = 0.3, fy = 0.1;
  const Pose2 b{a.x + fx * std::cos(a.theta) - fy * std::sin(a.theta),
                a.y + fx * std::sin(a.theta) + fy * std::cos(a.theta), a.theta + 0.2};
  mcl.predict(a, b, rng);
  for (int i = 0; i < 3; ++i) {
    const double t = p(i, 2);
    EXPECT_NEAR(mcl.particles()(i, 0), p(i, 0) + fx * std::cos(t) - fy * std::sin(t), 1e-12);
    EXPECT_NEAR(mcl.particles()(i, 1), p(i, 1) + fx * std::sin(t) + fy * std::cos(t), 1e-12);
    EXPECT_NEAR(wrap_to_pi(mcl.particles()(i, 2) - t - 0.2), 0.0, 1e-12);
  }
  // Reversing 0.2 m is a negative translation, not a half turn.
  mcl.set_particles(p);
  mcl.predict(Pose2{0, 0, 0}, Pose2{-0.2, 0, 0}, rng);
  EXPECT_NEAR(mcl.particles()(0, 0), 0.8, 1e-12);
  EXPECT_NEAR(mcl.particles()(0, 2), 0.0, 1e-12);
}

TEST_F(MclTest, PredictSpreadMatchesTheOdometryModelVariance) {
  // Straight 1 m step: rot1 = rot2 = 0, so the translation std is sqrt(alpha3) * 1 m and the
  // heading std is sqrt(2 alpha2) (two rotations of variance alpha2 trans^2).
  MclConfig c;
  c.num_particles = 20000;
  c.num_beams_used = 1;
  c.alpha1 = 0.0;
  c.alpha2 = 0.01;
  c.alpha3 = 0.04;
  c.alpha4 = 0.0;
  c.alpha_lateral = 0.0;
  c.dispersion_x_m = c.dispersion_y_m = c.dispersion_theta_rad = 0.0;
  auto mcl = make(c);
  mcl.set_particles(PosesX::Zero(20000, 3));
  Rng rng(8);
  mcl.predict(Pose2{0, 0, 0}, Pose2{1, 0, 0}, rng);
  double mx = 0, vx = 0, vt = 0;
  const auto& P = mcl.particles();
  for (int i = 0; i < 20000; ++i) mx += std::hypot(P(i, 0), P(i, 1)) / 20000;
  for (int i = 0; i < 20000; ++i) {
    const double d = std::hypot(P(i, 0), P(i, 1)) - mx;
    vx += d * d / 20000;
    vt += wrap_to_pi(P(i, 2)) * wrap_to_pi(P(i, 2)) / 20000;
  }
  EXPECT_NEAR(mx, 1.0, 0.01);
  EXPECT_NEAR(std::sqrt(vx), 0.2, 0.01);
  EXPECT_NEAR(std::sqrt(vt), std::sqrt(0.02), 0.006);
}

TEST_F(MclTest, LateralNoiseSpreadsTheCloudSidewaysInProportionToTranslation) {
  // Straight 0.5 m step along +x with only the sideways term: y ~ N(0, alpha_lateral * 0.5^2),
  // x and theta unchanged (dispersion_y_m = 0).
  MclConfig c;
  c.num_particles = 20000;
  c.num_beams_used = 1;
  c.alpha1 = c.alpha2 = c.alpha3 = c.alpha4 = 0.0;
  c.alpha_lateral = 0.16;
  c.dispersion_x_m = c.dispersion_y_m = c.dispersion_theta_rad = 0.0;
  auto mcl = make(c);
  mcl.set_particles(PosesX::Zero(20000, 3));
  Rng rng(9);
  mcl.predict(Pose2{0, 0, 0}, Pose2{0.5, 0, 0}, rng);
  double my = 0, vy = 0, dx = 0, dt = 0;
  const auto& P = mcl.particles();
  for (int i = 0; i < 20000; ++i) my += P(i, 1) / 20000;
  for (int i = 0; i < 20000; ++i) {
    vy += (P(i, 1) - my) * (P(i, 1) - my) / 20000;
    dx = std::max(dx, std::abs(P(i, 0) - 0.5));
    dt = std::max(dt, std::abs(wrap_to_pi(P(i, 2))));
  }
  EXPECT_NEAR(my, 0.0, 0.003);
  EXPECT_NEAR(std::sqrt(vy), 0.4 * 0.5, 0.004);
  EXPECT_LT(dx, 1e-12);
  EXPECT_LT(dt, 1e-12);
}

// --- behaviour: convergence, tracking, determinism, failures at speed ---------------------------

TEST_F(MclTest, ConvergesFromAnOffsetGuessOnAStaticCar) {
  MclConfig c;
  c.init_std_xy_m = 0.3;
  c.init_std_theta_rad = 0.15;
  auto mcl = make(c);
  Rng rng(21);
  const Pose2 truth{1.5, 4.5, kPi / 2 + 0.05};
  mcl.reset(Pose2{truth.x + 0.25, truth.y - 0.2, truth.theta + 0.12}, rng);
  const Pose2 still{0, 0, 0};
  for (int it = 0; it < 60; ++it) {
    mcl.predict(still, still, rng);
    (void)mcl.update(simulate_scan(*grid_, truth, *angles_, mcl.beam_indices(), 0.02, rng), rng);
  }
  const Pose2 e = mcl.estimate();
  EXPECT_LT(pos_err(e, truth), 0.05) << e.x << " " << e.y;
  EXPECT_LT(ang_err(e, truth), deg_to_rad(2.0)) << e.theta;
}

// A lap around the corridor loop: straight segments and quarter circles, speed v [m/s], lidar
// at 35 Hz. Odometry (what the car integrates from wheel speed and steering) sees the car-frame
// increment with longitudinal slip (scale error growing with speed and a random part) and
// misses the lateral side-slip that the true motion has in curves.
struct LapStats {
  double rms = 0.0;
  double max = 0.0;
  double final_err = 0.0;
};
LapStats drive_lap(const MonteCarloLocalizer& proto, const map::OccupancyGrid& g,
                   const Eigen::VectorXf& angles, double v, double slip, std::uint64_t seed) {
  MonteCarloLocalizer mcl = proto;
  Rng rng(seed);
  // Centreline of the loop corridor, clockwise start on the bottom straight heading +x.
  const double r = 1.0, dt = 1.0 / 35.0;
  Pose2 truth{2.5, 1.5, 0.0};
  Pose2 odom{0, 0, 0};
  mcl.reset(truth, rng);
  double s = 0.0, sse = 0.0, mx = 0.0;
  int n = 0;
  const double lap = 2 * (9.0 - 2 * r) + 2 * (6.0 - 2 * r) + 2 * kPi * r;
  while (s < lap) {
    // Curvature along the rounded rectangle (counter-clockwise): straight 7 m, quarter circle,
    // straight 4 m, quarter circle, ...
    const double seg[8] = {9.0 - 2 * r, kPi * r / 2, 6.0 - 2 * r, kPi * r / 2,
                           9.0 - 2 * r, kPi * r / 2, 6.0 - 2 * r, kPi * r / 2};
    double acc = 0.0, kappa = 0.0;
    for (int i = 0; i < 8; ++i) {
      if (s < acc + seg[i]) {
        kappa = (i % 2) ? 1.0 / r : 0.0;
        break;
      }
      acc += seg[i];
    }
    const double ds = v * dt, dth = kappa * ds;
    // True motion: side-slip velocity in curves grows with v^2 kappa.
    const double beta = std::clamp(slip * 0.01 * v * v * kappa, -0.3, 0.3);  // side-slip [rad]
    const double fx = ds * std::cos(beta), fy = ds * std::sin(beta);
    const Pose2 prev = truth;
    truth.x += fx * std::cos(prev.theta + dth / 2) - fy * std::sin(prev.theta + dth / 2);
    truth.y += fx * std::sin(prev.theta + dth / 2) + fy * std::cos(prev.theta + dth / 2);
    truth.theta = wrap_to_2pi(prev.theta + dth);
    // Odometry: longitudinal scale error (slip) and yaw-rate error, no lateral motion.
    const double scale = 1.0 + slip * (0.01 * v + 0.02 * rng.normal());
    const double oth = dth * (1.0 + slip * (0.01 * v + 0.03 * rng.normal()));
    const double ods = ds * scale;
    const Pose2 oprev = odom;
    odom.x += ods * std::cos(oprev.theta + oth / 2);
    odom.y += ods * std::sin(oprev.theta + oth / 2);
    odom.theta += oth;
    mcl.predict(oprev, odom, rng);
    (void)mcl.update(simulate_scan(g, truth, angles, mcl.beam_indices(), 0.02, rng), rng);
    const double e = pos_err(mcl.estimate(), truth);
    sse += e * e;
    mx = std::max(mx, e);
    ++n;
    s += ds;
  }
  return LapStats{std::sqrt(sse / n), mx, pos_err(mcl.estimate(), truth)};
}

TEST_F(MclTest, TracksAMovingCarWithRealisticOdometryNoise) {
  auto mcl = make(MclConfig{});
  const LapStats st = drive_lap(mcl, *grid_, *angles_, 2.0, 1.0, 77);
  EXPECT_LT(st.rms, 0.10) << "rms " << st.rms << " max " << st.max;
  EXPECT_LT(st.max, 0.30) << "rms " << st.rms << " max " << st.max;
}

TEST_F(MclTest, BitIdenticalForTheSameSeedAndAnyThreadCount) {
  auto run = [&](int threads) {
    omp_set_num_threads(threads);
    MclConfig c;
    c.use_openmp = true;
    auto mcl = make(c);
    Rng rng(derive_seed(99, 3));
    Pose2 truth{2.5, 1.5, 0.0}, odom{0, 0, 0};
    mcl.reset(Pose2{2.6, 1.4, 0.05}, rng);
    for (int i = 0; i < 25; ++i) {
      const Pose2 o = odom;
      odom.x += 0.06;
      truth.x += 0.057;
      mcl.predict(o, odom, rng);
      (void)mcl.update(simulate_scan(*grid_, truth, *angles_, mcl.beam_indices(), 0.02, rng), rng);
    }
    return mcl;
  };
  const int threads_before = omp_get_max_threads();
  const auto a = run(1), b = run(2), c = run(1);
  omp_set_num_threads(threads_before);
  ASSERT_EQ(a.particles().rows(), b.particles().rows());
  EXPECT_TRUE((a.particles().array() == b.particles().array()).all());
  EXPECT_TRUE((a.weights().array() == b.weights().array()).all());
  EXPECT_TRUE((a.particles().array() == c.particles().array()).all());
  EXPECT_EQ(a.estimate().x, b.estimate().x);
  EXPECT_EQ(a.estimate().theta, b.estimate().theta);
}

TEST_F(MclTest, ErrorGrowsWithSpeedAndOdometrySlip) {
  // Same filter, same map: only the driving conditions differ (speed [m/s], slip gain). Mean RMS
  // over seeds. Nothing is scripted: the error comes from odometry the motion model does not
  // cover and from larger steps between scans.
  auto mcl = make(MclConfig{});
  const double cond[3][2] = {{1.5, 0.5}, {3.0, 1.0}, {7.0, 3.0}};
  double rms[3] = {0, 0, 0}, mx[3] = {0, 0, 0};
  const int seeds = 4;
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < seeds; ++k) {
      const LapStats st = drive_lap(mcl, *grid_, *angles_, cond[c][0], cond[c][1], derive_seed(5, k));
      rms[c] += st.rms / seeds;
      mx[c] = std::max(mx[c], st.max);
    }
  for (int c = 0; c < 3; ++c)
    RecordProperty("rms_m_v" + std::to_string(cond[c][0]), std::to_string(rms[c]));
  EXPECT_LT(rms[0], 0.05) << "slow rms " << rms[0];
  EXPECT_GT(rms[1], 1.3 * rms[0]) << "slow " << rms[0] << " medium " << rms[1];
  EXPECT_GT(rms[2], 2.0 * rms[1]) << "medium " << rms[1] << " fast " << rms[2];
  EXPECT_GT(mx[2], 1.5 * mx[0]) << "slow max " << mx[0] << " fast max " << mx[2];
}

// The lab map with the lidar model the worlds use (map::Lidar, 1080 beams over 4.7 rad, 2 cm
// noise): a lap along the centreline at ~2 m/s with noisy odometry stays tracked.
TEST_F(MclTest, TracksALapOfTheLabMapWithTheWorldsLidar) {
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  F1OPE_REQUIRE_SHARED(csv, "maps/Infsaal3/Infsaal3_centerline.csv");
  auto grid = std::make_shared<const map::OccupancyGrid>(map::load_occupancy_grid(yaml));
  auto field = std::make_shared<const map::DistanceField>(map::compute_distance_field(*grid));
  map::LidarConfig lc;
  lc.num_beams = 1080;
  lc.angle_min_rad = -2.35;
  lc.angle_increment_rad = 4.7 / 1079.0;
  lc.max_range_m = 30.0;
  lc.range_noise_std_m = 0.02;
  const map::Lidar lidar(lc, grid, field);
  // One scan per call: a parallel region per scan only costs time on a shared machine.
  const int threads_before = omp_get_max_threads();
  omp_set_num_threads(1);
  std::ifstream in(csv);
  std::vector<double> xs, ys;
  std::string line;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    double x, y;
    char c;
    if (ss >> x >> c >> y) xs.push_back(x), ys.push_back(y);
  }
  ASSERT_GT(xs.size(), 100u);
  // Resample the centreline every ~6 cm (2 m/s at 35 Hz).
  std::vector<Pose2> path;
  double acc = 0.0;
  for (size_t i = 1; i + 1 < xs.size(); ++i) {
    acc += std::hypot(xs[i] - xs[i - 1], ys[i] - ys[i - 1]);
    if (acc < 0.057) continue;
    acc = 0.0;
    path.push_back(Pose2{xs[i], ys[i], wrap_to_2pi(std::atan2(ys[i + 1] - ys[i - 1], xs[i + 1] - xs[i - 1]))});
  }
  MonteCarloLocalizer mcl(MclConfig{}, grid, field, lc);
  Rng rng(404);
  mcl.reset(path[0], rng);
  PosesX pose(1, 3);
  RangesXf scan(1, lc.num_beams);
  Pose2 odom{0, 0, 0};
  double sse = 0.0, mx = 0.0;
  for (size_t k = 1; k < path.size(); ++k) {
    const Pose2 &a = path[k - 1], &b = path[k];
    // Odometry sees the car-frame increment with 3 % scale and 5 % yaw-rate noise.
    const double c = std::cos(a.theta), sn = std::sin(a.theta);
    const double fx = c * (b.x - a.x) + sn * (b.y - a.y), fy = -sn * (b.x - a.x) + c * (b.y - a.y);
    const double sc = 1.0 + 0.03 * rng.normal(), dth = wrap_to_pi(b.theta - a.theta) * (1.0 + 0.05 * rng.normal());
    const Pose2 o = odom;
    odom.x += sc * (fx * std::cos(o.theta) - fy * std::sin(o.theta));
    odom.y += sc * (fx * std::sin(o.theta) + fy * std::cos(o.theta));
    odom.theta += dth;
    mcl.predict(o, odom, rng);
    pose.row(0) << b.x, b.y, b.theta;
    lidar.scan_noisy(pose, derive_seed(404, k), scan);
    (void)mcl.update(scan.row(0).transpose(), rng);
    const double e = pos_err(mcl.estimate(), b);
    sse += e * e;
    mx = std::max(mx, e);
  }
  omp_set_num_threads(threads_before);
  const double rms = std::sqrt(sse / static_cast<double>(path.size() - 1));
  RecordProperty("lab_rms_m", std::to_string(rms));
  EXPECT_LT(rms, 0.08) << "rms " << rms << " max " << mx << " over " << path.size() << " scans";
  EXPECT_LT(mx, 0.30) << "rms " << rms << " max " << mx;
}

}  // namespace
}  // namespace f1ope::sim
