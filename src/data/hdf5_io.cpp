// HDF5 (libhdf5 1.10 C API) reader/writer of the dataset layout documented in docs/dataset.md.
#include "f1ope/data/hdf5_io.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <type_traits>
#include <utility>
#include <vector>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"

namespace f1ope::data {

namespace fs = std::filesystem;

namespace {

constexpr const char* kFormatName = "f1ope.dataset";

// --- HDF5 plumbing -------------------------------------------------------------------------

/// Owning hid_t with its close function (move-only).
class Hid {
 public:
  Hid() = default;
  Hid(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  Hid(Hid&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), close_(o.close_) {}
  Hid& operator=(Hid&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      close_ = o.close_;
    }
    return *this;
  }
  ~Hid() { reset(); }
  void reset() {
    if (id_ >= 0 && close_) close_(id_);
    id_ = H5I_INVALID_HID;
  }
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  /// Gives up ownership without closing.
  hid_t release() { return std::exchange(id_, H5I_INVALID_HID); }

 private:
  hid_t id_ = H5I_INVALID_HID;
  herr_t (*close_)(hid_t) = nullptr;
};

/// Silences HDF5's automatic error printing for this thread (the error stack is per-thread).
void silence_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

herr_t collect_error(unsigned n, const H5E_error2_t* e, void* data) {
  auto* out = static_cast<std::vector<std::string>*>(data);
  if (n < 4 && e && e->desc && e->desc[0]) out->push_back(e->desc);
  return 0;
}

/// The top messages of HDF5's error stack (then cleared), e.g. "unable to open file; ...".
std::string hdf5_detail() {
  std::vector<std::string> msgs;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, collect_error, &msgs);
  H5Eclear2(H5E_DEFAULT);
  std::string s;
  for (size_t i = 0; i < msgs.size(); ++i) s += (i ? "; " : "") + msgs[i];
  return s.empty() ? std::string("HDF5 error") : s;
}

std::string shape_str(const std::vector<hsize_t>& dims) {
  std::ostringstream os;
  os << "(";
  for (size_t i = 0; i < dims.size(); ++i) os << (i ? ", " : "") << dims[i];
  if (dims.size() == 1) os << ",";
  os << ")";
  return os.str();
}

/// The element kinds stored in the file.
enum class Kind { kF64, kF32, kI32, kI64, kU8, kU64, kString };

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::kF64: return "float64";
    case Kind::kF32: return "float32";
    case Kind::kI32: return "int32";
    case Kind::kI64: return "int64";
    case Kind::kU8: return "uint8";
    case Kind::kU64: return "uint64";
    case Kind::kString: return "string";
  }
  return "?";
}

hid_t native_type(Kind k) {
  switch (k) {
    case Kind::kF64: return H5T_NATIVE_DOUBLE;
    case Kind::kF32: return H5T_NATIVE_FLOAT;
    case Kind::kI32: return H5T_NATIVE_INT32;
    case Kind::kI64: return H5T_NATIVE_INT64;
    case Kind::kU8: return H5T_NATIVE_UINT8;
    case Kind::kU64: return H5T_NATIVE_UINT64;
    case Kind::kString: break;
  }
  return H5T_C_S1;
}

/// Little-endian file type of a kind (fixed so files are identical on every host).
hid_t file_type(Kind k) {
  switch (k) {
    case Kind::kF64: return H5T_IEEE_F64LE;
    case Kind::kF32: return H5T_IEEE_F32LE;
    case Kind::kI32: return H5T_STD_I32LE;
    case Kind::kI64: return H5T_STD_I64LE;
    case Kind::kU8: return H5T_STD_U8LE;
    case Kind::kU64: return H5T_STD_U64LE;
    case Kind::kString: break;
  }
  return H5T_C_S1;
}

/// Describes a file datatype, e.g. "float32", "int16", "string", "compound".
std::string describe_type(hid_t t) {
  const H5T_class_t c = H5Tget_class(t);
  const size_t sz = H5Tget_size(t);
  switch (c) {
    case H5T_FLOAT: return "float" + std::to_string(8 * sz);
    case H5T_INTEGER:
      return std::string(H5Tget_sign(t) == H5T_SGN_NONE ? "uint" : "int") + std::to_string(8 * sz);
    case H5T_STRING: return "string";
    case H5T_COMPOUND: return "compound";
    case H5T_ENUM: return "enum";
    case H5T_ARRAY: return "array";
    default: return "class " + std::to_string(static_cast<int>(c));
  }
}

bool type_matches(hid_t t, Kind k) {
  const H5T_class_t c = H5Tget_class(t);
  const size_t sz = H5Tget_size(t);
  switch (k) {
    case Kind::kF64: return c == H5T_FLOAT && sz == 8;
    case Kind::kF32: return c == H5T_FLOAT && sz == 4;
    case Kind::kI32: return c == H5T_INTEGER && sz == 4 && H5Tget_sign(t) == H5T_SGN_2;
    case Kind::kI64: return c == H5T_INTEGER && sz == 8 && H5Tget_sign(t) == H5T_SGN_2;
    case Kind::kU8: return c == H5T_INTEGER && sz == 1 && H5Tget_sign(t) == H5T_SGN_NONE;
    case Kind::kU64: return c == H5T_INTEGER && sz == 8 && H5Tget_sign(t) == H5T_SGN_NONE;
    case Kind::kString: return c == H5T_STRING;
  }
  return false;
}

Hid vlen_string_type() {
  Hid t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t.get(), H5T_VARIABLE);
  H5Tset_cset(t.get(), H5T_CSET_UTF8);
  return t;
}

// --- writer -------------------------------------------------------------------------------

class Writer {
 public:
  Writer(const fs::path& final_path, const fs::path& tmp, const WriteOptions& opt)
      : final_(final_path.string()), opt_(opt) {
    Hid fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
    H5Pset_obj_track_times(fcpl.get(), 0);  // deterministic bytes: no timestamps
    Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG);
    file_ = Hid(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()), H5Fclose);
    if (!file_.valid()) fail("data.E101", "cannot create HDF5 file " + tmp.string());
    gcpl_ = Hid(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
    H5Pset_obj_track_times(gcpl_.get(), 0);
  }

  [[noreturn]] void fail(const char* id, const std::string& what) {
    F1OPE_THROW(IoError, id, "writing ", final_, ": ", what, ": ", hdf5_detail());
  }

  void group(const std::string& path) {
    Hid g(H5Gcreate2(file_.get(), path.c_str(), H5P_DEFAULT, gcpl_.get(), H5P_DEFAULT), H5Gclose);
    if (!g.valid()) fail("data.E102", "cannot create group " + path);
  }

  /// Writes a dense row-major array of rows x cols (cols == 0: a 1-D array of `rows`).
  void array(const std::string& path, Kind kind, const void* data, hsize_t rows, hsize_t cols,
             const char* units = nullptr) {
    std::vector<hsize_t> dims{rows};
    if (cols > 0) dims.push_back(cols);
    Hid space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
    Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    H5Pset_obj_track_times(dcpl.get(), 0);
    if (rows > 0) {
      const hsize_t row_bytes = H5Tget_size(native_type(kind)) * std::max<hsize_t>(cols, 1);
      std::vector<hsize_t> chunk = dims;
      chunk[0] = std::clamp<hsize_t>(262144 / row_bytes, 1, rows);
      H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
      if (opt_.compression_level > 0) {
        H5Pset_shuffle(dcpl.get());
        H5Pset_deflate(dcpl.get(), static_cast<unsigned>(opt_.compression_level));
      }
      H5Pset_fletcher32(dcpl.get());
    }
    Hid ds(H5Dcreate2(file_.get(), path.c_str(), file_type(kind), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
           H5Dclose);
    if (!ds.valid()) fail("data.E103", "cannot create dataset " + path);
    if (rows > 0 && H5Dwrite(ds.get(), native_type(kind), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
      fail("data.E104", "cannot write dataset " + path);
    if (units) string_attr(ds.get(), "units", units, path);
    done(path);
  }

  void strings(const std::string& path, const std::vector<std::string>& values) {
    const hsize_t n = values.size();
    Hid space(H5Screate_simple(1, &n, nullptr), H5Sclose);
    Hid type = vlen_string_type();
    Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    H5Pset_obj_track_times(dcpl.get(), 0);
    Hid ds(H5Dcreate2(file_.get(), path.c_str(), type.get(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
           H5Dclose);
    if (!ds.valid()) fail("data.E103", "cannot create dataset " + path);
    std::vector<const char*> ptrs;
    for (const std::string& v : values) ptrs.push_back(v.c_str());
    if (n > 0 && H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()) < 0)
      fail("data.E104", "cannot write dataset " + path);
    done(path);
  }

  void string_attr(hid_t obj, const char* name, const std::string& value, const std::string& where = "/") {
    Hid space(H5Screate(H5S_SCALAR), H5Sclose);
    Hid type = vlen_string_type();
    Hid a(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    const char* p = value.c_str();
    if (!a.valid() || H5Awrite(a.get(), type.get(), &p) < 0)
      fail("data.E105", std::string("cannot write attribute ") + name + " of " + where);
  }

  template <typename T>
  void scalar_attr(const char* name, Kind kind, T value) {
    Hid space(H5Screate(H5S_SCALAR), H5Sclose);
    Hid a(H5Acreate2(file_.get(), name, file_type(kind), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.valid() || H5Awrite(a.get(), native_type(kind), &value) < 0)
      fail("data.E105", std::string("cannot write attribute ") + name);
  }

  hid_t file() const { return file_.get(); }

  void close() {
    if (H5Fflush(file_.get(), H5F_SCOPE_GLOBAL) < 0) fail("data.E106", "cannot flush file");
    gcpl_.reset();
    if (H5Fclose(file_.release()) < 0) fail("data.E106", "cannot close file");
  }

 private:
  void done(const std::string& path) {
    if (opt_.on_dataset_written) opt_.on_dataset_written(path);
  }
  std::string final_;
  const WriteOptions& opt_;
  Hid file_;
  Hid gcpl_;
};

// --- reader -------------------------------------------------------------------------------

class Reader {
 public:
  explicit Reader(const fs::path& path) : file_name_(path.string()) {
    std::error_code ec;
    if (!fs::exists(path, ec)) F1OPE_THROW(IoError, "data.E110", "dataset file ", file_name_, " does not exist");
    if (fs::is_directory(path, ec)) F1OPE_THROW(IoError, "data.E110", "dataset path ", file_name_, " is a directory");
    const htri_t is = H5Fis_hdf5(path.c_str());
    if (is <= 0)
      F1OPE_THROW(IoError, "data.E111", "dataset file ", file_name_,
                  " is not an HDF5 file (or its header is corrupt): ", hdf5_detail());
    Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG);
    file_ = Hid(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose);
    if (!file_.valid())
      F1OPE_THROW(IoError, "data.E111", "cannot open dataset file ", file_name_,
                  " (truncated or corrupt HDF5 file): ", hdf5_detail());
  }

  [[noreturn]] void fail(const char* id, const std::string& what) {
    F1OPE_THROW(IoError, id, "dataset file ", file_name_, ": ", what);
  }

  bool has_attr(const char* name) { return H5Aexists(file_.get(), name) > 0; }

  void check_schema() {
    if (!has_attr("format"))
      fail("data.E112", "not an f1ope dataset (HDF5 file without the root attribute 'format' = \"" +
                            std::string(kFormatName) + "\")");
    const std::string fmt = string_attr("format");
    if (fmt != kFormatName)
      fail("data.E112", "not an f1ope dataset (root attribute 'format' is \"" + fmt + "\", expected \"" +
                            kFormatName + "\")");
    const long long v = int_attr("schema_version");
    if (v != kSchemaVersion)
      fail("data.E113", "unsupported schema_version " + std::to_string(v) + " (this build reads version " +
                            std::to_string(kSchemaVersion) + ")");
  }

  Hid open_attr(const char* name) {
    if (!has_attr(name)) fail("data.E114", std::string("missing root attribute '") + name + "'");
    Hid a(H5Aopen(file_.get(), name, H5P_DEFAULT), H5Aclose);
    if (!a.valid()) fail("data.E117", std::string("cannot open root attribute '") + name + "': " + hdf5_detail());
    return a;
  }

  std::string string_attr(const char* name) {
    Hid a = open_attr(name);
    Hid t(H5Aget_type(a.get()), H5Tclose);
    if (H5Tget_class(t.get()) != H5T_STRING)
      fail("data.E116", std::string("root attribute '") + name + "' has type " + describe_type(t.get()) +
                            ", expected string");
    Hid space(H5Aget_space(a.get()), H5Sclose);
    if (H5Sget_simple_extent_npoints(space.get()) != 1)
      fail("data.E115", std::string("root attribute '") + name + "' must be a scalar string");
    if (H5Tis_variable_str(t.get()) > 0) {
      Hid mt = vlen_string_type();
      char* p = nullptr;
      if (H5Aread(a.get(), mt.get(), &p) < 0)
        fail("data.E117", std::string("cannot read root attribute '") + name + "': " + hdf5_detail());
      std::string s = p ? p : "";
      if (p) H5free_memory(p);
      return s;
    }
    const size_t sz = H5Tget_size(t.get());
    Hid mt(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mt.get(), sz);
    std::vector<char> buf(sz + 1, '\0');
    if (H5Aread(a.get(), mt.get(), buf.data()) < 0)
      fail("data.E117", std::string("cannot read root attribute '") + name + "': " + hdf5_detail());
    return std::string(buf.data(), strnlen(buf.data(), sz));
  }

  long long int_attr(const char* name) {
    Hid a = open_attr(name);
    Hid t(H5Aget_type(a.get()), H5Tclose);
    if (H5Tget_class(t.get()) != H5T_INTEGER)
      fail("data.E116", std::string("root attribute '") + name + "' has type " + describe_type(t.get()) +
                            ", expected an integer");
    Hid space(H5Aget_space(a.get()), H5Sclose);
    if (H5Sget_simple_extent_npoints(space.get()) != 1)
      fail("data.E115", std::string("root attribute '") + name + "' must be a scalar");
    if (H5Tget_sign(t.get()) == H5T_SGN_NONE) {
      std::uint64_t v = 0;
      if (H5Aread(a.get(), H5T_NATIVE_UINT64, &v) < 0)
        fail("data.E117", std::string("cannot read root attribute '") + name + "': " + hdf5_detail());
      return static_cast<long long>(v);
    }
    std::int64_t v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0)
      fail("data.E117", std::string("cannot read root attribute '") + name + "': " + hdf5_detail());
    return v;
  }

  std::uint64_t u64_attr(const char* name) {
    Hid a = open_attr(name);
    Hid t(H5Aget_type(a.get()), H5Tclose);
    if (H5Tget_class(t.get()) != H5T_INTEGER)
      fail("data.E116", std::string("root attribute '") + name + "' has type " + describe_type(t.get()) +
                            ", expected an integer");
    std::uint64_t v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_UINT64, &v) < 0)
      fail("data.E117", std::string("cannot read root attribute '") + name + "': " + hdf5_detail());
    return v;
  }

  bool exists(const std::string& path) {
    // H5Lexists needs every intermediate link to exist: walk the components.
    std::string prefix;
    std::stringstream ss(path);
    std::string part;
    while (std::getline(ss, part, '/')) {
      if (part.empty()) continue;
      prefix += "/" + part;
      if (H5Lexists(file_.get(), prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    }
    return true;
  }

  /// Opens a dataset and checks its dtype and shape: rank 1 (cols == 0) or 2 with `cols`
  /// columns, and dims[0] == rows unless rows < 0 (then any). Returns dims[0].
  Hid open(const std::string& path, Kind kind, long long rows, hsize_t cols, hsize_t* n_out = nullptr) {
    if (!exists(path)) fail("data.E114", "missing dataset " + path);
    Hid ds(H5Dopen2(file_.get(), path.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.valid()) fail("data.E114", path + " is not a dataset: " + hdf5_detail());
    Hid space(H5Dget_space(ds.get()), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    std::vector<hsize_t> dims(static_cast<size_t>(std::max(rank, 0)));
    if (rank > 0) H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    const int want_rank = cols > 0 ? 2 : 1;
    std::string want = "(" + (rows >= 0 ? std::to_string(rows) : std::string("N")) +
                       (cols > 0 ? ", " + std::to_string(cols) + ")" : ",)");
    if (rank != want_rank || (rows >= 0 && dims[0] != static_cast<hsize_t>(rows)) || (cols > 0 && dims[1] != cols))
      fail("data.E115", "dataset " + path + " has shape " + shape_str(dims) + ", expected " + want);
    Hid t(H5Dget_type(ds.get()), H5Tclose);
    if (!type_matches(t.get(), kind))
      fail("data.E116", "dataset " + path + " has dtype " + describe_type(t.get()) + ", expected " + kind_name(kind));
    if (n_out) *n_out = dims[0];
    return ds;
  }

  template <typename T>
  void read(const std::string& path, Kind kind, long long rows, hsize_t cols, T* out) {
    Hid ds = open(path, kind, rows, cols);
    if (rows > 0 && H5Dread(ds.get(), native_type(kind), H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0)
      fail("data.E117", "cannot read dataset " + path + " (corrupt data or checksum mismatch): " + hdf5_detail());
  }

  std::vector<std::string> read_strings(const std::string& path, long long rows) {
    hsize_t n = 0;
    Hid ds = open(path, Kind::kString, rows, 0, &n);
    Hid t(H5Dget_type(ds.get()), H5Tclose);
    std::vector<std::string> out;
    out.reserve(n);
    if (n == 0) return out;
    if (H5Tis_variable_str(t.get()) > 0) {
      Hid mt = vlen_string_type();
      std::vector<char*> ptrs(n, nullptr);
      if (H5Dread(ds.get(), mt.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()) < 0)
        fail("data.E117", "cannot read dataset " + path + ": " + hdf5_detail());
      for (char* p : ptrs) out.emplace_back(p ? p : "");
      Hid space(H5Dget_space(ds.get()), H5Sclose);
      H5Dvlen_reclaim(mt.get(), space.get(), H5P_DEFAULT, ptrs.data());
    } else {
      const size_t sz = H5Tget_size(t.get());
      Hid mt(H5Tcopy(H5T_C_S1), H5Tclose);
      H5Tset_size(mt.get(), sz);
      std::vector<char> buf(n * sz);
      if (H5Dread(ds.get(), mt.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0)
        fail("data.E117", "cannot read dataset " + path + ": " + hdf5_detail());
      for (hsize_t i = 0; i < n; ++i) out.emplace_back(buf.data() + i * sz, strnlen(buf.data() + i * sz, sz));
    }
    return out;
  }

  hsize_t rows_of(const std::string& path, Kind kind) {
    hsize_t n = 0;
    open(path, kind, -1, 0, &n);
    return n;
  }

  const std::string& name() const { return file_name_; }

 private:
  std::string file_name_;
  Hid file_;
};

DatasetMetadata read_meta(Reader& r) {
  DatasetMetadata m;
  m.schema_version = static_cast<int>(r.int_attr("schema_version"));
  m.split = r.string_attr("split");
  m.world_yaml = r.string_attr("world");
  m.map_path = r.string_attr("map");
  m.map_hash = r.string_attr("map_hash");
  m.seed = r.u64_attr("seed");
  m.f1ope_version = r.string_attr("f1ope_version");
  m.created_by = r.string_attr("created_by");
  m.composition_json = r.string_attr("composition");
  return m;
}

}  // namespace

void write_dataset(const fs::path& path, const Dataset& ds, const WriteOptions& options) {
  std::string err;
  if (!ds.validate(&err)) F1OPE_THROW(ShapeError, "data.E100", "cannot write ", path.string(), ": ", err);
  if (options.compression_level < 0 || options.compression_level > 9)
    F1OPE_THROW(ConfigError, "data.E107", "WriteOptions::compression_level must be in 0..9, got ",
                options.compression_level);
  silence_hdf5();
  write_atomically(path, [&](const fs::path& tmp) {
    Writer w(path, tmp, options);
    const hsize_t n = static_cast<hsize_t>(ds.num_rows());
    // Root attributes.
    w.string_attr(w.file(), "format", kFormatName);
    w.scalar_attr<std::int32_t>("schema_version", Kind::kI32, kSchemaVersion);
    w.string_attr(w.file(), "split", ds.meta.split);
    w.string_attr(w.file(), "world", ds.meta.world_yaml);
    w.string_attr(w.file(), "map", ds.meta.map_path);
    w.string_attr(w.file(), "map_hash", ds.meta.map_hash);
    w.scalar_attr<std::uint64_t>("seed", Kind::kU64, ds.meta.seed);
    w.string_attr(w.file(), "f1ope_version", ds.meta.f1ope_version);
    w.string_attr(w.file(), "created_by", ds.meta.created_by);
    w.string_attr(w.file(), "composition", ds.meta.composition_json.empty()
                                                ? composition_json(ds.composition())
                                                : ds.meta.composition_json);

    w.group("/observations");
    const sim::ObservationBatch& o = ds.obs;
    w.array("/observations/poses_x", Kind::kF64, o.x.data(), n, 0, "m");
    w.array("/observations/poses_y", Kind::kF64, o.y.data(), n, 0, "m");
    const Eigen::VectorXd s = o.theta.array().sin(), c = o.theta.array().cos();
    w.array("/observations/theta_sin", Kind::kF64, s.data(), n, 0);
    w.array("/observations/theta_cos", Kind::kF64, c.data(), n, 0);
    w.array("/observations/theta", Kind::kF64, o.theta.data(), n, 0, "rad");
    w.array("/observations/linear_vels_x", Kind::kF64, o.vx.data(), n, 0, "m/s");
    w.array("/observations/linear_vels_y", Kind::kF64, o.vy.data(), n, 0, "m/s");
    w.array("/observations/ang_vels_z", Kind::kF64, o.omega.data(), n, 0, "rad/s");
    w.array("/observations/previous_action_steer", Kind::kF64, o.prev_steer.data(), n, 0, "rad");
    w.array("/observations/previous_action_speed", Kind::kF64, o.prev_speed.data(), n, 0, "m/s");
    const Eigen::Matrix<std::int32_t, Eigen::Dynamic, 1> ts = o.timestep.cast<std::int32_t>();
    w.array("/observations/timestep", Kind::kI32, ts.data(), n, 0, "step");
    w.array("/observations/lidar", Kind::kF32, o.scans.data(), n, sim::kNumRays, "range / 10 m, clipped to [0, 1]");

    w.array("/actions", Kind::kF64, ds.actions.data(), n, 2, "[rad, m/s] delta");
    w.array("/actions_absolute", Kind::kF64, ds.actions_absolute.data(), n, 2, "[rad, m/s]");
    w.array("/log_probs", Kind::kF64, ds.log_probs.data(), n, 2, "log density [steer, speed]");
    w.array("/terminals", Kind::kU8, ds.terminals.data(), n, 0);
    w.array("/timeouts", Kind::kU8, ds.timeouts.data(), n, 0);
    w.group("/rewards");
    for (Reward r : kAllRewards)
      w.array(std::string("/rewards/") + reward_name(r), Kind::kF64, ds.rewards[r].data(), n, 0);
    w.array("/timestep", Kind::kI32, ts.data(), n, 0, "step");
    const Eigen::Matrix<std::int32_t, Eigen::Dynamic, 1> tid = ds.trajectory_id.cast<std::int32_t>(),
                                                         aid = ds.agent_id.cast<std::int32_t>(),
                                                         sid = ds.start_index.cast<std::int32_t>();
    w.array("/trajectory_id", Kind::kI32, tid.data(), n, 0);
    w.array("/agent_id", Kind::kI32, aid.data(), n, 0);
    w.array("/start_index", Kind::kI32, sid.data(), n, 0);
    w.group("/timestamps");
    w.array("/timestamps/state", Kind::kF64, ds.t_state.data(), n, 0, "s");
    w.array("/timestamps/action", Kind::kF64, ds.t_action.data(), n, 0, "s");
    w.array("/true_pose", Kind::kF64, ds.true_pose.data(), n, 3, "[m, m, rad]");

    // Agents table (parallel arrays).
    w.group("/agents");
    std::vector<std::string> names, fams, params, roles;
    for (const AgentRecord& a : ds.agents) {
      names.push_back(a.name);
      fams.push_back(a.family);
      params.push_back(a.parameters_json);
      roles.push_back(role_name(a.role));
    }
    w.strings("/agents/name", names);
    w.strings("/agents/family", fams);
    w.strings("/agents/parameters", params);
    w.strings("/agents/role", roles);

    // Per-trajectory index.
    w.group("/trajectories");
    const size_t nt = ds.trajectories.size();
    std::vector<std::int64_t> start(nt), length(nt);
    std::vector<std::int32_t> agent(nt), start_idx(nt), end(nt);
    std::vector<std::uint8_t> terminal(nt);
    for (size_t i = 0; i < nt; ++i) {
      const TrajectoryInfo& t = ds.trajectories[i];
      start[i] = t.start;
      length[i] = t.length;
      agent[i] = t.agent_id;
      start_idx[i] = t.start_index;
      end[i] = static_cast<std::int32_t>(t.end);
      terminal[i] = t.terminal ? 1 : 0;
    }
    w.array("/trajectories/start", Kind::kI64, start.data(), nt, 0);
    w.array("/trajectories/length", Kind::kI64, length.data(), nt, 0);
    w.array("/trajectories/agent_id", Kind::kI32, agent.data(), nt, 0);
    w.array("/trajectories/start_index", Kind::kI32, start_idx.data(), nt, 0);
    w.array("/trajectories/terminal", Kind::kU8, terminal.data(), nt, 0);
    w.array("/trajectories/end_reason", Kind::kI32, end.data(), nt, 0,
            "0 truncated, 1 cone safety stop, 2 collision, 3 intervention");
    w.close();
  });
}

DatasetMetadata read_metadata(const fs::path& path) {
  silence_hdf5();
  Reader r(path);
  r.check_schema();
  return read_meta(r);
}

Dataset read_dataset(const fs::path& path) {
  silence_hdf5();
  Reader r(path);
  r.check_schema();
  Dataset ds;
  ds.meta = read_meta(r);
  const long long n = static_cast<long long>(r.rows_of("/trajectory_id", Kind::kI32));
  ds.resize(n);
  sim::ObservationBatch& o = ds.obs;
  r.read("/observations/poses_x", Kind::kF64, n, 0, o.x.data());
  r.read("/observations/poses_y", Kind::kF64, n, 0, o.y.data());
  r.read("/observations/theta", Kind::kF64, n, 0, o.theta.data());
  {
    Eigen::VectorXd tmp(n);  // presence/shape/dtype check of the cyclic encoding
    r.read("/observations/theta_sin", Kind::kF64, n, 0, tmp.data());
    r.read("/observations/theta_cos", Kind::kF64, n, 0, tmp.data());
  }
  r.read("/observations/linear_vels_x", Kind::kF64, n, 0, o.vx.data());
  r.read("/observations/linear_vels_y", Kind::kF64, n, 0, o.vy.data());
  r.read("/observations/ang_vels_z", Kind::kF64, n, 0, o.omega.data());
  r.read("/observations/previous_action_steer", Kind::kF64, n, 0, o.prev_steer.data());
  r.read("/observations/previous_action_speed", Kind::kF64, n, 0, o.prev_speed.data());
  Eigen::Matrix<std::int32_t, Eigen::Dynamic, 1> i32(n);
  r.read("/observations/timestep", Kind::kI32, n, 0, i32.data());
  o.timestep = i32.cast<int>();
  r.read("/observations/lidar", Kind::kF32, n, sim::kNumRays, o.scans.data());
  r.read("/actions", Kind::kF64, n, 2, ds.actions.data());
  r.read("/actions_absolute", Kind::kF64, n, 2, ds.actions_absolute.data());
  r.read("/log_probs", Kind::kF64, n, 2, ds.log_probs.data());
  r.read("/terminals", Kind::kU8, n, 0, ds.terminals.data());
  r.read("/timeouts", Kind::kU8, n, 0, ds.timeouts.data());
  for (Reward rw : kAllRewards) r.read(std::string("/rewards/") + reward_name(rw), Kind::kF64, n, 0, ds.rewards[rw].data());
  r.read("/timestep", Kind::kI32, n, 0, i32.data());
  if (!(i32.cast<int>().array() == o.timestep.array()).all())
    r.fail("data.E118", "/timestep differs from /observations/timestep");
  r.read("/trajectory_id", Kind::kI32, n, 0, i32.data());
  ds.trajectory_id = i32.cast<int>();
  r.read("/agent_id", Kind::kI32, n, 0, i32.data());
  ds.agent_id = i32.cast<int>();
  r.read("/start_index", Kind::kI32, n, 0, i32.data());
  ds.start_index = i32.cast<int>();
  r.read("/timestamps/state", Kind::kF64, n, 0, ds.t_state.data());
  r.read("/timestamps/action", Kind::kF64, n, 0, ds.t_action.data());
  r.read("/true_pose", Kind::kF64, n, 3, ds.true_pose.data());

  const long long na = static_cast<long long>(r.rows_of("/agents/name", Kind::kString));
  const std::vector<std::string> names = r.read_strings("/agents/name", na), fams = r.read_strings("/agents/family", na),
                                 params = r.read_strings("/agents/parameters", na),
                                 roles = r.read_strings("/agents/role", na);
  for (long long a = 0; a < na; ++a) {
    AgentRecord rec;
    rec.name = names[static_cast<size_t>(a)];
    rec.family = fams[static_cast<size_t>(a)];
    rec.parameters_json = params[static_cast<size_t>(a)];
    const std::string& role = roles[static_cast<size_t>(a)];
    if (role != "train" && role != "eval")
      r.fail("data.E118", "/agents/role[" + std::to_string(a) + "] is \"" + role + "\", expected train or eval");
    rec.role = parse_role(role);
    ds.agents.push_back(std::move(rec));
  }

  const long long nt = static_cast<long long>(r.rows_of("/trajectories/start", Kind::kI64));
  std::vector<std::int64_t> start(static_cast<size_t>(nt)), length(static_cast<size_t>(nt));
  std::vector<std::int32_t> agent(static_cast<size_t>(nt)), start_idx(static_cast<size_t>(nt)),
      end(static_cast<size_t>(nt));
  std::vector<std::uint8_t> terminal(static_cast<size_t>(nt));
  r.read("/trajectories/start", Kind::kI64, nt, 0, start.data());
  r.read("/trajectories/length", Kind::kI64, nt, 0, length.data());
  r.read("/trajectories/agent_id", Kind::kI32, nt, 0, agent.data());
  r.read("/trajectories/start_index", Kind::kI32, nt, 0, start_idx.data());
  r.read("/trajectories/terminal", Kind::kU8, nt, 0, terminal.data());
  r.read("/trajectories/end_reason", Kind::kI32, nt, 0, end.data());
  for (long long i = 0; i < nt; ++i) {
    const size_t k = static_cast<size_t>(i);
    if (end[k] < 0 || end[k] > 3)
      r.fail("data.E118", "/trajectories/end_reason[" + std::to_string(i) + "] = " + std::to_string(end[k]) +
                              " is not a valid end reason (0..3)");
    TrajectoryInfo t;
    t.start = start[k];
    t.length = length[k];
    t.termination = t.length - 1;
    t.agent_id = agent[k];
    t.start_index = start_idx[k];
    t.end = static_cast<EpisodeEnd>(end[k]);
    t.terminal = terminal[k] != 0;
    ds.trajectories.push_back(t);
  }
  std::string err;
  if (!ds.validate(&err)) r.fail("data.E118", "inconsistent contents: " + err);
  return ds;
}

}  // namespace f1ope::data
