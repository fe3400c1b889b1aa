// Named-tensor files written by other tools, read without them (issue 19: PyTorch policies
// saved as a state_dict, read without PyTorch):
//   - safetensors: an 8-byte little-endian header length, a JSON header {name: {"dtype",
//     "shape", "data_offsets": [begin, end]}, "__metadata__": {...}}, then the raw little-endian
//     tensor bytes (https://github.com/huggingface/safetensors, format description);
//   - .npz (numpy.savez): a zip archive of .npy files, one per tensor. Only stored (uncompressed)
//     members are read — what numpy.savez writes; numpy.savez_compressed's deflated members are
//     refused (agents.E1759) — zip64 entries included. .npy: the "\x93NUMPY" magic, version 1-3,
//     a Python-literal header {'descr', 'fortran_order', 'shape'}, then the data.
// Element types F64/F32/F16/BF16 and the integer types are converted to double; row-major
// (C-order) layout (Fortran-order .npy arrays are transposed into it).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace f1ope::agents {

struct Tensor {
  std::vector<std::int64_t> shape;  ///< empty: a scalar
  std::vector<double> values;       ///< row-major
  std::int64_t size() const;        ///< product of shape (1 for a scalar)
};

using TensorMap = std::map<std::string, Tensor>;

/// Reads a .safetensors file. IoError agents.E1756 (unreadable), agents.E1757 (malformed header,
/// offsets outside the file, unknown dtype, size mismatch), naming the file and the tensor.
TensorMap read_safetensors(const std::filesystem::path& path);
/// Reads a .npz file (stored members only). IoError agents.E1756 (unreadable), agents.E1758
/// (malformed zip or .npy), agents.E1759 (a compressed member), naming the file and the member.
/// Member names lose their ".npy" suffix.
TensorMap read_npz(const std::filesystem::path& path);
/// By extension: .safetensors or .npz; IoError agents.E1760 otherwise.
TensorMap read_tensor_file(const std::filesystem::path& path);

}  // namespace f1ope::agents
