#include "f1ope/agents/tensor_file.hpp"

#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "f1ope/core/error.hpp"

namespace f1ope::agents {

std::int64_t Tensor::size() const {
  std::int64_t n = 1;
  for (std::int64_t d : shape) n *= d;
  return n;
}

namespace {

std::string read_all(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) F1OPE_THROW(IoError, "agents.E1756", path.string(), ": cannot open tensor file");
  std::ostringstream os;
  os << in.rdbuf();
  if (in.bad()) F1OPE_THROW(IoError, "agents.E1756", path.string(), ": read error");
  return os.str();
}

std::uint64_t le(const char* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(p[i]);
  return v;
}

double half_to_double(std::uint16_t h) {
  const int sign = h >> 15, exp = (h >> 10) & 0x1f, frac = h & 0x3ff;
  double v;
  if (exp == 0) v = std::ldexp(frac, -24);
  else if (exp == 31) v = frac ? NAN : INFINITY;
  else v = std::ldexp(frac + 1024, exp - 25);
  return sign ? -v : v;
}

// Element decoders: kind f (float), i (signed), u (unsigned), b (bfloat16); little-endian bytes.
bool decode(const char* p, char kind, int bytes, std::int64_t n, std::vector<double>* out) {
  out->resize(static_cast<std::size_t>(n));
  for (std::int64_t k = 0; k < n; ++k) {
    const char* e = p + k * bytes;
    const std::uint64_t raw = le(e, bytes);
    double v;
    if (kind == 'f' && bytes == 8) {
      std::memcpy(&v, &raw, 8);
    } else if (kind == 'f' && bytes == 4) {
      const std::uint32_t r = static_cast<std::uint32_t>(raw);
      float f;
      std::memcpy(&f, &r, 4);
      v = f;
    } else if (kind == 'f' && bytes == 2) {
      v = half_to_double(static_cast<std::uint16_t>(raw));
    } else if (kind == 'b' && bytes == 2) {
      const std::uint32_t r = static_cast<std::uint32_t>(raw) << 16;
      float f;
      std::memcpy(&f, &r, 4);
      v = f;
    } else if (kind == 'i') {
      const int shift = 64 - 8 * bytes;
      v = static_cast<double>(static_cast<std::int64_t>(raw << shift) >> shift);
    } else if (kind == 'u') {
      v = static_cast<double>(raw);
    } else {
      return false;
    }
    (*out)[static_cast<std::size_t>(k)] = v;
  }
  return true;
}

// safetensors dtype -> (kind, bytes).
bool safetensors_dtype(const std::string& d, char* kind, int* bytes) {
  static const std::map<std::string, std::pair<char, int>> table = {
      {"F64", {'f', 8}}, {"F32", {'f', 4}}, {"F16", {'f', 2}}, {"BF16", {'b', 2}}, {"I64", {'i', 8}},
      {"I32", {'i', 4}}, {"I16", {'i', 2}}, {"I8", {'i', 1}},  {"U8", {'u', 1}},  {"BOOL", {'u', 1}}};
  const auto it = table.find(d);
  if (it == table.end()) return false;
  *kind = it->second.first;
  *bytes = it->second.second;
  return true;
}

// --- .npy -------------------------------------------------------------------------------------

// Value of key `key` in the Python-literal header dict ('descr': '<f4', 'shape': (3, 4), ...).
std::string npy_field(const std::string& h, const std::string& key) {
  const std::size_t k = h.find("'" + key + "'");
  if (k == std::string::npos) return {};
  std::size_t p = h.find(':', k);
  if (p == std::string::npos) return {};
  ++p;
  while (p < h.size() && h[p] == ' ') ++p;
  if (p >= h.size()) return {};
  char close = 0;
  if (h[p] == '\'') close = '\'';
  else if (h[p] == '(') close = ')';
  if (close) {
    const std::size_t e = h.find(close, p + 1);
    return e == std::string::npos ? std::string() : h.substr(p, e - p + 1);
  }
  std::size_t e = p;
  while (e < h.size() && h[e] != ',' && h[e] != '}') ++e;
  return h.substr(p, e - p);
}

Tensor parse_npy(const std::string& data, const std::string& where) {
  const auto bad = [&](const std::string& what) { F1OPE_THROW(IoError, "agents.E1758", where, ": ", what); };
  if (data.size() < 10 || data.compare(0, 6, "\x93NUMPY") != 0) bad("not a .npy array (no \\x93NUMPY magic)");
  const int major = static_cast<unsigned char>(data[6]);
  const std::size_t len_bytes = major == 1 ? 2 : 4;
  if (major < 1 || major > 3 || data.size() < 8 + len_bytes) bad("unsupported .npy version " + std::to_string(major));
  const std::size_t hlen = le(data.data() + 8, static_cast<int>(len_bytes));
  const std::size_t off = 8 + len_bytes + hlen;
  if (off > data.size()) bad("header longer than the member");
  const std::string h = data.substr(8 + len_bytes, hlen);
  std::string descr = npy_field(h, "descr"), fortran = npy_field(h, "fortran_order"), shape = npy_field(h, "shape");
  if (descr.size() < 5 || shape.empty()) bad("header without descr / shape: " + h);
  descr = descr.substr(1, descr.size() - 2);  // strip quotes: "<f4"
  const char order = descr[0];
  char kind = descr[1];
  const int bytes = std::atoi(descr.c_str() + 2);
  if (order == '>' && bytes > 1) bad("big-endian dtype '" + descr + "' (save little-endian arrays)");
  if (kind == 'b') kind = 'u';  // numpy bool
  Tensor t;
  std::string dims = shape.substr(1, shape.size() - 2);
  std::istringstream ds(dims);
  std::string tok;
  while (std::getline(ds, tok, ',')) {
    const auto first = tok.find_first_not_of(' ');
    if (first == std::string::npos) continue;
    char* end = nullptr;
    const long long v = std::strtoll(tok.c_str() + first, &end, 10);
    if (v < 0) bad("negative dimension in shape " + shape);
    t.shape.push_back(v);
  }
  const std::int64_t n = t.size();
  if (bytes <= 0 || n < 0 || static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(bytes) > data.size() - off)
    bad("data shorter than shape " + shape + " x " + descr);
  if (!decode(data.data() + off, kind, bytes, n, &t.values)) bad("unsupported dtype '" + descr + "'");
  if (fortran.find("True") != std::string::npos && t.shape.size() >= 2) {  // column-major -> row-major
    std::vector<double> c(t.values.size());
    std::vector<std::int64_t> idx(t.shape.size(), 0);
    for (std::int64_t k = 0; k < n; ++k) {
      // k is the Fortran linear index of idx; compute the C index.
      std::int64_t ci = 0;
      for (std::size_t d = 0; d < t.shape.size(); ++d) ci = ci * t.shape[d] + idx[d];
      c[static_cast<std::size_t>(ci)] = t.values[static_cast<std::size_t>(k)];
      for (std::size_t d = 0; d < t.shape.size(); ++d) {
        if (++idx[d] < t.shape[d]) break;
        idx[d] = 0;
      }
    }
    t.values = std::move(c);
  }
  return t;
}

}  // namespace

TensorMap read_safetensors(const std::filesystem::path& path) {
  const std::string data = read_all(path);
  const std::string file = path.string();
  if (data.size() < 8) F1OPE_THROW(IoError, "agents.E1757", file, ": shorter than the 8-byte header length");
  const std::uint64_t hlen = le(data.data(), 8);
  if (hlen > data.size() - 8) F1OPE_THROW(IoError, "agents.E1757", file, ": header length ", hlen, " beyond the file");
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(data.substr(8, hlen));
  } catch (const nlohmann::json::exception& e) {
    F1OPE_THROW(IoError, "agents.E1757", file, ": header is not JSON (", e.what(), ")");
  }
  if (!header.is_object()) F1OPE_THROW(IoError, "agents.E1757", file, ": header is not a JSON object");
  const std::size_t base = 8 + hlen;
  TensorMap out;
  for (const auto& item : header.items()) {
    const std::string name = item.key();  // not a structured binding: C++17 lambdas cannot capture those
    const nlohmann::json& info = item.value();
    if (name == "__metadata__") continue;
    const auto bad = [&](const std::string& what) { F1OPE_THROW(IoError, "agents.E1757", file, ": tensor '", name, "': ", what); };
    if (!info.is_object() || !info.contains("dtype") || !info.contains("shape") || !info.contains("data_offsets"))
      bad("needs dtype, shape and data_offsets");
    char kind;
    int bytes;
    if (!info["dtype"].is_string() || !safetensors_dtype(info["dtype"].get<std::string>(), &kind, &bytes))
      bad("unsupported dtype " + info["dtype"].dump());
    Tensor t;
    if (!info["shape"].is_array()) bad("shape is not a list");
    for (const auto& d : info["shape"]) {
      if (!d.is_number_unsigned()) bad("shape entry " + d.dump() + " is not a non-negative integer");
      t.shape.push_back(d.get<std::int64_t>());
    }
    const auto& off = info["data_offsets"];
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
      bad("data_offsets is not [begin, end]");
    const std::uint64_t b = off[0].get<std::uint64_t>(), e = off[1].get<std::uint64_t>();
    if (b > e || e > data.size() - base) bad("data_offsets outside the file");
    const std::int64_t n = t.size();
    if (static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(bytes) != e - b)
      bad("data_offsets span " + std::to_string(e - b) + " bytes, shape x dtype needs " + std::to_string(n * bytes));
    decode(data.data() + base + b, kind, bytes, n, &t.values);
    out.emplace(name, std::move(t));
  }
  return out;
}

TensorMap read_npz(const std::filesystem::path& path) {
  const std::string z = read_all(path);
  const std::string file = path.string();
  const auto bad = [&](const std::string& what) { F1OPE_THROW(IoError, "agents.E1758", file, ": ", what); };
  // End of central directory (the last "PK\5\6" within the last 64 KiB + 22 bytes).
  if (z.size() < 22) bad("not a zip archive (too short)");
  std::size_t eocd = std::string::npos;
  for (std::size_t p = z.size() - 22 + 1; p-- > 0 && z.size() - p <= 65557;)
    if (z.compare(p, 4, "PK\x05\x06") == 0) {
      eocd = p;
      break;
    }
  if (eocd == std::string::npos) bad("not a zip archive (no end of central directory)");
  std::uint64_t entries = le(z.data() + eocd + 10, 2), cd_offset = le(z.data() + eocd + 16, 4);
  if (entries == 0xFFFF || cd_offset == 0xFFFFFFFF) {  // zip64: the locator just before the EOCD
    if (eocd < 20 || z.compare(eocd - 20, 4, "PK\x06\x07") != 0) bad("zip64 archive without its locator");
    const std::uint64_t z64 = le(z.data() + eocd - 20 + 8, 8);
    if (z64 + 56 > z.size() || z.compare(z64, 4, "PK\x06\x06") != 0) bad("bad zip64 end of central directory");
    entries = le(z.data() + z64 + 32, 8);
    cd_offset = le(z.data() + z64 + 48, 8);
  }
  TensorMap out;
  std::size_t p = cd_offset;
  for (std::uint64_t k = 0; k < entries; ++k) {
    if (p + 46 > z.size() || z.compare(p, 4, "PK\x01\x02") != 0) bad("bad central directory entry " + std::to_string(k));
    const std::uint64_t method = le(z.data() + p + 10, 2);
    std::uint64_t csize = le(z.data() + p + 20, 4), usize = le(z.data() + p + 24, 4);
    const std::size_t nlen = le(z.data() + p + 28, 2), xlen = le(z.data() + p + 30, 2), clen = le(z.data() + p + 32, 2);
    std::uint64_t local = le(z.data() + p + 42, 4);
    if (p + 46 + nlen + xlen + clen > z.size()) bad("central directory entry beyond the file");
    std::string name = z.substr(p + 46, nlen);
    // zip64 extra field (id 1): the 0xFFFFFFFF fields in order usize, csize, local offset.
    for (std::size_t x = p + 46 + nlen; x + 4 <= p + 46 + nlen + xlen;) {
      const std::uint64_t id = le(z.data() + x, 2), sz = le(z.data() + x + 2, 2);
      if (id == 1) {
        std::size_t q = x + 4;
        if (usize == 0xFFFFFFFF && q + 8 <= x + 4 + sz) usize = le(z.data() + q, 8), q += 8;
        if (csize == 0xFFFFFFFF && q + 8 <= x + 4 + sz) csize = le(z.data() + q, 8), q += 8;
        if (local == 0xFFFFFFFF && q + 8 <= x + 4 + sz) local = le(z.data() + q, 8), q += 8;
      }
      x += 4 + sz;
    }
    p += 46 + nlen + xlen + clen;
    if (method != 0)
      F1OPE_THROW(IoError, "agents.E1759", file, ": member '", name, "' is compressed (method ", method,
                  "); only stored members are read: save with numpy.savez, not savez_compressed");
    if (local + 30 > z.size() || z.compare(local, 4, "PK\x03\x04") != 0) bad("bad local header of '" + name + "'");
    const std::size_t data = local + 30 + le(z.data() + local + 26, 2) + le(z.data() + local + 28, 2);
    if (csize != usize || data + usize > z.size()) bad("member '" + name + "' extends beyond the file");
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0) name.resize(name.size() - 4);
    out.emplace(name, parse_npy(z.substr(data, usize), file + ": member '" + name + "'"));
  }
  return out;
}

TensorMap read_tensor_file(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".safetensors") return read_safetensors(path);
  if (ext == ".npz") return read_npz(path);
  F1OPE_THROW(IoError, "agents.E1760", path.string(), ": unknown tensor file type '", ext, "' (expected .safetensors or .npz)");
}

}  // namespace f1ope::agents
