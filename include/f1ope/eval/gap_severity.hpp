// Sim-to-real gap figures of the benchmark report (issue 20; thesis §5.2.1, Figs. 5.5/5.6) and the
// "estimator quality vs gap severity" report of a benchmark over several worlds.
//
// The thesis explains the Simulation baseline's bad ranking with two agent groups (§5.2.1):
// short-lookahead Pure Pursuit (lookahead < 0.5 m), which oscillates and crashes on the real car
// but not in the simulator (Simulation overestimates it, above the diagonal of Fig. 5.5), and fast
// Follow-the-Gap, which crashes sooner in the simulator than on the real car (below the diagonal).
// The groups are read from the agents' parameters only to highlight them in the figures; the
// worlds never see them (the gap comes from the physics, docs/worlds.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/episode.hpp"
#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/plots.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/sim/world_config.hpp"

namespace f1ope::eval {

enum class GapGroup { kOther = 0, kShortLookaheadPp, kFastFtg };
constexpr double kShortLookaheadM = 0.5;            ///< §5.2.1: PP lookahead below this [m]
constexpr double kFastFtgSpeedCoefficientM = 10.0;  ///< Eq. 3.6 speed coefficient k below this [m]

/// Group of an agent: PP with lookahead < kShortLookaheadM; FTG with k < kFastFtgSpeedCoefficientM
/// (Eq. 3.6: v = free distance / k, so a small k drives fast; the evaluation set's 5-8 m agents);
/// else kOther.
GapGroup gap_group(const agents::AgentSpec& spec);
/// gap_group of a thesis-style agent name; kOther for a name that does not parse.
GapGroup gap_group_of_name(const std::string& agent_name);
/// "short-lookahead PP", "fast FTG", "other".
std::string gap_group_label(GapGroup g);
/// Marker colours: short-lookahead PP orange, fast FTG green, other grey.
map::Bgr gap_group_color(GapGroup g);

/// Fig. 5.5: per reward one panel of the Simulation baseline's estimate against the ground truth,
/// points coloured by gap_group (FTG agents as squares). `rewards` without a Simulation cell or a
/// ground-truth column are skipped. Throws the ground-truth reader's errors.
std::vector<ScatterPanel> simulation_gap_panels(const std::vector<CellResult>& cells, const std::vector<std::string>& rewards,
                                                const std::filesystem::path& ground_truth, const data::Dataset& eval);

/// Fig. 5.6: one agent driven from the same start point with the same seed in the idealised
/// simulator and in the emulated car (data::run_episode: same approach/hold protocol).
struct GapRollout {
  std::string agent;
  GapGroup group = GapGroup::kOther;
  int start = 0;
  std::uint64_t seed = 0;
  data::EpisodeLog sim, real;
};
GapRollout gap_rollout(const sim::WorldConfig& sim_world, const sim::WorldConfig& real_world,
                       const std::shared_ptr<const map::TrackMap>& track, const std::string& agent, int start,
                       std::uint64_t seed);
/// The first evaluation agent of each of the two groups (in dataset order); empty strings when a
/// group has no evaluation agent. [0]: short-lookahead PP, [1]: fast FTG.
std::vector<std::string> gap_group_examples(const data::Dataset& eval);
/// The true paths of both rollouts on the map (sim blue, real red, a black dot where an episode
/// terminated), side by side for several rollouts.
Image8 render_gap_rollouts(const std::vector<GapRollout>& rollouts, const map::TrackMap& track, int scale = 3);

/// One world's benchmark result.
struct WorldResult {
  std::string world;  ///< world YAML path
  std::string name;   ///< its stem (the sub-directory under <out>/worlds/)
  std::vector<CellResult> cells;
  data::Composition train, eval;
};
/// Per reward a table | Family | <world> ... | of the best method's SRC of each family per world
/// (cross_family_table_markdown's choice of method), plus the datasets' termination rates.
std::string gap_severity_markdown(const std::vector<WorldResult>& worlds);
/// The one plot: one group per (reward, world), one bar per family (best method's SRC).
BarChart gap_severity_chart(const std::vector<WorldResult>& worlds);
/// Writes <dir>/gap_severity.json, gap_severity.png and report.md (linking each world's report
/// under worlds/<name>/report.md) atomically; returns the PNG path.
std::filesystem::path write_gap_severity_report(const std::filesystem::path& dir,
                                                const std::vector<WorldResult>& worlds, const BenchmarkConfig& cfg);

}  // namespace f1ope::eval
