// Speed of the vehicle model and of the worlds (one 20 Hz agent step = observe + step).
// Run: build/<dir>/bench/sim_benchmark [--benchmark_repetitions=5 --benchmark_report_aggregates_only=true]
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <memory>

#include "f1ope/core/math.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/sim/vehicle.hpp"
#include "f1ope/sim/world.hpp"
#include "f1ope/sim/world_config.hpp"

using namespace f1ope;

namespace {

// Ring corridor 1.4..2.8 m (as in tests/sim/world_test.cpp).
std::shared_ptr<const map::TrackMap> ring() {
  static std::shared_ptr<const map::TrackMap> tm = [] {
    auto g = std::make_shared<map::OccupancyGrid>();
    g->geometry.width = g->geometry.height = 140;
    g->geometry.resolution = 0.05;
    g->cells.resize(140 * 140);
    for (int r = 0; r < 140; ++r)
      for (int c = 0; c < 140; ++c) {
        double x, y;
        g->geometry.cell_to_world(c, r, &x, &y);
        const double d = std::hypot(x - 3.5, y - 3.5);
        g->cells[static_cast<size_t>(g->geometry.index(c, r))] =
            (d >= 1.4 && d <= 2.8) ? map::Occupancy::kFree : map::Occupancy::kOccupied;
      }
    auto t = std::make_shared<map::TrackMap>();
    t->dist = std::make_shared<map::DistanceField>(map::compute_distance_field(*g));
    t->grid = g;
    Eigen::VectorXd x(200), y(200);
    for (int i = 0; i < 200; ++i) {
      x[i] = 3.5 + 2.1 * std::cos(-kTwoPi * i / 200);
      y[i] = 3.5 + 2.1 * std::sin(-kTwoPi * i / 200);
    }
    t->track = map::Track::from_points(x, y);
    return std::shared_ptr<const map::TrackMap>(t);
  }();
  return tm;
}

void BM_VehicleStep(benchmark::State& state) {
  sim::Vehicle car(sim::VehicleParams{}, state.range(0) ? sim::TyreModel::kPacejka : sim::TyreModel::kLinear);
  car.reset(0, 0, 0, 2.0);
  double steer = 0.1;
  for (auto _ : state) {
    car.step(steer, 2.0, 0.01);
    steer = -steer;
    benchmark::DoNotOptimize(car.state());
  }
}
BENCHMARK(BM_VehicleStep)->Arg(0)->Arg(1)->ArgNames({"pacejka"});

void BM_WorldAgentStep(benchmark::State& state) {
  const std::filesystem::path root(F1OPE_SOURCE_DIR);
  sim::WorldConfig cfg = sim::load_world_config(root / (state.range(0) == 0 ? "worlds/sim.yaml" : "worlds/real.yaml"));
  if (state.range(0) == 1) cfg.localization.model = sim::LocalizationConfig::Model::kNoise;
  auto w = sim::make_world(cfg, ring());
  sim::ObservationBatch ob;
  ob.resize(1);
  int t = 0;
  for (auto _ : state) {
    if (t % 200 == 0) w->reset({3.5 + 2.1, 3.5, -kPi / 2}, 1.0, static_cast<std::uint64_t>(t));
    w->observe(ob, 0);
    // Steer along the ring: constant curvature for r = 2.1 m, clockwise.
    w->step(-std::atan(0.33 / 2.1), 1.5);
    ++t;
  }
  state.SetItemsProcessed(state.iterations());
}
// 0 = sim, 1 = real with the noise localisation, 2 = real with the particle filter.
BENCHMARK(BM_WorldAgentStep)->Arg(0)->Arg(1)->Arg(2)->ArgNames({"world"})->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
