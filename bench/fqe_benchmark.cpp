// FQE training speed: full training steps per second (mini-batch gather, target-network forward,
// Bellman target / C51 projection, forward + loss + backward, AdamW, Polyak update) for FQE-L2
// and FQE-DD with the paper network (10 -> 4 x 256 -> 1 | 101, batch 256; the table-4.2 input), and the achieved
// FLOP rate as a fraction of plain Eigen GEMMs of exactly the same shapes measured in the same run.
//
// FLOPs per step (2 m n k per GEMM): online network forward (5 GEMMs), weight gradients (5),
// input gradients of the layers above the first (4), target network forward (5).
// Anchors (issue 7, this kind of machine, 2 threads): PyTorch CPU FQE-DD 127 steps/s as the
// thesis wrote it, 230 lean, FQE-L2 285. Target: FQE-DD >= 400 steps/s at 2 threads.
// BM_FqeNextActionSampling: one epoch of target-policy next-action sampling (see there).
#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <omp.h>

#include <chrono>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include "f1ope/core/rng.hpp"
#include "f1ope/nn/denormals.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/ope/fqe/f1tenth.hpp"
#include "f1ope/ope/fqe/fqe.hpp"

namespace {

using f1ope::nn::MatrixXf;
using f1ope::nn::MlpShape;
using f1ope::ope::fqe::Variant;
using Clock = std::chrono::steady_clock;

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// The default Q input (feature set table-4.2): 8 state features + 2 action features.
const int kStateDim = f1ope::ope::fqe::state_dim(f1ope::ope::fqe::FeatureSet::kTable42);
constexpr int kActionDim = 2, kBatch = 256, kChunkCols = 128, kN = 20000;

MlpShape shape_of(Variant v) { return MlpShape{kStateDim + kActionDim, {256, 256, 256, 256}, v == Variant::kL2 ? 1 : 101}; }

double flops_per_step(const MlpShape& s, int batch) {
  double f = 0.0;
  for (int l = 0; l < s.num_layers(); ++l) {
    const double mnk = 2.0 * s.layer_out(l) * s.layer_in(l) * batch;
    f += 2.0 * mnk;       // online forward + target forward
    f += mnk;             // dW
    if (l > 0) f += mnk;  // dX
  }
  return f;
}

MatrixXf random_matrix(int r, int c, std::uint64_t seed) {
  f1ope::Rng rng(seed);
  MatrixXf m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = static_cast<float>(rng.normal());
  return m;
}

std::map<std::pair<int, int>, double> g_gemm_gflops;  // (variant, threads) -> GFLOP/s

// Only the GEMMs of a step (same shapes, same chunking, single-threaded Eigen inside).
void BM_GemmSameShapes(benchmark::State& state) {
  const Variant v = static_cast<Variant>(state.range(0));
  const int nt = static_cast<int>(state.range(1));
  const MlpShape s = shape_of(v);
  Eigen::setNbThreads(1);
  const int L = s.num_layers(), nc = kBatch / kChunkCols;
  std::vector<MatrixXf> W;
  for (int l = 0; l < L; ++l) W.push_back(random_matrix(s.layer_out(l), s.layer_in(l), 10 + l));
  std::vector<std::vector<MatrixXf>> act(nc), dz(nc), dw(nc), dx(nc);
  for (int c = 0; c < nc; ++c)
    for (int l = 0; l < L; ++l) {
      act[c].push_back(random_matrix(s.layer_in(l), kChunkCols, 100 + l));
      dz[c].push_back(random_matrix(s.layer_out(l), kChunkCols, 200 + l));
      dw[c].push_back(MatrixXf(s.layer_out(l), s.layer_in(l)));
      dx[c].push_back(MatrixXf(s.layer_in(l), kChunkCols));
    }
  const auto t0 = Clock::now();
  for (auto _ : state) {
#pragma omp parallel for num_threads(nt) schedule(static)
    for (int c = 0; c < nc; ++c) {
      f1ope::nn::ScopedFlushDenormals ftz;
      MatrixXf out;
      for (int rep = 0; rep < 2; ++rep)  // online + target forward
        for (int l = 0; l < L; ++l) {
          out.resize(s.layer_out(l), kChunkCols);
          out.noalias() = W[l] * act[c][l];
          benchmark::DoNotOptimize(out.data());
        }
      for (int l = L - 1; l >= 0; --l) {
        dw[c][l].noalias() = dz[c][l] * act[c][l].transpose();
        if (l > 0) dx[c][l].noalias() = W[l].transpose() * dz[c][l];
      }
      benchmark::ClobberMemory();
    }
  }
  const double f = flops_per_step(s, kBatch);
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  g_gemm_gflops[{static_cast<int>(v), nt}] = f * 1e-9 * static_cast<double>(state.iterations()) / secs;
  state.counters["GFLOP/s"] = benchmark::Counter(f * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = nt;
}

// Full FQE training steps on a synthetic 20 000-transition set; range(0) = variant (0 L2, 1 DD),
// range(1) = threads. The next-action sampler (re-run every epoch = 79 steps) draws Gaussians.
void BM_FqeTrainStep(benchmark::State& state) {
  const Variant v = static_cast<Variant>(state.range(0));
  const int nt = static_cast<int>(state.range(1));
  omp_set_num_threads(nt);
  f1ope::ope::fqe::TransitionSet d;
  d.states = random_matrix(kStateDim, kN, 1);
  d.next_states = random_matrix(kStateDim, kN, 2);
  d.actions = random_matrix(kActionDim, kN, 3) * 0.1f;
  d.rewards = (random_matrix(1, kN, 4).transpose().array().abs() * 0.5f).matrix();
  d.mask = Eigen::VectorXf::Ones(kN);
  for (int i = 0; i < kN; i += 250) d.mask(i) = 0.0f;
  auto sampler = [](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
    for (Eigen::Index i = 0; i < out.cols(); ++i) {
      f1ope::Rng rng(f1ope::derive_seed(seed, static_cast<std::uint64_t>(i)));
      for (Eigen::Index k = 0; k < out.rows(); ++k) out(k, i) = static_cast<float>(0.1 * rng.normal());
    }
  };
  f1ope::ope::fqe::FqeOptions o;
  o.variant = v;
  o.num_threads = nt;
  o.num_steps = 1LL << 40;
  f1ope::ope::fqe::FqeTrainer tr(d, sampler, o, 1);
  for (int i = 0; i < 20; ++i) tr.train_step();  // warm-up (allocations)
  double loss = 0.0;
  const double cpu0 = process_cpu_seconds();
  const auto t0 = Clock::now();
  for (auto _ : state) loss = tr.train_step();
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  // CPU time per step and thread (includes OpenMP spin-waiting at the barriers).
  state.counters["cpu_ms/thread"] = 1e3 * (process_cpu_seconds() - cpu0) / static_cast<double>(state.iterations()) / nt;
  const double f = flops_per_step(shape_of(v), kBatch);
  const double gflops = f * 1e-9 * static_cast<double>(state.iterations()) / secs;
  const auto key = std::make_pair(static_cast<int>(v), nt);
  // Achieved FLOP rate / plain Eigen GEMMs of the same shapes (above 1 when the own kernels win).
  if (g_gemm_gflops.count(key)) state.counters["frac_of_gemm"] = gflops / g_gemm_gflops[key];
  state.counters["steps/s"] = benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["GFLOP/s"] = benchmark::Counter(f * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["loss"] = loss;
  state.counters["threads"] = nt;
}

// The C51 projection alone (101 atoms x batch 256), single thread.
void BM_C51Project(benchmark::State& state) {
  const f1ope::ope::fqe::Support sup;
  MatrixXf logits = random_matrix(101, kBatch, 5), p(101, kBatch), out(101, kBatch);
  f1ope::ope::fqe::softmax_columns(logits, p);
  const Eigen::VectorXf r = (random_matrix(kBatch, 1, 6).array().abs()).matrix();
  const Eigen::VectorXf disc = Eigen::VectorXf::Constant(kBatch, 0.99f);
  for (auto _ : state) {
    f1ope::ope::fqe::c51_project(p, r, disc, sup, out);
    benchmark::DoNotOptimize(out.data());
  }
}

// --- Next-action sampling of one FQE epoch (issue 7) -----------------------------------------
// N = 100 000 logged next states, FTG or Pure Pursuit target agent (synthetic 2200-point loop
// raceline, corridor-like scans). range(0) = agent (0 FTG, 1 PP), range(1) = path:
//   0 "old": per epoch Rng(derive_seed(seed, i)) per row + agent.sample(obs, rngs) (controller
//     re-run every epoch, as make_agent_sampler did before),
//   1 "new": the make_agent_sampler closure (draws from the PreparedActionDistribution built once),
//   2 "construct": make_agent_sampler itself (action_distribution + preparation; no ray cast),
//   3 "dist": StochasticAgent::sample(dist, rngs) from an ActionDistribution computed once
//     (no controller, but each draw recomputes its truncated normal's constants).
constexpr Eigen::Index kSampleN = 100000;

const f1ope::map::Raceline& loop_raceline() {
  static const f1ope::map::Raceline line = [] {
    f1ope::map::Raceline r;
    r.name = "raceline2";
    const int n = 2200;
    r.x.resize(n), r.y.resize(n), r.v.resize(n);
    for (int i = 0; i < n; ++i) {
      const double phi = -2 * 3.14159265358979323846 * i / n;
      r.x[i] = 5 + 4 * std::cos(phi);
      r.y[i] = 4 + 2.5 * std::sin(phi) + 0.5 * std::sin(3 * phi);
      r.v[i] = 3.0 + std::sin(phi);
    }
    return r;
  }();
  return line;
}

const f1ope::sim::ObservationBatch& sampling_obs() {
  static const f1ope::sim::ObservationBatch obs = [] {
    const auto& line = loop_raceline();
    f1ope::Rng rng(1);
    f1ope::sim::ObservationBatch o;
    o.resize(kSampleN);
    for (Eigen::Index i = 0; i < kSampleN; ++i) {
      const auto k = static_cast<Eigen::Index>(rng.uniform_index(static_cast<std::uint64_t>(line.size())));
      o.x[i] = line.x[k] + 0.3 * rng.normal();
      o.y[i] = line.y[k] + 0.3 * rng.normal();
      o.theta[i] = rng.uniform(0, 2 * 3.14159265358979323846);
      o.vx[i] = o.vy[i] = o.omega[i] = 0;
      o.prev_steer[i] = rng.uniform(-0.4, 0.4);
      o.prev_speed[i] = rng.uniform(0.5, 5.0);
      o.timestep[i] = static_cast<double>(i % 250);
      double v = rng.uniform();
      for (int j = 0; j < 54; ++j) {
        v = std::min(1.0, std::max(0.02, v + 0.2 * (rng.uniform() - 0.5)));
        o.scans(i, j) = static_cast<float>(v);
      }
    }
    return o;
  }();
  return obs;
}

// The default (table-4.2) action transform with identity statistics: the sampler's real work.
f1ope::ope::fqe::F1tenthFeatures sampling_features() {
  return {f1ope::ope::fqe::FeatureSet::kTable42, f1ope::nn::Normalizer::identity(8), f1ope::nn::Normalizer::identity(2)};
}

void BM_FqeNextActionSampling(benchmark::State& state) {
  const bool pp = state.range(0) == 1;
  const int path = static_cast<int>(state.range(1));
  const auto agent =
      pp ? f1ope::agents::make_agent(f1ope::agents::parse_agent_name("pure_pursuit2_0.6_1.0_raceline2_0.3_0.5"),
                                     [](const std::string&) -> const f1ope::map::Raceline& { return loop_raceline(); })
         : f1ope::agents::make_agent(
               f1ope::agents::parse_agent_name("StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5"));
  const f1ope::sim::ObservationBatch& obs = sampling_obs();
  const Eigen::Index n = obs.size();
  const f1ope::ope::fqe::ActionSampler sampler = f1ope::ope::fqe::make_agent_sampler(*agent, obs, sampling_features());
  f1ope::agents::ActionDistribution dist;
  agent->action_distribution(obs, &dist);
  MatrixXf out(2, n);
  std::uint64_t seed = 0;
  const double cpu0 = process_cpu_seconds();
  for (auto _ : state) {
    ++seed;
    if (path == 0) {
      std::vector<f1ope::Rng> rngs;
      rngs.reserve(static_cast<std::size_t>(n));
      for (Eigen::Index i = 0; i < n; ++i) rngs.emplace_back(f1ope::derive_seed(seed, static_cast<std::uint64_t>(i)));
      f1ope::sim::ActionsX delta(n, 2);
      agent->sample(obs, rngs.data(), &delta, nullptr);
      out = delta.transpose().cast<float>();
    } else if (path == 1) {
      sampler(seed, out);
    } else if (path == 2) {
      const f1ope::ope::fqe::ActionSampler s = f1ope::ope::fqe::make_agent_sampler(*agent, obs, sampling_features());
      benchmark::DoNotOptimize(&s);
    } else {
      std::vector<f1ope::Rng> rngs(static_cast<std::size_t>(n));
#pragma omp parallel for schedule(static)
      for (Eigen::Index i = 0; i < n; ++i)
        rngs[static_cast<std::size_t>(i)].reseed(f1ope::derive_seed(seed, static_cast<std::uint64_t>(i)));
      f1ope::sim::ActionsX delta(n, 2);
      f1ope::agents::StochasticAgent::sample(dist, rngs.data(), &delta, nullptr);
      out = delta.transpose().cast<float>();
    }
    benchmark::DoNotOptimize(out.data());
  }
  const int nt = omp_get_max_threads();
  state.counters["cpu_ms/thread"] = 1e3 * (process_cpu_seconds() - cpu0) / static_cast<double>(state.iterations()) / nt;
  state.counters["threads"] = nt;
  const char* const kPaths[] = {" old", " new", " construct", " dist"};
  state.SetLabel(std::string(pp ? "pure_pursuit" : "ftg") + kPaths[path]);
}

// Effective FQE-DD training speed over whole epochs (OpenMP default threads, paper network, batch 256) with
// N transitions: range(0) = N, range(1) = next-action sampler: 0 Gaussian noise (as
// BM_FqeTrainStep), 1 make_agent_sampler (FTG), 2 the old per-epoch controller path (FTG).
// Runs exactly two epochs after a warm-up epoch; sampler_ms/epoch and sampler_share = wall time
// inside the next-action sampler (robust to the machine's load, unlike steps/s).
void BM_FqeTrainEpochs(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const int which = static_cast<int>(state.range(1));
  const int nt = omp_get_max_threads();  // OMP_NUM_THREADS=1: one job worker of `--jobs 2`
  f1ope::ope::fqe::TransitionSet d;
  d.states = random_matrix(kStateDim, static_cast<int>(n), 1);
  d.next_states = random_matrix(kStateDim, static_cast<int>(n), 2);
  d.actions = random_matrix(kActionDim, static_cast<int>(n), 3) * 0.1f;
  d.rewards = (random_matrix(1, static_cast<int>(n), 4).transpose().array().abs() * 0.5f).matrix();
  d.mask = Eigen::VectorXf::Ones(n);
  for (Eigen::Index i = 0; i < n; i += 250) d.mask(i) = 0.0f;
  const auto agent = f1ope::agents::make_agent(
      f1ope::agents::parse_agent_name("StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5"));
  f1ope::sim::ObservationBatch obs = sampling_obs();
  if (obs.size() != n) obs = obs.select_rows([&] {
    std::vector<Eigen::Index> rows(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) rows[static_cast<std::size_t>(i)] = i % obs.size();
    return rows;
  }());
  f1ope::ope::fqe::ActionSampler sampler;
  if (which == 0) {
    sampler = [](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
      for (Eigen::Index i = 0; i < out.cols(); ++i) {
        f1ope::Rng rng(f1ope::derive_seed(seed, static_cast<std::uint64_t>(i)));
        for (Eigen::Index k = 0; k < out.rows(); ++k) out(k, i) = static_cast<float>(0.1 * rng.normal());
      }
    };
  } else if (which == 1) {
    sampler = f1ope::ope::fqe::make_agent_sampler(*agent, obs, sampling_features());
  } else {
    sampler = [&agent, &obs](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
      const Eigen::Index m = obs.size();
      std::vector<f1ope::Rng> rngs;
      rngs.reserve(static_cast<std::size_t>(m));
      for (Eigen::Index i = 0; i < m; ++i) rngs.emplace_back(f1ope::derive_seed(seed, static_cast<std::uint64_t>(i)));
      f1ope::sim::ActionsX delta(m, 2);
      agent->sample(obs, rngs.data(), &delta, nullptr);
      out = delta.transpose().cast<float>();
    };
  }
  double sampler_secs = 0.0;  // wall time inside the sampler (its share of the epoch)
  const auto timed = [&sampler, &sampler_secs](std::uint64_t seed, Eigen::Ref<MatrixXf> out) {
    const auto s0 = Clock::now();
    sampler(seed, out);
    sampler_secs += std::chrono::duration<double>(Clock::now() - s0).count();
  };
  f1ope::ope::fqe::FqeOptions o;
  o.variant = Variant::kDistributional;
  o.num_threads = nt;
  o.num_steps = 1LL << 40;
  f1ope::ope::fqe::FqeTrainer tr(d, timed, o, 1);
  const long long spe = tr.steps_per_epoch();
  tr.train(spe);  // warm-up epoch
  sampler_secs = 0.0;
  const double cpu0 = process_cpu_seconds();
  const auto t0 = Clock::now();
  for (auto _ : state) tr.train(2 * spe);
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  const double steps = 2.0 * static_cast<double>(spe) * static_cast<double>(state.iterations());
  state.counters["steps/s"] = steps / secs;
  state.counters["cpu_ms/step/thread"] = 1e3 * (process_cpu_seconds() - cpu0) / steps / nt;
  state.counters["sampler_ms/epoch"] = 1e3 * sampler_secs / (2.0 * static_cast<double>(state.iterations()));
  state.counters["sampler_share"] = sampler_secs / secs;
  state.counters["threads"] = nt;
  state.SetLabel(which == 0 ? "gaussian" : which == 1 ? "agent new" : "agent old");
}

}  // namespace

BENCHMARK(BM_C51Project)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GemmSameShapes)->ArgsProduct({{0, 1}, {1, 2}})->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FqeTrainStep)
    ->ArgsProduct({{0, 1}, {1, 2}})
    ->Iterations(300)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

BENCHMARK(BM_FqeTrainEpochs)
    ->Args({100000, 0})
    ->Args({100000, 1})
    ->Args({100000, 2})
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FqeNextActionSampling)
    ->ArgsProduct({{0, 1}, {0, 3, 1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
