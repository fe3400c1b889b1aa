// Versioned binary model files: one or more MLPs plus the normalisation statistics and string
// attributes they were trained with.
//
// Layout (little-endian):
//   header  : magic "F1OPENN\0" (8 bytes) | u32 version | u32 flags (0) | u64 payload bytes |
//             u32 CRC-32 (IEEE 802.3, as zlib) of the payload
//   payload : str kind | u32 #attributes {str key, str value} | u32 #vectors {str name, u64 n,
//             f32[n]} | u32 #nets {str name, u32 input, u32 #hidden, u32 hidden[], u32 output,
//             u64 #params, f32[#params] (Mlp::params() layout)}
//   str     : u32 length + bytes
// Files are written atomically. Loading rejects, with an IoError naming the file: a missing file,
// a foreign magic, another version, a truncated or over-long file, a checksum mismatch, and
// structurally inconsistent payloads; require_net() checks the expected layer shapes. Sizes are
// checked against the bytes left before anything is allocated (layer widths <= 2^20, <= 64
// hidden layers: nn.E1422), and every stored float must be finite (nn.E1421).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "f1ope/nn/mlp.hpp"

namespace f1ope::nn {

inline constexpr std::uint32_t kModelFileVersion = 1;

/// Per-feature affine normalisation x_n = (x - mean) / std, stored with the model.
struct Normalizer {
  VectorXf mean;
  VectorXf std;

  Eigen::Index dim() const { return mean.size(); }
  /// Column statistics of X (`d x n`, n >= 1), population std floored at `min_std`.
  static Normalizer fit(const Eigen::Ref<const MatrixXf>& X, float min_std = 1e-6f);
  /// Identity normaliser of dimension d.
  static Normalizer identity(Eigen::Index d);
  /// X: `d x n` -> normalised / denormalised copy. Throws ShapeError (nn.E040) on a row mismatch.
  MatrixXf normalize(const Eigen::Ref<const MatrixXf>& X) const;
  MatrixXf denormalize(const Eigen::Ref<const MatrixXf>& X) const;
};

/// Contents of one model file.
struct ModelBundle {
  std::string kind;  ///< what the file holds, e.g. "mlp", "dm-ll"
  std::vector<std::pair<std::string, std::string>> attributes;
  std::vector<std::pair<std::string, VectorXf>> vectors;
  std::vector<std::pair<std::string, Mlp>> nets;

  void set_attribute(const std::string& key, const std::string& value);
  /// Value of `key`; throws IoError (nn.E060) naming `source` when absent.
  const std::string& attribute(const std::string& key, const std::string& source = "bundle") const;
  bool has_attribute(const std::string& key) const;

  void set_vector(const std::string& name, VectorXf v);
  const VectorXf& vector(const std::string& name, const std::string& source = "bundle") const;  // nn.E061

  /// Stores a normaliser as the vectors "<name>.mean" and "<name>.std".
  void set_normalizer(const std::string& name, const Normalizer& n);
  Normalizer normalizer(const std::string& name, const std::string& source = "bundle") const;

  void add_net(const std::string& name, Mlp net);
  /// The net called `name`; throws IoError (nn.E062) naming `source` when it is absent or its
  /// shape differs from `expected` (if given).
  const Mlp& net(const std::string& name, const std::string& source = "bundle",
                 const MlpShape* expected = nullptr) const;
};

/// Writes `bundle` atomically to `path`. Throws IoError (io.E00x / nn.E050) on write failure.
void save_bundle(const std::filesystem::path& path, const ModelBundle& bundle);
/// Reads a bundle; throws IoError nn.E051..E059 naming the file (see file comment).
ModelBundle load_bundle(const std::filesystem::path& path);

/// Serialised bytes of a bundle (what save_bundle writes) and the inverse; `source` names the
/// origin in error messages.
std::string encode_bundle(const ModelBundle& bundle);
ModelBundle decode_bundle(const std::string& bytes, const std::string& source);

/// Convenience for a single network with input/output normalisers (kind "mlp").
void save_mlp(const std::filesystem::path& path, const Mlp& net, const Normalizer& input_norm,
              const Normalizer& output_norm);
/// Loads a file written by save_mlp; if `expected` is given, the shape must match (nn.E062).
Mlp load_mlp(const std::filesystem::path& path, Normalizer* input_norm = nullptr, Normalizer* output_norm = nullptr,
             const MlpShape* expected = nullptr);

/// CRC-32 (IEEE, reflected, polynomial 0xEDB88320; zlib's crc32) of a byte range.
std::uint32_t crc32(const void* data, std::size_t size);

}  // namespace f1ope::nn
