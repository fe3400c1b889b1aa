#include "f1ope/eval/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <omp.h>
#include <sstream>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/provenance.hpp"
#include "f1ope/core/version.hpp"
#include "f1ope/data/dataset_map.hpp"
#include "f1ope/data/protocol.hpp"
#include "f1ope/data/render.hpp"
#include "f1ope/eval/gap_severity.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/nn/cpu_dispatch.hpp"
#include "f1ope/ope/is/estimators.hpp"
#include "f1ope/ope/trajectory_batch.hpp"
#include "f1ope/sim/world_config.hpp"
#include "methods_internal.hpp"

namespace f1ope::eval {

namespace {

using ojson = nlohmann::ordered_json;

std::string fixed3(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, std::fabs(v) >= 1e6 ? "%.3e" : "%.3f", v);
  return buf;
}
std::string fmt17(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

// Where the results came from (core/provenance.hpp): code, build, kernel path, machine, run.
ojson provenance_json(const ojson& config) {
  const BuildInfo& b = build_info();
  ojson p;
  p["f1ope_version"] = b.version;
  p["commit"] = b.commit;
  p["source_hash"] = b.source_hash;
  p["build_type"] = b.build_type;
  p["compiler"] = b.compiler;
  p["flags"] = b.flags;
  p["simd_path"] = nn::kernel_path();
  p["cpu_model"] = cpu_model();
  p["threads"] = omp_get_max_threads();
  p["date_utc"] = utc_timestamp();
  p["command_line"] = command_line();
  p["config_hash"] = cache_key({config.dump()});  // the effective profile (after --set overrides)
  return p;
}

// First line of results.csv: the provenance that does not change between reruns of one build on
// one machine (no date, no thread count), so two runs' files stay byte-comparable.
std::string provenance_csv_comment(const ojson& p) {
  return "# f1ope " + p["f1ope_version"].get<std::string>() + " commit " + p["commit"].get<std::string>() +
         " build " + p["build_type"].get<std::string>() + " simd " + p["simd_path"].get<std::string>() + " cpu " +
         p["cpu_model"].get<std::string>() + "\n";
}

ojson mean_std_json(const MeanStd& v) {
  return {{"mean", v.n ? ojson(v.mean) : ojson(nullptr)}, {"std", v.n ? ojson(v.std) : ojson(nullptr)}, {"n", v.n}};
}

// Rounded text of a value as shown in tables (bold compares these).
std::string shown(const MeanStd& v) { return v.n ? fixed3(v.mean) : std::string(); }

// Index of the best defined value (-1 if none); ties -> first.
int best_index(const std::vector<const CellResult*>& cells, Metric m) {
  int best = -1;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const MeanStd& v = metric_value(*cells[i], m);
    if (v.n == 0 || std::isnan(v.mean)) continue;
    if (best < 0) {
      best = static_cast<int>(i);
      continue;
    }
    const double b = metric_value(*cells[static_cast<std::size_t>(best)], m).mean;
    if (higher_is_better(m) ? v.mean > b : v.mean < b) best = static_cast<int>(i);
  }
  return best;
}

constexpr Metric kMetrics[3] = {Metric::kSrc, Metric::kRegret, Metric::kMae};

int scored_seeds(const CellResult& c) {
  int n = 0;
  for (const auto& r : c.runs) n += r.has_value();
  return n;
}

}  // namespace

std::string format_mean_std(const MeanStd& v) {
  if (v.n == 0) return "n/a";
  return fixed3(v.mean) + " ± " + fixed3(v.std);
}

std::string metric_label(Metric m) {
  return m == Metric::kSrc ? "SRC" : m == Metric::kRegret ? "R@1" : "MAE";
}
std::string metric_key(Metric m) { return m == Metric::kSrc ? "src" : m == Metric::kRegret ? "r1" : "mae"; }
const MeanStd& metric_value(const CellResult& c, Metric m) {
  return m == Metric::kSrc ? c.summary.spearman : m == Metric::kRegret ? c.summary.regret_at_1 : c.summary.mae;
}
bool higher_is_better(Metric m) { return m == Metric::kSrc; }

std::vector<const CellResult*> reward_cells(const std::vector<CellResult>& all, const std::string& reward) {
  std::vector<std::string> methods;
  for (const auto& c : all)
    if (c.reward == reward) methods.push_back(c.method);
  std::vector<const CellResult*> out;
  for (const auto& m : report_method_order(methods))
    for (const auto& c : all)
      if (c.reward == reward && c.method == m) {
        out.push_back(&c);
        break;
      }
  return out;
}

std::vector<std::string> report_rewards(const std::vector<CellResult>& cells) {
  std::vector<std::string> rewards;
  for (const auto& c : cells)
    if (std::find(rewards.begin(), rewards.end(), c.reward) == rewards.end()) rewards.push_back(c.reward);
  return rewards;
}

std::vector<Family> report_families(const std::vector<CellResult>& cells) {
  bool present[kNumFamilies] = {};
  for (const auto& c : cells) present[static_cast<int>(family_of(c.method))] = true;
  std::vector<Family> out;
  for (int f = 0; f < kNumFamilies; ++f)
    if (present[f]) out.push_back(static_cast<Family>(f));
  return out;
}

const CellResult* best_of_family(const std::vector<CellResult>& all, const std::string& reward, Family family,
                                 Metric m) {
  std::vector<const CellResult*> cells;
  for (const CellResult* c : reward_cells(all, reward))
    if (family_of(c->method) == family) cells.push_back(c);
  const int b = best_index(cells, m);
  return b < 0 ? nullptr : cells[static_cast<std::size_t>(b)];
}

std::string reward_table_markdown(const std::vector<CellResult>& all, const std::string& reward) {
  const std::vector<const CellResult*> cells = reward_cells(all, reward);
  // Best per column (§5.1): max SRC, min R@1, min MAE; compared on the 3-decimal rounded means so
  // that bold matches what the table shows (all equal ones bold).
  std::string best_text[3];
  for (int k = 0; k < 3; ++k) {
    const int b = best_index(cells, kMetrics[k]);
    if (b >= 0) best_text[k] = shown(metric_value(*cells[static_cast<std::size_t>(b)], kMetrics[k]));
  }
  std::ostringstream os;
  os << "| Family | Method | SRC ↑ | R@1 ↓ | MAE ↓ | seeds |\n|---|---|---|---|---|---|\n";
  int prev_family = -1;
  for (const CellResult* c : cells) {
    const int fam = static_cast<int>(family_of(c->method));
    os << "| " << (fam != prev_family ? family_name(static_cast<Family>(fam)) : "") << " | "
       << method_display_name(c->method);
    prev_family = fam;
    for (int k = 0; k < 3; ++k) {
      const MeanStd& v = metric_value(*c, kMetrics[k]);
      const std::string s = format_mean_std(v);
      const bool bold = v.n > 0 && !best_text[k].empty() && shown(v) == best_text[k];
      os << " | " << (bold ? "**" + s + "**" : s);
    }
    const int scored = scored_seeds(*c);
    os << " | " << scored;
    if (scored != static_cast<int>(c->seeds.size()))
      os << " of " << c->seeds.size() << " (not scorable: see results.json)";
    os << " |\n";
  }
  return os.str();
}

std::string summary_table_markdown(const std::vector<CellResult>& cells) {
  const std::vector<std::string> rewards = report_rewards(cells);
  std::vector<std::string> methods;
  for (const auto& c : cells) methods.push_back(c.method);
  auto fixed2 = [](const MeanStd& v) {
    if (v.n == 0) return std::string("n/a");
    char buf[64];
    std::snprintf(buf, sizeof buf, std::fabs(v.mean) >= 1e6 ? "%.1e" : "%.2f", v.mean);
    return std::string(buf);
  };
  std::ostringstream os;
  os << "| Method |";
  for (const auto& r : rewards) os << ' ' << r << " SRC / R@1 / MAE |";
  os << "\n|---|";
  for (std::size_t i = 0; i < rewards.size(); ++i) os << "---|";
  os << '\n';
  for (const auto& m : report_method_order(methods)) {
    os << "| " << method_display_name(m) << " |";
    for (const auto& r : rewards) {
      const auto it = std::find_if(cells.begin(), cells.end(),
                                   [&](const CellResult& c) { return c.method == m && c.reward == r; });
      if (it == cells.end()) {
        os << " |";
        continue;
      }
      os << ' ' << fixed2(it->summary.spearman) << " / " << fixed2(it->summary.regret_at_1) << " / "
         << fixed2(it->summary.mae) << " |";
    }
    os << '\n';
  }
  return os.str();
}

std::string cross_family_table_markdown(const std::vector<CellResult>& cells, Metric m) {
  const std::vector<std::string> rewards = report_rewards(cells);
  const std::vector<Family> fams = report_families(cells);
  std::ostringstream os;
  os << "| Family |";
  for (const auto& r : rewards) os << ' ' << r << " |";
  os << "\n|---|";
  for (std::size_t i = 0; i < rewards.size(); ++i) os << "---|";
  os << '\n';
  // Best text per reward over the families' bests.
  std::vector<std::string> best(rewards.size());
  for (std::size_t r = 0; r < rewards.size(); ++r) {
    std::vector<const CellResult*> bests;
    for (Family f : fams)
      if (const CellResult* c = best_of_family(cells, rewards[r], f, m)) bests.push_back(c);
    const int b = best_index(bests, m);
    if (b >= 0) best[r] = shown(metric_value(*bests[static_cast<std::size_t>(b)], m));
  }
  for (Family f : fams) {
    os << "| " << family_name(f) << " |";
    for (std::size_t r = 0; r < rewards.size(); ++r) {
      const CellResult* c = best_of_family(cells, rewards[r], f, m);
      if (!c) {
        os << " n/a |";
        continue;
      }
      const MeanStd& v = metric_value(*c, m);
      const std::string s = method_display_name(c->method) + " " + format_mean_std(v);
      os << ' ' << (shown(v) == best[r] ? "**" + s + "**" : s) << " |";
    }
    os << '\n';
  }
  return os.str();
}

BarChart metric_bar_chart(const std::vector<CellResult>& all, const std::string& reward, Metric m) {
  BarChart chart;
  chart.title = metric_label(m) + (higher_is_better(m) ? " (higher is better)" : " (lower is better)") +
                " per method, reward " + reward;
  chart.y_label = metric_label(m) + ", mean +- std over seeds";
  chart.src_axis = m == Metric::kSrc;
  for (const CellResult* c : reward_cells(all, reward)) {
    const Family f = family_of(c->method);
    if (chart.groups.empty() || chart.groups.back().label != family_name(f)) chart.groups.push_back({family_name(f), {}});
    chart.groups.back().bars.push_back({method_display_name(c->method), metric_value(*c, m), family_color(f)});
  }
  return chart;
}

BarChart cross_family_bar_chart(const std::vector<CellResult>& cells, Metric m) {
  BarChart chart;
  chart.title = metric_label(m) + " of the best method of each family, per reward";
  chart.y_label = metric_label(m) + ", mean +- std over seeds";
  chart.src_axis = m == Metric::kSrc;
  const std::vector<Family> fams = report_families(cells);
  for (Family f : fams) chart.legend.push_back({family_name(f), family_color(f)});
  for (const auto& r : report_rewards(cells)) {
    BarGroup g{r, {}};
    for (Family f : fams)
      if (const CellResult* c = best_of_family(cells, r, f, m))
        g.bars.push_back({method_display_name(c->method), metric_value(*c, m), family_color(f)});
    chart.groups.push_back(std::move(g));
  }
  return chart;
}

std::vector<ScatterPanel> scatter_panels(const std::vector<CellResult>& cells, const std::string& reward,
                                         const std::vector<std::pair<std::string, double>>& truth,
                                         const data::Dataset* eval) {
  std::vector<ScatterPanel> out;
  for (Family f : report_families(cells)) {
    const CellResult* c = best_of_family(cells, reward, f, Metric::kSrc);
    if (!c) continue;
    ScatterPanel p;
    p.title = method_display_name(c->method) + " (SRC " + fixed3(c->summary.spearman.mean) + ")";
    p.color = family_color(f);
    for (const auto& [agent, v] : truth) {
      double sum = 0.0;
      int n = 0;
      bool present = false;
      for (const auto& file : c->estimates)
        for (const auto& e : file.agents)
          if (e.agent == agent) {
            present = true;
            if (std::isfinite(e.mean)) {
              sum += e.mean;
              ++n;
            }
          }
      if (!present) continue;
      if (n == 0) {
        ++p.n_left_out;
        continue;
      }
      p.truth.push_back(v);
      p.estimate.push_back(sum / n);
      p.agents.push_back(agent);
      const int ai = eval ? eval->agent_index(agent) : -1;
      p.square.push_back(ai >= 0 && eval->agents[static_cast<std::size_t>(ai)].family == "FTG");
    }
    out.push_back(std::move(p));
  }
  return out;
}

std::string default_ratio_target(const data::Dataset& eval) {
  const std::vector<std::string> names = eval.agent_names(data::AgentRole::kEval);
  for (const auto& n : names) {
    const int i = eval.agent_index(n);
    if (i >= 0 && eval.agents[static_cast<std::size_t>(i)].family == "PP") return n;
  }
  return names.empty() ? std::string() : names.front();
}

std::vector<RatioCurve> cumulative_is_ratio_curves(const BenchmarkInputs& in, const BenchmarkConfig& cfg,
                                                   const std::string& target) {
  Job job;
  job.method = "is";
  job.reward = "progress";
  job.target = target;
  const std::vector<TargetInputs> t = prepare_targets(in, cfg, job);
  const Eigen::Index n = in.train.num_trajectories();
  Eigen::VectorXi lengths(n);
  for (Eigen::Index i = 0; i < n; ++i)
    lengths(i) = static_cast<int>(in.train.trajectories[static_cast<std::size_t>(i)].length);
  const Eigen::VectorXd zero_rewards = Eigen::VectorXd::Zero(in.train.num_rows());
  const ope::TrajectoryBatch b =
      ope::build_trajectory_batch(t.front().target_log_prob, in.train.log_probs, zero_rewards, lengths, cfg.gamma);
  const Eigen::MatrixXd c = ope::is::cumulative_log_ratio(b);  // Eq. 2.10 in log space
  std::vector<RatioCurve> out;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto v = in.train.trajectory(i);
    RatioCurve r;
    r.log10_ratio = c.row(i).head(b.termination_index(i) + 1).transpose() / std::log(10.0);
    r.terminated = v.terminal();
    r.color = data::agent_color(static_cast<std::size_t>(v.info.agent_id));
    out.push_back(std::move(r));
  }
  return out;
}

Image8 render_src_bar_chart(const std::vector<CellResult>& cells, const std::string& reward) {
  return render_bar_chart(metric_bar_chart(cells, reward, Metric::kSrc));
}

void write_src_bar_chart(const std::filesystem::path& png, const std::vector<CellResult>& cells,
                         const std::string& reward) {
  write_png(png, render_src_bar_chart(cells, reward));
}

namespace {

std::string composition_markdown(const data::Composition& tr, const data::Composition& ev) {
  std::ostringstream os;
  auto row = [&](const char* name, long long a, long long b) {
    os << "| " << name << " | " << a << " | " << b << " | " << a + b << " |\n";
  };
  os << "|  | Training | Evaluation | Total |\n|---|---:|---:|---:|\n";
  row("Nr. Agents", tr.agents, ev.agents);
  row("FTG", tr.ftg, ev.ftg);
  row("PP", tr.pp, ev.pp);
  row("Nr. Trajectories", tr.trajectories, ev.trajectories);
  row("Nr. Terminations", tr.terminations, ev.terminations);
  row("Nr. Transitions", tr.transitions, ev.transitions);
  return os.str();
}

}  // namespace

ReportFiles write_report(const std::filesystem::path& dir, const std::vector<CellResult>& cells,
                         const BenchmarkConfig& cfg, const BenchmarkInputs& in) {
  const std::vector<std::string> rewards = report_rewards(cells);

  ojson config;
  config["profile"] = cfg.profile;
  config["methods"] = cfg.methods;
  config["rewards"] = cfg.rewards;
  config["seeds"] = cfg.seeds;
  config["target"] = cfg.target;
  config["gamma"] = cfg.gamma;
  config["variant"] = cfg.variant;
  config["radius"] = cfg.radius;
  config["min_group"] = cfg.min_group;
  config["group_fallback"] = cfg.group_fallback;
  config["t_start"] = cfg.t_start;
  config["bootstrap"] = cfg.bootstrap;
  config["split_targets"] = cfg.split_targets;
  config["world"] = cfg.world;
  if (!cfg.worlds.empty()) config["worlds"] = cfg.worlds;
  config["map"] = cfg.map;
  config["dataset_seed"] = cfg.dataset_seed;
  config["dataset_scale"] = cfg.dataset_scale;
  config["params"] = ojson::object();
  for (const auto& [k, v] : cfg.params) config["params"][k] = v;

  ojson j;
  j["format"] = "f1ope.benchmark.results.v1";
  j["f1ope_version"] = version();
  j["provenance"] = provenance_json(config);
  j["config"] = config;
  j["data"] = {{"train", in.train_path.string()},
               {"eval", in.eval_path.string()},
               {"ground_truth", in.ground_truth_path.string()},
               {"hash", in.data_hash}};
  j["composition"] = ojson::parse(data::composition_table_json(in.train.composition(), in.eval.composition()));
  ojson res = ojson::array();
  std::ostringstream csv;
  csv << provenance_csv_comment(j["provenance"]) << "method,reward,metric,mean,std,n\n";
  for (const auto& c : cells) {
    ojson e;
    e["method"] = c.method;
    e["reward"] = c.reward;
    e["spearman"] = mean_std_json(c.summary.spearman);
    e["regret_at_1"] = mean_std_json(c.summary.regret_at_1);
    e["mae"] = mean_std_json(c.summary.mae);
    ojson per = ojson::array();
    for (std::size_t s = 0; s < c.seeds.size(); ++s) {
      ojson r;
      r["seed"] = c.seeds[s];
      if (const auto& m = c.runs[s]) {
        r["spearman"] = m->spearman ? ojson(*m->spearman) : ojson(nullptr);
        r["regret_at_1"] = m->regret_at_1;
        r["mae"] = m->mae;
        r["n_agents"] = m->n_agents;
      } else {
        r["error"] = c.errors[s];
      }
      ojson est = ojson::object();
      for (const auto& a : c.estimates[s].agents)
        est[a.agent] = {{"mean", std::isfinite(a.mean) ? ojson(a.mean) : ojson(nullptr)},
                        {"std", a.std},
                        {"status", a.status}};
      r["estimates"] = est;
      per.push_back(r);
    }
    e["per_seed"] = per;
    res.push_back(e);
    const std::pair<const char*, const MeanStd*> ms[3] = {
        {"spearman", &c.summary.spearman}, {"regret_at_1", &c.summary.regret_at_1}, {"mae", &c.summary.mae}};
    for (const auto& [name, v] : ms)
      csv << c.method << ',' << c.reward << ',' << name << ',' << (v->n ? fmt17(v->mean) : "") << ','
          << (v->n ? fmt17(v->std) : "") << ',' << v->n << '\n';
  }
  j["results"] = res;

  // PNGs first, report.md last: it only links files that exist.
  ReportFiles files;
  auto png = [&](const std::string& name, const Image8& img) {
    write_png(dir / name, img);
    files.pngs.push_back(dir / name);
  };
  auto image_link = [&](const std::string& alt, const std::string& name) {
    const bool written =
        std::find(files.pngs.begin(), files.pngs.end(), dir / name) != files.pngs.end();
    return written ? "![" + alt + "](" + name + ")\n\n" : std::string();
  };
  for (const auto& r : rewards) {
    for (Metric m : kMetrics)
      png(metric_key(m) + "_" + r + ".png", render_bar_chart(metric_bar_chart(cells, r, m)));
    try {
      const auto truth = read_ground_truth(in.ground_truth_path, r);
      png("scatter_" + r + ".png",
          render_scatter(scatter_panels(cells, r, truth, &in.eval),
                         "Estimate vs ground truth, reward " + r +
                             " (best-SRC method per family; discs: PP, squares: FTG; red: y = x)"));
    } catch (const Error& e) {
      files.notes.push_back("scatter_" + r + ".png not drawn: " + std::string(e.what()));
    }
  }
  for (Metric m : kMetrics) png("family_" + metric_key(m) + ".png", render_bar_chart(cross_family_bar_chart(cells, m)));
  // §5.2.1: the Simulation baseline against the ground truth with the two gap groups (Fig. 5.5),
  // and one agent of each group driven in both worlds from the same start (Fig. 5.6).
  std::vector<GapRollout> gap_rollouts;
  try {
    const std::vector<ScatterPanel> gap = simulation_gap_panels(cells, rewards, in.ground_truth_path, in.eval);
    if (!gap.empty())
      png("simulation_gap.png",
          render_scatter(gap, "Simulation estimate vs ground truth (Fig. 5.5): orange short-lookahead PP, green fast "
                              "FTG (squares: FTG), grey others; red: y = x"));
  } catch (const Error& e) {
    files.notes.push_back("simulation_gap.png not drawn: " + std::string(e.what()));
  }
  try {
    const sim::WorldConfig real = sim::parse_world_config(in.eval.meta.world_yaml, "eval.h5 world_yaml");
    if (real.type != sim::WorldType::kReal)
      F1OPE_THROW(ConfigError, "eval.E1800", "the evaluation data was collected in a '", sim::to_string(real.type),
                  "' world, not an emulated real car");
    const std::string sim_path = detail::param_string(cfg, "sim_world", "");
    const sim::WorldConfig simw = sim_path.empty() ? sim::WorldConfig{} : sim::load_world_config(sim_path);
    const auto track = detail::benchmark_track(in);
    for (const auto& agent : gap_group_examples(in.eval))
      if (!agent.empty()) gap_rollouts.push_back(gap_rollout(simw, real, track, agent, 0, cfg.dataset_seed));
    if (gap_rollouts.empty())
      F1OPE_THROW(ConfigError, "eval.E1801", "no evaluation agent is a short-lookahead PP or a fast FTG agent");
    png("gap_rollouts.png", render_gap_rollouts(gap_rollouts, *track));
  } catch (const Error& e) {
    files.notes.push_back("gap_rollouts.png not drawn: " + std::string(e.what()));
  }
  const std::string ratio_target = default_ratio_target(in.eval);
  std::size_t n_curves = 0;
  if (ratio_target.empty()) {
    files.notes.push_back("is_ratios.png not drawn: the evaluation dataset has no eval agent");
  } else {
    try {
      const std::vector<RatioCurve> curves = cumulative_is_ratio_curves(in, cfg, ratio_target);
      n_curves = curves.size();
      png("is_ratios.png", render_ratio_plot(curves, "Cumulative IS ratios p_0:t of the training trajectories\ntarget " +
                                                         ratio_target));
    } catch (const Error& e) {
      files.notes.push_back("is_ratios.png not drawn: " + std::string(e.what()));
    }
  }
  data::TrajectoryRender traj;
  {
    const std::string map_path = !in.map_path.empty() ? in.map_path : in.eval.meta.map_path;
    try {
      if (map_path.empty()) F1OPE_THROW(ConfigError, "eval.E1605", "no map: the eval dataset names none");
      const auto track = data::load_dataset_map(in.eval.meta, map_path, "report (trajectories plot)");
      const map::TrackMap& tm = *track;
      data::TrajectoryRenderOptions opt;
      opt.scale = 3;
      traj = data::render_trajectories({&in.train, &in.eval}, tm, opt);
      const map::Image& im = traj.image;
      png("trajectories.png", Image8{im.width, im.height, im.bgr});
    } catch (const Error& e) {
      files.notes.push_back("trajectories.png not drawn (map '" + map_path + "'): " + std::string(e.what()));
    }
  }

  std::ostringstream md;
  md << "# f1ope benchmark report\n\n"
     << "Profile `" << cfg.profile << "`, f1ope " << version() << ", " << cfg.seeds.size() << " seed(s). Metrics (§5.1): "
     << "Spearman rank correlation (SRC, higher is better), Regret@1 (R@1, Eq. 5.3-5.4, raw return units, lower is "
     << "better), MAE (Eq. 5.5, return units, lower is better), each computed per seed over the evaluation agents and "
     << "given as mean ± population std over the scored seeds (`seeds` column). Best per reward and column in "
     << "**bold**. `n/a`: the metric is undefined for every seed (e.g. SRC of a constant estimate, or an IS "
     << "estimate that overflowed; see results.json `per_seed`). How to read this report: docs/benchmark_report.md "
     << "of the f1ope sources.\n\n";
  md << "## Results per reward (layout of Tables 5.1-5.5)\n\n";
  int table = 1;
  for (const auto& r : rewards) {
    md << "### Table " << table++ << ": reward `" << r << "`\n\n" << reward_table_markdown(cells, r) << "\n";
    for (Metric m : kMetrics)
      md << image_link(metric_label(m) + " per method, reward " + r, metric_key(m) + "_" + r + ".png");
    md << image_link("Estimate vs ground truth, reward " + r, "scatter_" + r + ".png");
  }
  md << "## Summary\n\nMean over seeds of SRC / R@1 / MAE for every method and reward (2 decimals).\n\n"
     << summary_table_markdown(cells) << "\n";
  md << "## Cross-family comparison (§5.3)\n\nBest method of each family per reward and metric (Figs. 5.14-5.16); "
     << "the best family per reward in **bold**.\n\n";
  for (Metric m : kMetrics) {
    md << "### " << metric_label(m) << (higher_is_better(m) ? " ↑" : " ↓") << "\n\n"
       << cross_family_table_markdown(cells, m) << "\n"
       << image_link(metric_label(m) + " of the best method of each family", "family_" + metric_key(m) + ".png");
  }
  md << "## Simulation vs reality (§5.2.1, Figs. 5.5/5.6)\n\n"
     << "The Simulation baseline's estimate against the ground truth of each evaluation agent. The thesis explains "
     << "its errors with two groups: short-lookahead Pure Pursuit (lookahead < " << kShortLookaheadM
     << " m; oscillates and crashes on the real car, so Simulation overestimates it: above the diagonal) and fast "
     << "Follow-the-Gap (speed coefficient k < " << kFastFtgSpeedCoefficientM
     << " m; crashes sooner in the simulator than on the real car: below the diagonal).\n\n"
     << image_link("Simulation estimate vs ground truth", "simulation_gap.png");
  if (!gap_rollouts.empty()) {
    md << "One agent of each group from start point " << gap_rollouts.front().start << " with episode seed "
       << gap_rollouts.front().seed << " in the idealised simulator (blue) and in the data's world (red), true "
       << "poses; black dots mark terminations:\n\n";
    for (const auto& g : gap_rollouts)
      md << "- " << gap_group_label(g.group) << " `" << g.agent << "`: sim " << g.sim.length() << " steps ("
         << (g.sim.terminal() ? "terminated" : "truncated") << "), real " << g.real.length() << " steps ("
         << (g.real.terminal() ? "terminated" : "truncated") << ")\n";
    md << "\n" << image_link("Real vs simulated rollout from the same start", "gap_rollouts.png");
  }
  md << "## Cumulative IS ratios (Fig. 4.1)\n\n";
  if (n_curves > 0)
    md << "Target agent `" << ratio_target << "`: per training trajectory (" << n_curves
       << ") the log10 cumulative IS ratio p_0:t = prod_t' pi_e(a_t'|s_t') / pi_b(a_t'|s_t') against the time step t; "
       << "colours are the behaviour agents (the colours of the dataset figure below), x marks a termination.\n\n";
  md << image_link("Cumulative IS ratios", "is_ratios.png");
  md << "## Dataset (Table 3.4, Fig. 3.8)\n\n"
     << composition_markdown(in.train.composition(), in.eval.composition()) << "\n"
     << "Data: `" << in.train_path.string() << "`, `" << in.eval_path.string() << "`, `"
     << in.ground_truth_path.string() << "` (hash " << in.data_hash << ").\n\n";
  if (traj.trajectories > 0)
    md << "Training and evaluation trajectories (observed poses, one colour per agent, training agents first): "
       << traj.trajectories << " trajectories, " << traj.terminations << " terminations (black dots).\n\n";
  md << image_link("Dataset trajectories on the map", "trajectories.png");
  md << "## Configuration\n\n```json\n" << config.dump(2) << "\n```\n";
  md << "\n## Provenance\n\n";
  for (const auto& [k, v] : j["provenance"].items())
    md << "- " << k << ": `" << (v.is_string() ? v.get<std::string>() : v.dump()) << "`\n";
  if (!files.notes.empty()) {
    md << "\n## Notes\n\n";
    for (const auto& n : files.notes) md << "- " << n << "\n";
  }

  write_file_atomically(dir / "results.json", j.dump(2) + "\n");
  write_file_atomically(dir / "results.csv", csv.str());
  write_file_atomically(dir / "report.md", md.str());
  return files;
}

}  // namespace f1ope::eval
