#include "f1ope/data/ground_truth.hpp"

#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/data/hdf5_io.hpp"

namespace f1ope::data {

Eigen::VectorXd trajectory_returns(const Dataset& ds, Reward reward, double gamma) {
  const Eigen::VectorXd& r = ds.rewards[reward];
  if (r.size() != ds.num_rows())
    F1OPE_THROW(ShapeError, "data.E303", "rewards/", reward_name(reward), " has ", r.size(), " rows, expected ",
                ds.num_rows());
  Eigen::VectorXd out(ds.num_trajectories());
  for (Eigen::Index i = 0; i < ds.num_trajectories(); ++i) {
    const TrajectoryInfo& t = ds.trajectories[static_cast<size_t>(i)];
    double g = 1.0, sum = 0.0;
    for (Eigen::Index k = 0; k < t.length; ++k) {
      sum += g * r(t.start + k);
      g *= gamma;
    }
    out(i) = sum;
  }
  return out;
}

ReturnStats return_stats(const Eigen::Ref<const Eigen::VectorXd>& values) {
  ReturnStats s;
  s.n = values.size();
  if (s.n == 0) return s;
  double sum = 0.0;  // plain loops (Eigen's AVX-512 reduction trips a GCC 12 false warning)
  for (Eigen::Index i = 0; i < values.size(); ++i) sum += values(i);
  s.mean = sum / static_cast<double>(s.n);
  double ss = 0.0;
  for (Eigen::Index i = 0; i < values.size(); ++i) ss += (values(i) - s.mean) * (values(i) - s.mean);
  s.std = std::sqrt(ss / static_cast<double>(s.n));  // ddof 0
  return s;
}

GroundTruth compute_ground_truth(const Dataset& ds, const GroundTruthOptions& options) {
  if (!(options.gamma > 0.0 && options.gamma <= 1.0))
    F1OPE_THROW(ConfigError, "data.E301", "ground truth: gamma = ", options.gamma, " must be in (0, 1]");
  if (options.min_trajectories < 1)
    F1OPE_THROW(ConfigError, "data.E301", "ground truth: min_trajectories = ", options.min_trajectories,
                " must be >= 1");
  GroundTruth gt;
  gt.gamma = options.gamma;
  gt.collection_id = ds.meta.collection_id.empty() ? collection_id_of(ds.meta) : ds.meta.collection_id;
  for (Reward r : kAllRewards) {
    const Eigen::VectorXd ret = trajectory_returns(ds, r, options.gamma);
    auto& per_agent = gt[reward_name(r)];
    for (size_t a = 0; a < ds.agents.size(); ++a) {
      const AgentRecord& ag = ds.agents[a];
      if (!options.all_agents && ag.role != AgentRole::kEval) continue;
      std::vector<double> vals;
      for (size_t i = 0; i < ds.trajectories.size(); ++i)
        if (ds.trajectories[i].agent_id == static_cast<int>(a)) vals.push_back(ret(static_cast<Eigen::Index>(i)));
      if (static_cast<int>(vals.size()) < options.min_trajectories) continue;
      per_agent[ag.name] = return_stats(Eigen::Map<const Eigen::VectorXd>(vals.data(), static_cast<Eigen::Index>(vals.size())));
    }
  }
  return gt;
}

std::string ground_truth_json(const GroundTruth& gt) {
  nlohmann::json j = nlohmann::json::object();
  if (gt.gamma) j["gamma"] = *gt.gamma;
  if (!gt.collection_id.empty()) j["collection_id"] = gt.collection_id;
  for (const auto& [reward, agents] : gt) {
    nlohmann::json ja = nlohmann::json::object();
    for (const auto& [agent, s] : agents) ja[agent] = {{"mean", s.mean}, {"std", s.std}, {"n", s.n}};
    j[reward] = ja;
  }
  return j.dump(2) + "\n";
}

void write_ground_truth(const std::filesystem::path& path, const GroundTruth& gt) {
  write_file_atomically(path, ground_truth_json(gt));
}

GroundTruth read_ground_truth(const std::filesystem::path& path) {
  const std::string text = read_file(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    F1OPE_THROW(IoError, "data.E302", "ground truth ", path.string(), ": not valid JSON: ", e.what());
  }
  if (!j.is_object()) F1OPE_THROW(IoError, "data.E302", "ground truth ", path.string(), ": top level must be an object");
  GroundTruth gt;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() == "gamma") {
      if (!it.value().is_number() || !(it.value().get<double>() > 0.0 && it.value().get<double>() <= 1.0))
        F1OPE_THROW(IoError, "data.E302", "ground truth ", path.string(), ": \"gamma\" must be a number in (0, 1]");
      gt.gamma = it.value().get<double>();
      continue;
    }
    if (it.key() == "collection_id") {
      if (!it.value().is_string())
        F1OPE_THROW(IoError, "data.E302", "ground truth ", path.string(), ": \"collection_id\" must be a string");
      gt.collection_id = it.value().get<std::string>();
      continue;
    }
    if (!it.value().is_object())
      F1OPE_THROW(IoError, "data.E302", "ground truth ", path.string(), ": '", it.key(), "' must be an object");
    for (auto at = it.value().begin(); at != it.value().end(); ++at) {
      const nlohmann::json& v = at.value();
      const std::string where = it.key() + "/" + at.key();
      if (!v.is_object() || !v.contains("mean") || !v["mean"].is_number() || !v.contains("std") ||
          !v["std"].is_number())
        F1OPE_THROW(IoError, "data.E302", "ground truth ", path.string(), ": '", where,
                    "' needs numeric \"mean\" and \"std\"");
      ReturnStats s;
      s.mean = v["mean"].get<double>();
      s.std = v["std"].get<double>();
      if (!std::isfinite(s.mean) || !std::isfinite(s.std))
        F1OPE_THROW(IoError, "data.E302", "ground truth ", path.string(), ": '", where, "' is not finite");
      s.n = v.contains("n") && v["n"].is_number_integer() ? v["n"].get<long long>() : 0;
      gt[it.key()][at.key()] = s;
    }
  }
  return gt;
}

void check_ground_truth_gamma(const std::optional<double>& recorded, const std::string& ground_truth_path,
                              double gamma, const std::string& what) {
  if (!recorded) {
    print_warning_once("[f1ope.data.E1714] " + what + ": ground truth " + ground_truth_path +
                       " records no gamma (written by an older f1ope): the check that it was computed with the "
                       "estimates' gamma is off; recompute it with f1ope_cli ground-truth --gamma G");
    return;
  }
  if (std::abs(*recorded - gamma) > 1e-12) {
    auto shortest = [](double v) {  // shortest round-trip text: 0.99, not 0.98999999999999999
      char buf[32];
      const auto res = std::to_chars(buf, buf + sizeof buf, v);
      return std::string(buf, res.ptr);
    };
    F1OPE_THROW(ConfigError, "data.E1704", what, ": the estimates use gamma = ", shortest(gamma), " but ground truth ",
                ground_truth_path, " was computed with gamma = ", shortest(*recorded),
                "; scores against it would be meaningless: recompute it (f1ope_cli ground-truth --data eval.h5 "
                "--gamma ", shortest(gamma), " --out ...) or estimate with gamma = ", shortest(*recorded));
  }
}

}  // namespace f1ope::data
