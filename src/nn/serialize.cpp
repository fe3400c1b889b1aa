#include "f1ope/nn/serialize.hpp"

#include <array>
#include <cmath>
#include <cstring>
#include <fstream>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"

namespace f1ope::nn {

static_assert(sizeof(float) == 4, "model files store IEEE float32");

namespace {

constexpr char kMagic[8] = {'F', '1', 'O', 'P', 'E', 'N', 'N', '\0'};
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 8 + 4;
constexpr std::uint32_t kMaxLayerWidth = 1u << 20;  // per layer (the thesis nets: 256-1024)
constexpr std::uint32_t kMaxHiddenLayers = 64;

bool host_is_little_endian() {
  const std::uint32_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

class Writer {
 public:
  template <typename T>
  void pod(T v) {
    char buf[sizeof(T)];
    std::memcpy(buf, &v, sizeof(T));
    out_.append(buf, sizeof(T));
  }
  void str(const std::string& s) {
    pod(static_cast<std::uint32_t>(s.size()));
    out_.append(s);
  }
  void floats(const float* p, std::size_t n) {
    if (n > 0) out_.append(reinterpret_cast<const char*>(p), n * sizeof(float));
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(const std::string& bytes, std::size_t pos, const std::string& source)
      : b_(bytes), pos_(pos), source_(source) {}
  template <typename T>
  T pod(const char* what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string str(const char* what) {
    const auto n = pod<std::uint32_t>(what);
    need(n, what);
    std::string s = b_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  /// Bytes left to read: every size field is checked against it before anything is allocated.
  std::size_t remaining() const { return b_.size() - pos_; }
  void floats(float* p, std::uint64_t n, const char* what) {
    if (n > remaining() / sizeof(float)) fail(what);
    if (n == 0) return;  // p may be nullptr (an empty vector): memcpy(nullptr, _, 0) is UB
    std::memcpy(p, b_.data() + pos_, n * sizeof(float));
    pos_ += n * sizeof(float);
    for (std::uint64_t i = 0; i < n; ++i)
      if (!std::isfinite(p[i]))
        F1OPE_THROW(IoError, "nn.E1421", "model file ", source_, ": ", what, " holds a non-finite value (entry ", i,
                    " of ", n, ")");
  }
  std::size_t pos() const { return pos_; }
  [[noreturn]] void fail(const char* what) const {
    F1OPE_THROW(IoError, "nn.E057", "model file ", source_, ": corrupt payload (", what, " runs past byte ", b_.size(),
                ")");
  }

 private:
  void need(std::size_t n, const char* what) const {
    if (n > b_.size() - pos_) fail(what);
  }
  const std::string& b_;
  std::size_t pos_;
  const std::string& source_;
};

}  // namespace

std::uint32_t crc32(const void* data, std::size_t size) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) c = table[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

// --- Normalizer ---

Normalizer Normalizer::fit(const Eigen::Ref<const MatrixXf>& X, float min_std) {
  if (X.cols() < 1) F1OPE_THROW(ShapeError, "nn.E041", "Normalizer::fit: need at least one column, got 0");
  Normalizer n;
  const Eigen::MatrixXd Xd = X.cast<double>();
  const Eigen::VectorXd mean = Xd.rowwise().mean();
  const Eigen::VectorXd var = (Xd.colwise() - mean).array().square().rowwise().mean();
  n.mean = mean.cast<float>();
  n.std = var.array().sqrt().cast<float>().max(min_std);
  return n;
}

Normalizer Normalizer::identity(Eigen::Index d) { return Normalizer{VectorXf::Zero(d), VectorXf::Ones(d)}; }

MatrixXf Normalizer::normalize(const Eigen::Ref<const MatrixXf>& X) const {
  if (X.rows() != dim()) F1OPE_THROW(ShapeError, "nn.E040", "Normalizer: input has ", X.rows(), " rows, expected ", dim());
  return ((X.colwise() - mean).array().colwise() / std.array()).matrix();
}

MatrixXf Normalizer::denormalize(const Eigen::Ref<const MatrixXf>& X) const {
  if (X.rows() != dim()) F1OPE_THROW(ShapeError, "nn.E040", "Normalizer: input has ", X.rows(), " rows, expected ", dim());
  return ((X.array().colwise() * std.array()).matrix().colwise() + mean);
}

// --- ModelBundle ---

void ModelBundle::set_attribute(const std::string& key, const std::string& value) {
  for (auto& kv : attributes)
    if (kv.first == key) {
      kv.second = value;
      return;
    }
  attributes.emplace_back(key, value);
}
bool ModelBundle::has_attribute(const std::string& key) const {
  for (const auto& kv : attributes)
    if (kv.first == key) return true;
  return false;
}
const std::string& ModelBundle::attribute(const std::string& key, const std::string& source) const {
  for (const auto& kv : attributes)
    if (kv.first == key) return kv.second;
  F1OPE_THROW(IoError, "nn.E060", "model file ", source, ": attribute '", key, "' is missing");
}
void ModelBundle::set_vector(const std::string& name, VectorXf v) {
  for (auto& kv : vectors)
    if (kv.first == name) {
      kv.second = std::move(v);
      return;
    }
  vectors.emplace_back(name, std::move(v));
}
const VectorXf& ModelBundle::vector(const std::string& name, const std::string& source) const {
  for (const auto& kv : vectors)
    if (kv.first == name) return kv.second;
  F1OPE_THROW(IoError, "nn.E061", "model file ", source, ": vector '", name, "' is missing");
}
void ModelBundle::set_normalizer(const std::string& name, const Normalizer& n) {
  if (n.mean.size() != n.std.size())
    F1OPE_THROW(ShapeError, "nn.E042", "Normalizer '", name, "': mean has ", n.mean.size(), " entries, std ",
                n.std.size());
  set_vector(name + ".mean", n.mean);
  set_vector(name + ".std", n.std);
}
Normalizer ModelBundle::normalizer(const std::string& name, const std::string& source) const {
  Normalizer n{vector(name + ".mean", source), vector(name + ".std", source)};
  if (n.mean.size() != n.std.size())
    F1OPE_THROW(IoError, "nn.E063", "model file ", source, ": normaliser '", name, "' has ", n.mean.size(),
                " means but ", n.std.size(), " stds");
  return n;
}
void ModelBundle::add_net(const std::string& name, Mlp net) { nets.emplace_back(name, std::move(net)); }
const Mlp& ModelBundle::net(const std::string& name, const std::string& source, const MlpShape* expected) const {
  for (const auto& kv : nets)
    if (kv.first == name) {
      if (expected && kv.second.shape() != *expected)
        F1OPE_THROW(IoError, "nn.E062", "model file ", source, ": network '", name, "' has shape ",
                    kv.second.shape().to_string(), ", expected ", expected->to_string());
      return kv.second;
    }
  F1OPE_THROW(IoError, "nn.E062", "model file ", source, ": network '", name, "' is missing");
}

// --- encoding ---

std::string encode_bundle(const ModelBundle& bundle) {
  if (!host_is_little_endian())
    F1OPE_THROW(IoError, "nn.E050", "model files are little-endian; big-endian hosts are not supported");
  Writer w;
  w.str(bundle.kind);
  w.pod(static_cast<std::uint32_t>(bundle.attributes.size()));
  for (const auto& [k, v] : bundle.attributes) {
    w.str(k);
    w.str(v);
  }
  w.pod(static_cast<std::uint32_t>(bundle.vectors.size()));
  for (const auto& [name, v] : bundle.vectors) {
    w.str(name);
    w.pod(static_cast<std::uint64_t>(v.size()));
    w.floats(v.data(), static_cast<std::size_t>(v.size()));
  }
  w.pod(static_cast<std::uint32_t>(bundle.nets.size()));
  for (const auto& [name, net] : bundle.nets) {
    w.str(name);
    const MlpShape& s = net.shape();
    w.pod(static_cast<std::uint32_t>(s.input));
    w.pod(static_cast<std::uint32_t>(s.hidden.size()));
    for (int h : s.hidden) w.pod(static_cast<std::uint32_t>(h));
    w.pod(static_cast<std::uint32_t>(s.output));
    w.pod(static_cast<std::uint64_t>(net.num_params()));
    w.floats(net.params().data(), static_cast<std::size_t>(net.num_params()));
  }
  const std::string payload = std::move(w.bytes());
  Writer h;
  for (char c : kMagic) h.pod(c);
  h.pod(kModelFileVersion);
  h.pod(static_cast<std::uint32_t>(0));
  h.pod(static_cast<std::uint64_t>(payload.size()));
  h.pod(crc32(payload.data(), payload.size()));
  return h.bytes() + payload;
}

ModelBundle decode_bundle(const std::string& bytes, const std::string& source) {
  if (!host_is_little_endian())
    F1OPE_THROW(IoError, "nn.E050", "model files are little-endian; big-endian hosts are not supported");
  if (bytes.size() < kHeaderBytes || std::memcmp(bytes.data(), kMagic, 8) != 0)
    F1OPE_THROW(IoError, "nn.E052", "model file ", source, ": not an f1ope model file (bad magic or shorter than the ",
                kHeaderBytes, "-byte header)");
  Reader hr(bytes, 8, source);
  const auto version = hr.pod<std::uint32_t>("version");
  if (version != kModelFileVersion)
    F1OPE_THROW(IoError, "nn.E053", "model file ", source, ": format version ", version, ", this build reads version ",
                kModelFileVersion);
  (void)hr.pod<std::uint32_t>("flags");
  const auto payload_size = hr.pod<std::uint64_t>("payload size");
  const auto crc = hr.pod<std::uint32_t>("checksum");
  const std::uint64_t have = bytes.size() - kHeaderBytes;
  if (have != payload_size)
    F1OPE_THROW(IoError, "nn.E054", "model file ", source, ": ", have < payload_size ? "truncated" : "trailing bytes",
                " (payload ", have, " bytes, header says ", payload_size, ")");
  const std::uint32_t got_crc = crc32(bytes.data() + kHeaderBytes, payload_size);
  if (got_crc != crc)
    F1OPE_THROW(IoError, "nn.E055", "model file ", source, ": checksum mismatch (stored ", crc, ", computed ",
                got_crc, "); the file is corrupt");
  Reader r(bytes, kHeaderBytes, source);
  ModelBundle b;
  b.kind = r.str("kind");
  const auto na = r.pod<std::uint32_t>("attribute count");
  for (std::uint32_t i = 0; i < na; ++i) {
    std::string k = r.str("attribute key");
    std::string v = r.str("attribute value");
    b.attributes.emplace_back(std::move(k), std::move(v));
  }
  const auto nv = r.pod<std::uint32_t>("vector count");
  for (std::uint32_t i = 0; i < nv; ++i) {
    std::string name = r.str("vector name");
    const auto n = r.pod<std::uint64_t>("vector length");
    if (n > r.remaining() / sizeof(float)) r.fail("vector data");
    VectorXf v(static_cast<Eigen::Index>(n));
    r.floats(v.data(), n, "vector data");
    b.vectors.emplace_back(std::move(name), std::move(v));
  }
  const auto nn = r.pod<std::uint32_t>("network count");
  for (std::uint32_t i = 0; i < nn; ++i) {
    std::string name = r.str("network name");
    MlpShape s;
    // Every layer size is bounded and the parameter count is computed in 64 bits and checked
    // against the bytes left before the network is allocated (a 3 KB file may claim 1e10).
    auto layer = [&](const char* what) {
      const auto v = r.pod<std::uint32_t>(what);
      if (v < 1 || v > kMaxLayerWidth)
        F1OPE_THROW(IoError, "nn.E1422", "model file ", source, ": network '", name, "' ", what, " ", v,
                    " is outside [1, ", kMaxLayerWidth, "]");
      return static_cast<int>(v);
    };
    s.input = layer("input size");
    const auto nh = r.pod<std::uint32_t>("hidden layer count");
    if (nh > kMaxHiddenLayers)
      F1OPE_THROW(IoError, "nn.E1422", "model file ", source, ": network '", name, "' has ", nh,
                  " hidden layers, at most ", kMaxHiddenLayers, " are allowed");
    for (std::uint32_t k = 0; k < nh; ++k) s.hidden.push_back(layer("hidden size"));
    s.output = layer("output size");
    const auto np = r.pod<std::uint64_t>("parameter count");
    std::uint64_t need = 0, prev = static_cast<std::uint64_t>(s.input);
    for (std::size_t k = 0; k <= s.hidden.size(); ++k) {
      const auto next = static_cast<std::uint64_t>(k < s.hidden.size() ? s.hidden[k] : s.output);
      need += prev * next + next;  // < 2^64: widths <= 2^20, layers <= 64
      prev = next;
    }
    if (np != need)
      F1OPE_THROW(IoError, "nn.E056", "model file ", source, ": network '", name, "' of shape ", s.to_string(),
                  " stores ", np, " parameters, the shape needs ", need);
    if (np > r.remaining() / sizeof(float))
      F1OPE_THROW(IoError, "nn.E1422", "model file ", source, ": network '", name, "' claims ", np,
                  " parameters but only ", r.remaining(), " bytes follow");
    Mlp net(s);
    r.floats(net.mutable_params().data(), np, "network parameters");
    b.nets.emplace_back(std::move(name), std::move(net));
  }
  if (r.pos() != bytes.size())
    F1OPE_THROW(IoError, "nn.E058", "model file ", source, ": ", bytes.size() - r.pos(),
                " unparsed bytes after the last network");
  return b;
}

void save_bundle(const std::filesystem::path& path, const ModelBundle& bundle) {
  write_file_atomically(path, encode_bundle(bundle));
}

ModelBundle load_bundle(const std::filesystem::path& path) {
  std::string bytes;
  try {
    bytes = read_file(path);  // refuses directories and devices
  } catch (const IoError& e) {
    F1OPE_THROW(IoError, "nn.E051", "model file ", path, ": cannot read (", e.what(), ")");
  }
  return decode_bundle(bytes, path.string());
}

void save_mlp(const std::filesystem::path& path, const Mlp& net, const Normalizer& input_norm,
              const Normalizer& output_norm) {
  if (input_norm.dim() != net.input_dim() || output_norm.dim() != net.output_dim())
    F1OPE_THROW(ShapeError, "nn.E043", "save_mlp ", path, ": normalisers have dims ", input_norm.dim(), "/",
                output_norm.dim(), ", network ", net.shape().to_string());
  ModelBundle b;
  b.kind = "mlp";
  b.set_normalizer("input", input_norm);
  b.set_normalizer("output", output_norm);
  b.add_net("net", net);
  save_bundle(path, b);
}

Mlp load_mlp(const std::filesystem::path& path, Normalizer* input_norm, Normalizer* output_norm,
             const MlpShape* expected) {
  ModelBundle b = load_bundle(path);
  const std::string src = path.string();
  if (b.kind != "mlp")
    F1OPE_THROW(IoError, "nn.E059", "model file ", src, ": holds a '", b.kind, "' model, expected 'mlp'");
  const Mlp& net = b.net("net", src, expected);
  const Normalizer in = b.normalizer("input", src), out = b.normalizer("output", src);
  if (in.dim() != net.input_dim() || out.dim() != net.output_dim())
    F1OPE_THROW(IoError, "nn.E063", "model file ", src, ": normaliser dims ", in.dim(), "/", out.dim(),
                " do not match network ", net.shape().to_string());
  if (input_norm) *input_norm = in;
  if (output_norm) *output_norm = out;
  return net;
}

}  // namespace f1ope::nn
