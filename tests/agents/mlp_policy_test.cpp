// MLP policies from state_dict files (issue 19): the tensor-file readers (safetensors; .npz of
// stored .npy members, zip64 as numpy writes them) on files written here byte by byte, and the
// `mlp` family's log-probs / means against an independent forward pass and erf densities.
#include "f1ope/agents/mlp_policy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "f1ope/core/error.hpp"
#include "f1ope/core/rng.hpp"
#include "support/test_util.hpp"

namespace {

using namespace f1ope;
namespace fs = std::filesystem;

struct Array {
  std::vector<std::int64_t> shape;
  std::vector<float> v;
};

void put_le(std::string* s, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) s->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

std::string raw(const Array& a) { return std::string(reinterpret_cast<const char*>(a.v.data()), a.v.size() * 4); }

void write_safetensors(const fs::path& p, const std::map<std::string, Array>& t) {
  nlohmann::json h;
  std::string data;
  for (const auto& [name, a] : t) {
    h[name] = {{"dtype", "F32"}, {"shape", a.shape}, {"data_offsets", {data.size(), data.size() + a.v.size() * 4}}};
    data += raw(a);
  }
  h["__metadata__"] = {{"format", "pt"}};
  const std::string hs = h.dump();
  std::string out;
  put_le(&out, hs.size(), 8);
  std::ofstream(p, std::ios::binary) << out << hs << data;
}

std::string npy(const Array& a) {
  std::string shape = "(";
  for (auto d : a.shape) shape += std::to_string(d) + ", ";
  shape += ")";
  std::string h = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape + ", }";
  while ((10 + h.size() + 1) % 64) h += ' ';
  h += '\n';
  std::string s = "\x93NUMPY\x01";
  s.push_back('\0');
  put_le(&s, h.size(), 2);
  return s + h + raw(a);
}

// A stored zip with zip64 local/central sizes, as numpy.savez (force_zip64) writes it.
void write_npz(const fs::path& p, const std::map<std::string, Array>& t) {
  std::string zip, cd;
  std::uint64_t n = 0;
  for (const auto& [name, a] : t) {
    const std::string member = npy(a), fname = name + ".npy";
    const std::uint64_t off = zip.size();
    std::string extra;
    put_le(&extra, 1, 2);
    put_le(&extra, 16, 2);
    put_le(&extra, member.size(), 8);
    put_le(&extra, member.size(), 8);
    zip += "PK\x03\x04";
    put_le(&zip, 45, 2); put_le(&zip, 0, 2); put_le(&zip, 0, 2); put_le(&zip, 0, 4); put_le(&zip, 0, 4);
    put_le(&zip, 0xFFFFFFFF, 4); put_le(&zip, 0xFFFFFFFF, 4);
    put_le(&zip, fname.size(), 2); put_le(&zip, extra.size(), 2);
    zip += fname + extra + member;
    cd += "PK\x01\x02";
    put_le(&cd, 45, 2); put_le(&cd, 45, 2); put_le(&cd, 0, 2); put_le(&cd, 0, 2); put_le(&cd, 0, 4);
    put_le(&cd, 0, 4);
    put_le(&cd, 0xFFFFFFFF, 4); put_le(&cd, 0xFFFFFFFF, 4);
    put_le(&cd, fname.size(), 2);
    std::string cextra;
    put_le(&cextra, 1, 2); put_le(&cextra, 24, 2);
    put_le(&cextra, member.size(), 8); put_le(&cextra, member.size(), 8); put_le(&cextra, off, 8);
    put_le(&cd, cextra.size(), 2); put_le(&cd, 0, 2); put_le(&cd, 0, 2); put_le(&cd, 0, 2); put_le(&cd, 0, 4);
    put_le(&cd, 0xFFFFFFFF, 4);
    cd += fname + cextra;
    ++n;
  }
  const std::uint64_t cd_off = zip.size();
  zip += cd;
  zip += "PK\x05\x06";
  put_le(&zip, 0, 2); put_le(&zip, 0, 2); put_le(&zip, n, 2); put_le(&zip, n, 2);
  put_le(&zip, cd.size(), 4); put_le(&zip, cd_off, 4); put_le(&zip, 0, 2);
  std::ofstream(p, std::ios::binary) << zip;
}

// A 56 -> 16 -> 2 tanh network with a state-independent log_std, PyTorch layer names.
std::map<std::string, Array> random_state_dict(std::uint64_t seed) {
  Rng rng(seed);
  const auto fill = [&](std::vector<std::int64_t> shape, double scale) {
    Array a;
    a.shape = shape;
    std::int64_t n = 1;
    for (auto d : shape) n *= d;
    for (std::int64_t k = 0; k < n; ++k) a.v.push_back(static_cast<float>(rng.normal(0.0, scale)));
    return a;
  };
  return {{"net.0.weight", fill({16, 56}, 0.3)}, {"net.0.bias", fill({16}, 0.1)}, {"net.2.weight", fill({2, 16}, 0.05)},
          {"net.2.bias", fill({2}, 0.05)}, {"log_std", Array{{2}, {-2.0f, -1.5f}}}};
}

sim::ObservationBatch random_obs(int n, std::uint64_t seed) {
  Rng rng(seed);
  sim::ObservationBatch o;
  o.resize(n);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < sim::kNumRays; ++k) o.scans(i, k) = static_cast<float>(rng.uniform(0.05, 1.0));
    o.x[i] = o.y[i] = o.theta[i] = o.vx[i] = o.vy[i] = o.omega[i] = 0.0;
    o.prev_steer[i] = rng.uniform(-0.4, 0.4);
    o.prev_speed[i] = rng.uniform(0.5, 5.0);
    o.timestep[i] = 0;
  }
  return o;
}

// Independent forward pass (plain loops over the float weights) and densities.
void reference_mu(const std::map<std::string, Array>& sd, const sim::ObservationBatch& o, int i, double mu[2]) {
  std::vector<double> x(56), h(16);
  for (int k = 0; k < 54; ++k) x[k] = o.scans(i, k);
  x[54] = o.prev_steer[i];
  x[55] = o.prev_speed[i];
  for (int r = 0; r < 16; ++r) {
    double s = sd.at("net.0.bias").v[r];
    for (int c = 0; c < 56; ++c) s += static_cast<double>(sd.at("net.0.weight").v[r * 56 + c]) * x[c];
    h[r] = std::tanh(s);
  }
  for (int r = 0; r < 2; ++r) {
    double s = sd.at("net.2.bias").v[r];
    for (int c = 0; c < 16; ++c) s += static_cast<double>(sd.at("net.2.weight").v[r * 16 + c]) * h[c];
    mu[r] = s;
  }
}

double tn_log_pdf_erf(double x, double mu, double sigma, double lo, double hi) {
  if (x < lo || x > hi) return -INFINITY;
  const double a = (lo - mu) / sigma, b = (hi - mu) / sigma, z = (x - mu) / sigma;
  // Interval mass from the tail that keeps its digits (erfc of the side away from the mean).
  const double r2 = std::sqrt(2.0);
  const double mass = a > 0 ? 0.5 * (std::erfc(a / r2) - std::erfc(b / r2))
                    : b < 0 ? 0.5 * (std::erfc(-b / r2) - std::erfc(-a / r2))
                            : 0.5 * (std::erf(b / r2) - std::erf(a / r2));
  return -0.5 * z * z - std::log(sigma * std::sqrt(2.0 * M_PI) * mass);
}

fs::path write_spec(const fs::path& dir, const std::string& weights, const std::string& head) {
  const fs::path p = dir / ("policy_" + head + "_" + fs::path(weights).extension().string().substr(1) + ".yaml");
  std::ofstream(p) << "family: mlp\nweights: " << weights << "\nlayers: [net.0, net.2]\nactivation: tanh\nhead: " << head
                   << "\nlog_std: log_std\n";
  return p;
}

}  // namespace

TEST(TensorFile, SafetensorsAndNpzGiveTheSameTensors) {
  const fs::path dir = test::temp_dir("tensor_file");
  const auto sd = random_state_dict(1);
  write_safetensors(dir / "w.safetensors", sd);
  write_npz(dir / "w.npz", sd);
  const agents::TensorMap a = agents::read_tensor_file(dir / "w.safetensors");
  const agents::TensorMap b = agents::read_tensor_file(dir / "w.npz");
  ASSERT_EQ(a.size(), sd.size());
  ASSERT_EQ(b.size(), sd.size());
  for (const auto& [name, arr] : sd) {
    EXPECT_EQ(a.at(name).shape, arr.shape) << name;
    EXPECT_EQ(b.at(name).shape, arr.shape) << name;
    for (std::size_t k = 0; k < arr.v.size(); ++k) {
      ASSERT_EQ(a.at(name).values[k], static_cast<double>(arr.v[k])) << name << " " << k;
      ASSERT_EQ(b.at(name).values[k], static_cast<double>(arr.v[k])) << name << " " << k;
    }
  }
}

TEST(TensorFile, BadFilesAreErrorsWithIds) {
  const fs::path dir = test::temp_dir("tensor_file_bad");
  EXPECT_THROW_MSG(agents::read_tensor_file(dir / "missing.safetensors"), IoError, "[f1ope.agents.E1756]");
  std::ofstream(dir / "short.safetensors") << "abc";
  EXPECT_THROW_MSG(agents::read_tensor_file(dir / "short.safetensors"), IoError, "[f1ope.agents.E1757]");
  std::ofstream(dir / "bad.npz") << std::string(40, 'x');
  EXPECT_THROW_MSG(agents::read_tensor_file(dir / "bad.npz"), IoError, "[f1ope.agents.E1758]");
  EXPECT_THROW_MSG(agents::read_tensor_file(dir / "w.pt"), IoError, "[f1ope.agents.E1760]");
  // A deflated member (numpy.savez_compressed): method 8 in the central directory.
  write_npz(dir / "c.npz", {{"a", Array{{1}, {1.0f}}}});
  std::string z;
  {
    std::ifstream in(dir / "c.npz", std::ios::binary);
    z.assign(std::istreambuf_iterator<char>(in), {});
  }
  z[z.find("PK\x01\x02") + 10] = 8;
  std::ofstream(dir / "c.npz", std::ios::binary) << z;
  EXPECT_THROW_MSG(agents::read_tensor_file(dir / "c.npz"), IoError, "[f1ope.agents.E1759]");
}

TEST(MlpPolicy, LogProbsMatchAnIndependentForwardPassForBothHeadsAndFiles) {
  const fs::path dir = test::temp_dir("mlp_policy");
  const auto sd = random_state_dict(2);
  write_safetensors(dir / "w.safetensors", sd);
  write_npz(dir / "w.npz", sd);
  const sim::ObservationBatch obs = random_obs(1000, 3);
  const double sigma[2] = {std::exp(-2.0), std::exp(-1.5)};
  for (const std::string head : {"gaussian", "truncated_normal"}) {
    agents::LogProbsX lp_first;
    for (const std::string weights : {"w.safetensors", "w.npz"}) {
      const fs::path spec = write_spec(dir, weights, head);
      const auto policy = agents::make_policy(spec.string());
      EXPECT_EQ(policy->name(), "mlp:" + fs::absolute(spec).lexically_normal().string());
      sim::ActionsX delta, mean;
      agents::LogProbsX lp_sampled, lp;
      Rng rng(9);
      policy->sample(obs, rng, &delta, &lp_sampled);
      policy->log_prob(obs, delta, &lp);
      policy->mean_action(obs, &mean);
      for (int i = 0; i < obs.size(); ++i) {
        double mu[2];
        reference_mu(sd, obs, i, mu);
        double lo[2], hi[2];
        lo[0] = -std::min(0.3, 0.4189 + obs.prev_steer[i]);
        hi[0] = std::min(0.3, 0.4189 - obs.prev_steer[i]);
        lo[1] = std::clamp(0.5 - obs.prev_speed[i], -0.3, 0.3);
        hi[1] = std::min(0.3, 5.0 - obs.prev_speed[i]);
        for (int d = 0; d < 2; ++d) {
          double want;
          if (head == "gaussian") {
            const double z = (delta(i, d) - mu[d]) / sigma[d];
            want = -0.5 * z * z - std::log(sigma[d]) - 0.5 * std::log(2 * M_PI);
            EXPECT_NEAR(mean(i, d), mu[d], 1e-12 * (1 + std::fabs(mu[d])));
          } else {
            want = hi[d] > lo[d] ? tn_log_pdf_erf(delta(i, d), mu[d], sigma[d], lo[d], hi[d]) : 0.0;
            EXPECT_NEAR(mean(i, d), std::min(std::max(mu[d], lo[d]), hi[d]), 1e-12);
          }
          ASSERT_NEAR(lp(i, d), want, 1e-9 * (1 + std::fabs(want))) << head << " row " << i << " dim " << d;
          ASSERT_EQ(lp(i, d), lp_sampled(i, d));
        }
      }
      if (lp_first.rows() == 0) lp_first = lp;
      else EXPECT_EQ(lp_first, lp) << "safetensors and npz give the same policy";
    }
  }
}

TEST(MlpPolicy, SpecAndWeightErrorsNameTheFieldOrTensor) {
  const fs::path dir = test::temp_dir("mlp_policy_bad");
  auto sd = random_state_dict(4);
  write_safetensors(dir / "w.safetensors", sd);
  std::ofstream(dir / "nohead.yaml") << "family: mlp\nweights: w.safetensors\nlayers: [net.0, net.2]\nlog_std: log_std\n";
  EXPECT_THROW_MSG(agents::make_policy((dir / "nohead.yaml").string()), ConfigError, "missing key 'head'");
  std::ofstream(dir / "wrong.yaml") << "family: mlp\nweights: w.safetensors\nlayers: [net.0]\nhead: gaussian\nlog_std: log_std\n";
  EXPECT_THROW_MSG(agents::make_policy((dir / "wrong.yaml").string()), ConfigError, "[f1ope.agents.E1762]");
  std::ofstream(dir / "nolog.yaml") << "family: mlp\nweights: w.safetensors\nlayers: [net.0, net.2]\nhead: gaussian\nlog_std: sd\n";
  EXPECT_THROW_MSG(agents::make_policy((dir / "nolog.yaml").string()), ConfigError, "no tensor 'sd'");
}
