#include "f1ope/eval/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/version.hpp"
#include "f1ope/data/protocol.hpp"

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

ojson mean_std_json(const MeanStd& v) {
  return {{"mean", v.n ? ojson(v.mean) : ojson(nullptr)}, {"std", v.n ? ojson(v.std) : ojson(nullptr)}, {"n", v.n}};
}

// Index of the best defined value among cells of a reward (-1 if none). higher: SRC.
int best_index(const std::vector<const CellResult*>& cells, const MeanStd MetricsSummary::*field, bool higher) {
  int best = -1;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const MeanStd& v = cells[i]->summary.*field;
    if (v.n == 0) continue;
    if (best < 0) {
      best = static_cast<int>(i);
      continue;
    }
    const double b = (cells[static_cast<std::size_t>(best)]->summary.*field).mean;
    if (higher ? v.mean > b : v.mean < b) best = static_cast<int>(i);
  }
  return best;
}

}  // namespace

std::string method_display_name(const std::string& m) {
  static const std::map<std::string, std::string> names = {
      {"is", "IS"},           {"pdis", "PDIS"},         {"wis", "WIS"},
      {"phwis", "PHWIS"},     {"hphwis", "HPHWIS"},     {"pdwis-c", "PDWIS(C)"},
      {"pdwis-mean", "PDWIS(Mean)"}, {"pdwis-zero", "PDWIS(Zero)"}, {"tpdwis", "TPDWIS"},
      {"simulation", "Simulation"}, {"fqe-l2", "FQE-L2"}, {"fqe-dd", "FQE-DD"},
      {"dr-is", "DR-IS"},     {"dr-pdis", "DR-PDIS"},   {"dr-wis", "DR-WIS"},
      {"dr-tpdwis", "DR-TPDWIS"}};
  const auto it = names.find(m);
  return it == names.end() ? m : it->second;
}

std::string format_mean_std(const MeanStd& v) {
  if (v.n == 0) return "n/a";
  return fixed3(v.mean) + " ± " + fixed3(v.std);
}

std::string reward_table_markdown(const std::vector<CellResult>& all, const std::string& reward) {
  std::vector<const CellResult*> cells;
  for (const auto& c : all)
    if (c.reward == reward) cells.push_back(&c);
  // Best per column (§5.1): max SRC, min R@1, min MAE; ties -> first in method order. Compared on
  // the 3-decimal rounded means so that bold matches what the table shows (all equal ones bold).
  const MeanStd MetricsSummary::*fields[3] = {&MetricsSummary::spearman, &MetricsSummary::regret_at_1,
                                               &MetricsSummary::mae};
  const bool higher[3] = {true, false, false};
  std::string best_text[3];
  for (int k = 0; k < 3; ++k) {
    const int b = best_index(cells, fields[k], higher[k]);
    if (b >= 0) best_text[k] = fixed3((cells[static_cast<std::size_t>(b)]->summary.*fields[k]).mean);
  }
  std::ostringstream os;
  os << "| Method | SRC ↑ | R@1 ↓ | MAE ↓ | seeds |\n|---|---|---|---|---|\n";
  for (const CellResult* c : cells) {
    os << "| " << method_display_name(c->method);
    for (int k = 0; k < 3; ++k) {
      const MeanStd& v = c->summary.*fields[k];
      const std::string s = format_mean_std(v);
      const bool bold = v.n > 0 && !best_text[k].empty() && fixed3(v.mean) == best_text[k];
      os << " | " << (bold ? "**" + s + "**" : s);
    }
    int scored = 0;
    for (const auto& r : c->runs) scored += r.has_value();
    os << " | " << scored;
    if (scored != static_cast<int>(c->seeds.size())) os << " of " << c->seeds.size() << " (not scorable: see results.json)";
    os << " |\n";
  }
  return os.str();
}

namespace {
cv::Mat draw_src_bar_chart(const std::vector<CellResult>& all, const std::string& reward) {
  std::vector<const CellResult*> cells;
  for (const auto& c : all)
    if (c.reward == reward) cells.push_back(&c);
  const int n = static_cast<int>(cells.size());
  const int width = kChartLeft + n * kChartBarPitch + 20, height = kChartTop + kChartHeight + 110;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  auto row_of = [](double src) {  // SRC +1 -> kChartTop, -1 -> kChartTop + kChartHeight
    const double v = std::clamp(src, -1.0, 1.0);
    return static_cast<int>(std::lround(kChartTop + (1.0 - v) * 0.5 * kChartHeight));
  };
  const cv::Scalar grid(210, 210, 210), black(0, 0, 0), bar(180, 119, 31);
  for (double v : {-1.0, -0.5, 0.0, 0.5, 1.0}) {
    const int y = row_of(v);
    cv::line(img, {kChartLeft, y}, {width - 20, y}, v == 0.0 ? black : grid, 1);
    char buf[16];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    cv::putText(img, buf, {8, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
  }
  for (int i = 0; i < n; ++i) {
    const MeanStd& s = cells[static_cast<std::size_t>(i)]->summary.spearman;
    const int x0 = kChartLeft + i * kChartBarPitch + 8, x1 = kChartLeft + (i + 1) * kChartBarPitch - 8;
    if (s.n > 0) {
      const int y0 = row_of(0.0), y1 = row_of(s.mean);
      if (y0 != y1) cv::rectangle(img, {x0, std::min(y0, y1)}, {x1 - 1, std::max(y0, y1) - 1}, bar, cv::FILLED);
      if (s.std > 0) {  // whisker +- std
        const int xc = (x0 + x1) / 2;
        cv::line(img, {xc, row_of(s.mean - s.std)}, {xc, row_of(s.mean + s.std)}, black, 1);
      }
    }
    // Rotated label below the plot.
    const std::string label = method_display_name(cells[static_cast<std::size_t>(i)]->method);
    cv::Mat text(20, 105, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(text, label, {2, 14}, cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1, cv::LINE_AA);
    cv::Mat rot;
    cv::rotate(text, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int lx = (x0 + x1) / 2 - 10, ly = kChartTop + kChartHeight + 4;
    if (lx >= 0 && lx + rot.cols <= width && ly + rot.rows <= height) rot.copyTo(img(cv::Rect(lx, ly, rot.cols, rot.rows)));
  }
  cv::putText(img, "SRC per method, reward " + reward, {kChartLeft, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.5, black, 1,
              cv::LINE_AA);
  return img;
}
}  // namespace

Image8 render_src_bar_chart(const std::vector<CellResult>& cells, const std::string& reward) {
  const cv::Mat img = draw_src_bar_chart(cells, reward);
  Image8 out;
  out.width = img.cols;
  out.height = img.rows;
  out.bgr.assign(img.data, img.data + img.total() * img.elemSize());  // continuous (freshly allocated)
  return out;
}

void write_src_bar_chart(const std::filesystem::path& png, const std::vector<CellResult>& cells,
                         const std::string& reward) {
  const cv::Mat img = draw_src_bar_chart(cells, reward);
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) F1OPE_THROW(IoError, "eval.E130", "cannot encode the SRC chart ", png.string());
  write_file_atomically(png, std::string(buf.begin(), buf.end()));
}

void write_report(const std::filesystem::path& dir, const std::vector<CellResult>& cells, const BenchmarkConfig& cfg,
                  const BenchmarkInputs& in) {
  // Rewards in first-appearance order.
  std::vector<std::string> rewards;
  for (const auto& c : cells)
    if (std::find(rewards.begin(), rewards.end(), c.reward) == rewards.end()) rewards.push_back(c.reward);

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
  config["world"] = cfg.world;
  config["map"] = cfg.map;
  config["dataset_seed"] = cfg.dataset_seed;
  config["dataset_scale"] = cfg.dataset_scale;
  config["params"] = ojson::object();
  for (const auto& [k, v] : cfg.params) config["params"][k] = v;

  ojson j;
  j["format"] = "f1ope.benchmark.results.v1";
  j["f1ope_version"] = version();
  j["config"] = config;
  j["data"] = {{"train", in.train_path.string()},
               {"eval", in.eval_path.string()},
               {"ground_truth", in.ground_truth_path.string()},
               {"hash", in.data_hash}};
  j["composition"] = ojson::parse(data::composition_table_json(in.train.composition(), in.eval.composition()));
  ojson res = ojson::array();
  std::ostringstream csv;
  csv << "method,reward,metric,mean,std,n\n";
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

  std::ostringstream md;
  md << "# f1ope benchmark report\n\n"
     << "Profile `" << cfg.profile << "`, f1ope " << version() << ". Metrics (§5.1): Spearman rank correlation "
     << "(SRC, higher is better), Regret@1 (R@1, Eq. 5.3-5.4, raw return units, lower is better), MAE (Eq. 5.5, "
     << "lower is better); mean ± population std over seeds. Best per reward and column in **bold**.\n\n";
  int table = 1;
  for (const auto& r : rewards) {
    md << "## Table " << table++ << ": reward `" << r << "`\n\n" << reward_table_markdown(cells, r) << "\n"
       << "![SRC per method, reward " << r << "](src_" << r << ".png)\n\n";
  }
  md << "## Dataset composition (Table 3.4)\n\n```\n"
     << data::composition_table_text(in.train.composition(), in.eval.composition()) << "```\n\n"
     << "Data: `" << in.train_path.string() << "`, `" << in.eval_path.string() << "`, `"
     << in.ground_truth_path.string() << "` (hash " << in.data_hash << ").\n\n"
     << "## Configuration\n\n```json\n" << config.dump(2) << "\n```\n";

  for (const auto& r : rewards) write_src_bar_chart(dir / ("src_" + r + ".png"), cells, r);
  write_file_atomically(dir / "results.json", j.dump(2) + "\n");
  write_file_atomically(dir / "results.csv", csv.str());
  write_file_atomically(dir / "report.md", md.str());
}

}  // namespace f1ope::eval
