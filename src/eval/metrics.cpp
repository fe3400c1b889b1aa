#include "f1ope/eval/metrics.hpp"

#include "f1ope/data/ground_truth.hpp"


#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <unordered_map>
#include <unordered_set>
#include <nlohmann/json.hpp>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/ground_truth.hpp"

namespace f1ope::eval {

namespace {

using Json = nlohmann::ordered_json;

void check_pair(const Eigen::Ref<const Eigen::VectorXd>& truth, const Eigen::Ref<const Eigen::VectorXd>& est,
                Eigen::Index min_n, const char* what) {
  if (truth.size() != est.size())
    F1OPE_THROW(ShapeError, "eval.E001", what, ": ", truth.size(), " ground-truth values but ", est.size(), " estimates");
  if (truth.size() < min_n)
    F1OPE_THROW(EstimationError, "eval.E002", what, ": needs at least ", min_n, " agents, got ", truth.size());
  if (!truth.allFinite() || !est.allFinite())
    F1OPE_THROW(ConfigError, "eval.E003", what, ": ", truth.allFinite() ? "estimates" : "ground truth",
                " contain a non-finite value");
}


}  // namespace

Eigen::VectorXd average_ranks(const Eigen::Ref<const Eigen::VectorXd>& x) {
  const Eigen::Index n = x.size();
  std::vector<Eigen::Index> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  std::stable_sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) { return x(a) < x(b); });
  Eigen::VectorXd r(n);
  for (Eigen::Index i = 0; i < n;) {
    Eigen::Index j = i;
    while (j + 1 < n && x(order[static_cast<std::size_t>(j + 1)]) == x(order[static_cast<std::size_t>(i)])) ++j;
    const double avg = 0.5 * static_cast<double>(i + j) + 1.0;  // mean of ranks i+1..j+1
    for (Eigen::Index k = i; k <= j; ++k) r(order[static_cast<std::size_t>(k)]) = avg;
    i = j + 1;
  }
  return r;
}

std::optional<double> spearman(const Eigen::Ref<const Eigen::VectorXd>& truth,
                               const Eigen::Ref<const Eigen::VectorXd>& estimate) {
  check_pair(truth, estimate, 2, "spearman");
  const Eigen::VectorXd a = average_ranks(truth), b = average_ranks(estimate);
  const Eigen::VectorXd da = a.array() - a.mean(), db = b.array() - b.mean();
  const double saa = da.squaredNorm(), sbb = db.squaredNorm();
  if (saa == 0.0 || sbb == 0.0) return std::nullopt;  // constant input: undefined
  return std::clamp(da.dot(db) / std::sqrt(saa * sbb), -1.0, 1.0);
}

double regret_at_1(const Eigen::Ref<const Eigen::VectorXd>& truth, const Eigen::Ref<const Eigen::VectorXd>& estimate) {
  check_pair(truth, estimate, 1, "regret_at_1");
  Eigen::Index best = 0;
  for (Eigen::Index i = 1; i < estimate.size(); ++i)
    if (estimate(i) > estimate(best)) best = i;  // ties -> first
  return std::abs(truth.maxCoeff() - truth(best));
}

double mean_absolute_error(const Eigen::Ref<const Eigen::VectorXd>& truth,
                           const Eigen::Ref<const Eigen::VectorXd>& estimate) {
  check_pair(truth, estimate, 1, "mean_absolute_error");
  return (truth - estimate).cwiseAbs().mean();
}

Metrics compute_metrics(const Eigen::Ref<const Eigen::VectorXd>& truth, const Eigen::Ref<const Eigen::VectorXd>& estimate) {
  Metrics m;
  m.spearman = spearman(truth, estimate);
  m.regret_at_1 = regret_at_1(truth, estimate);
  m.mae = mean_absolute_error(truth, estimate);
  m.n_agents = static_cast<int>(truth.size());
  return m;
}

MetricsSummary summarize(const std::vector<Metrics>& runs) {
  if (runs.empty()) F1OPE_THROW(EstimationError, "eval.E004", "summarize: no runs");
  auto ms = [](const std::vector<double>& v) {
    MeanStd r;
    r.n = static_cast<int>(v.size());
    if (v.empty()) return r;
    double s = 0;
    for (double x : v) s += x;
    r.mean = s / static_cast<double>(v.size());
    double q = 0;
    for (double x : v) q += (x - r.mean) * (x - r.mean);
    r.std = std::sqrt(q / static_cast<double>(v.size()));  // ddof 0 (np.std)
    return r;
  };
  std::vector<double> src, reg, mae;
  for (const Metrics& m : runs) {
    if (m.spearman) src.push_back(*m.spearman);
    reg.push_back(m.regret_at_1);
    mae.push_back(m.mae);
  }
  return {ms(src), ms(reg), ms(mae)};
}

EstimatesFile make_estimates_file(const std::string& method, const std::string& variant, const std::string& reward,
                                  double gamma, int bootstrap, unsigned long long bootstrap_seed,
                                  double bootstrap_level) {
  EstimatesFile f;
  f.method = method;
  f.variant = variant;
  f.reward = reward;
  f.gamma = gamma;
  if (bootstrap > 0) {
    f.bootstrap_resamples = bootstrap;
    f.bootstrap_seed = bootstrap_seed;
    f.bootstrap_level = bootstrap_level;
  }
  return f;
}

std::string estimates_json_text(const EstimatesFile& f) {
  Json j;
  j["format"] = "f1ope.estimates.v1";
  j["method"] = f.method;
  j["variant"] = f.variant;
  j["reward"] = f.reward;
  j["gamma"] = f.gamma;
  if (f.bootstrap_resamples)
    j["bootstrap"] = {{"n_resamples", *f.bootstrap_resamples},
                      {"seed", f.bootstrap_seed.value_or(0ULL)},
                      {"level", f.bootstrap_level.value_or(0.95)}};
  if (!f.start_set.empty()) j["start_set"] = f.start_set;
  Json agents = Json::object();
  for (const AgentEstimateEntry& a : f.agents) {
    Json e;
    e["mean"] = std::isfinite(a.mean) ? Json(a.mean) : Json(nullptr);
    e["std"] = a.std;
    if (a.ci_low) e["ci_low"] = *a.ci_low;
    if (a.ci_high) e["ci_high"] = *a.ci_high;
    e["n_starts"] = a.n_starts;
    e["n_excluded"] = a.n_excluded;
    e["status"] = a.status;
    if (a.log_abs_value) e["log_abs_value"] = *a.log_abs_value;
    agents[a.agent] = e;
  }
  j["agents"] = agents;
  return j.dump(2) + "\n";
}

void write_estimates(const std::filesystem::path& path, const EstimatesFile& f) {
  write_file_atomically(path, estimates_json_text(f));
}

EstimatesFile read_estimates(const std::filesystem::path& path) {
  return parse_estimates(read_file(path), path.string());
}

namespace {
/// A parsed JSON document (std::map objects: O(log n) lookups) and the file order of the keys at
/// depth 1 and of those at depth 2 under the depth-1 key `parent`.
struct OrderedDoc {
  nlohmann::json j;
  std::vector<std::string> top, under_parent;
};
/// SAX pass recording the key order (nlohmann's parser callback is not used: its end_object
/// scans the parent for discarded values, O(n^2) over 60 000 agents).
struct KeyOrderSax : nlohmann::json_sax<nlohmann::json> {
  const std::string& parent;
  OrderedDoc& d;
  int depth = 0;
  std::string current;
  KeyOrderSax(const std::string& p, OrderedDoc& doc) : parent(p), d(doc) {}
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return ++depth, true; }
  bool end_object() override { return --depth, true; }
  bool start_array(std::size_t) override { return ++depth, true; }
  bool end_array() override { return --depth, true; }
  bool key(string_t& k) override {
    if (depth == 1) d.top.push_back(current = k);
    if (depth == 2 && current == parent) d.under_parent.push_back(k);
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override {
    return false;  // not reached: the text was parsed before
  }
};

OrderedDoc parse_with_order(const std::string& text, const std::string& parent) {
  OrderedDoc d;
  d.j = nlohmann::json::parse(text);  // throws on invalid JSON
  KeyOrderSax sax(parent, d);
  nlohmann::json::sax_parse(text, &sax);
  return d;
}

std::vector<std::string> unique_in_order(const std::vector<std::string>& keys) {
  std::unordered_set<std::string> seen;
  std::vector<std::string> out;
  for (const auto& k : keys)
    if (seen.insert(k).second) out.push_back(k);
  return out;
}
}  // namespace

EstimatesFile parse_estimates(const std::string& text, const std::string& source) {
  OrderedDoc d;
  try {
    d = parse_with_order(text, "agents");
  } catch (const std::exception& e) {
    F1OPE_THROW(IoError, "eval.E010", "estimates file ", source, ": not valid JSON (", e.what(), ")");
  }
  const nlohmann::json& j = d.j;
  if (!j.is_object()) F1OPE_THROW(IoError, "eval.E010", "estimates file ", source, ": top level must be an object");
  try {
    EstimatesFile f;
    const bool ours = j.contains("agents") && j["agents"].is_object();
    const nlohmann::json& agents = ours ? j["agents"] : j;
    if (ours) {
      f.method = j.value("method", "");
      f.variant = j.value("variant", "");
      f.reward = j.value("reward", "");
      f.gamma = j.value("gamma", 0.99);
      if (j.contains("bootstrap") && j["bootstrap"].is_object()) {
        f.bootstrap_resamples = j["bootstrap"].value("n_resamples", 0);
        f.bootstrap_seed = j["bootstrap"].value("seed", 0ULL);
        f.bootstrap_level = j["bootstrap"].value("level", 0.95);
      }
    }
    for (const std::string& name : unique_in_order(ours ? d.under_parent : d.top)) {
      const nlohmann::json& e = agents.at(name);
      if (!e.is_object() || !e.contains("mean") || !(e["mean"].is_number() || e["mean"].is_null()))
        F1OPE_THROW(IoError, "eval.E011", "estimates file ", source, ": agent '", name, "' has no numeric \"mean\"");
      AgentEstimateEntry a;
      a.agent = name;
      a.mean = e["mean"].is_null() ? std::numeric_limits<double>::quiet_NaN() : e["mean"].get<double>();
      a.std = e.contains("std") && e["std"].is_number() ? e["std"].get<double>() : 0.0;
      if (e.contains("ci_low") && e["ci_low"].is_number()) a.ci_low = e["ci_low"].get<double>();
      if (e.contains("ci_high") && e["ci_high"].is_number()) a.ci_high = e["ci_high"].get<double>();
      a.n_starts = e.value("n_starts", 0);
      a.n_excluded = e.value("n_excluded", 0);
      a.status = e.value("status", "ok");
      if (e.contains("log_abs_value") && e["log_abs_value"].is_number())
        a.log_abs_value = e["log_abs_value"].get<double>();
      f.agents.push_back(a);
    }
    return f;
  } catch (const nlohmann::json::exception& e) {  // a field of the wrong type
    F1OPE_THROW(IoError, "eval.E1430", "estimates file ", source, ": a field has the wrong type (", e.what(), ")");
  }
}

GroundTruthColumn read_ground_truth(const std::filesystem::path& path, const std::string& reward) {
  // nlohmann::json (a std::map per object) instead of ordered_json, whose linear key lookup made
  // a 60 000-agent file take 32 s; the file order of the agents is recorded by a SAX pass
  // (keys at depth 2 under `reward`).
  nlohmann::json j;
  std::vector<std::string> order, rewards;
  try {
    OrderedDoc d = parse_with_order(read_file(path), reward);
    j = std::move(d.j);
    order = std::move(d.under_parent);
    rewards = unique_in_order(d.top);
  } catch (const nlohmann::json::exception& e) {
    F1OPE_THROW(IoError, "eval.E012", "ground-truth file ", path.string(), ": not valid JSON (", e.what(), ")");
  }
  if (!j.is_object()) F1OPE_THROW(IoError, "eval.E012", "ground-truth file ", path.string(), ": top level must be an object");
  if (!j.contains(reward) || !j[reward].is_object()) {
    std::string have;
    for (const std::string& k : rewards)  // file order
      if (j[k].is_object()) have += (have.empty() ? "" : ", ") + k;
    F1OPE_THROW(ConfigError, "eval.E013", "ground-truth file ", path.string(), ": no reward '", reward,
                "' (present: ", have, ")");
  }
  GroundTruthColumn out;
  out.path = path.string();
  if (j.contains("gamma")) {
    if (!j["gamma"].is_number())
      F1OPE_THROW(IoError, "eval.E012", "ground-truth file ", path.string(), ": \"gamma\" must be a number");
    out.gamma = j["gamma"].get<double>();
  }
  if (j.contains("collection_id") && j["collection_id"].is_string()) out.collection_id = j["collection_id"].get<std::string>();
  const nlohmann::json& r = j[reward];
  std::unordered_set<std::string> seen;
  for (const std::string& agent : order) {
    if (!seen.insert(agent).second)
      F1OPE_THROW(IoError, "eval.E1431", "ground-truth file ", path.string(), ": agent '", agent,
                  "' appears twice under ", reward);
    const nlohmann::json& e = r.at(agent);
    if (!e.is_object() || !e.contains("mean") || !e["mean"].is_number() || !std::isfinite(e["mean"].get<double>()))
      F1OPE_THROW(IoError, "eval.E014", "ground-truth file ", path.string(), ": ", reward, ".", agent,
                  " has no finite numeric \"mean\"");
    out.emplace_back(agent, e["mean"].get<double>());
  }
  return out;
}

Paired pair_with_ground_truth(const GroundTruthColumn& truth, const EstimatesFile& est) {
  data::check_ground_truth_gamma(truth.gamma, truth.path, est.gamma, "scoring " + est.method);
  return pair_with_ground_truth(static_cast<const std::vector<std::pair<std::string, double>>&>(truth), est);
}

Paired pair_with_ground_truth(const std::vector<std::pair<std::string, double>>& truth, const EstimatesFile& est) {
  Paired p;
  std::vector<double> t, e;
  std::unordered_map<std::string, const AgentEstimateEntry*> by_name;  // O(n), not O(n^2)
  for (const AgentEstimateEntry& a : est.agents) by_name.emplace(a.agent, &a);
  for (const auto& [agent, v] : truth) {
    const auto found = by_name.find(agent);
    const AgentEstimateEntry* it = found == by_name.end() ? nullptr : found->second;
    if (!it) {
      p.missing.push_back(agent);
      continue;
    }
    if (!std::isfinite(it->mean))
      F1OPE_THROW(EstimationError, "eval.E015", "estimate of agent '", agent, "' is not finite (status ", it->status,
                  "): cannot score");
    p.agents.push_back(agent);
    t.push_back(v);
    e.push_back(it->mean);
  }
  p.truth = Eigen::Map<const Eigen::VectorXd>(t.data(), static_cast<Eigen::Index>(t.size()));
  p.estimate = Eigen::Map<const Eigen::VectorXd>(e.data(), static_cast<Eigen::Index>(e.size()));
  return p;
}

}  // namespace f1ope::eval
