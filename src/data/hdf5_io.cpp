// HDF5 (libhdf5 1.10 C API) reader/writer of the dataset layout documented in docs/dataset.md.
#include "f1ope/data/hdf5_io.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>
#include <type_traits>
#include <utility>
#include <vector>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/math.hpp"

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

/// The element kinds the writer stores.
enum class Kind { kF64, kF32, kI32, kI64, kU8, kU64 };

hid_t native_type(Kind k) {
  switch (k) {
    case Kind::kF64: return H5T_NATIVE_DOUBLE;
    case Kind::kF32: return H5T_NATIVE_FLOAT;
    case Kind::kI32: return H5T_NATIVE_INT32;
    case Kind::kI64: return H5T_NATIVE_INT64;
    case Kind::kU8: return H5T_NATIVE_UINT8;
    case Kind::kU64: return H5T_NATIVE_UINT64;
  }
  return H5T_NATIVE_DOUBLE;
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
  }
  return H5T_IEEE_F64LE;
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
    case H5T_ENUM: return "enum" + std::to_string(8 * sz);
    case H5T_ARRAY: return "array";
    default: return "class " + std::to_string(static_cast<int>(c));
  }
}

/// A fixed-length, NUL-padded UTF-8 string type of `size` bytes (at least 1). Fixed-length strings
/// live in the (Fletcher-32 checksummed) dataset chunks or the (checksummed) object header, never
/// in HDF5's unchecked global heap.
Hid fixed_string_type(size_t size) {
  Hid t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t.get(), std::max<size_t>(size, 1));
  H5Tset_strpad(t.get(), H5T_STR_NULLPAD);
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
    // The 1.10 file format: superblock v3, object headers v2, fixed-array chunk indexes — every
    // metadata block carries a checksum, so a flipped byte is an error on read, never a crash.
    H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V110, H5F_LIBVER_V110);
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
    write_dataset(path, file_type(kind), native_type(kind), data, rows, cols);
    if (units) {
      Hid ds(H5Dopen2(file_.get(), path.c_str(), H5P_DEFAULT), H5Dclose);
      string_attr(ds.get(), "units", units, path);
    }
    done(path);
  }

  void strings(const std::string& path, const std::vector<std::string>& values) {
    size_t width = 1;
    for (const std::string& v : values) width = std::max(width, v.size());
    std::vector<char> buf(values.size() * width, '\0');
    for (size_t i = 0; i < values.size(); ++i) std::memcpy(buf.data() + i * width, values[i].data(), values[i].size());
    Hid type = fixed_string_type(width);
    write_dataset(path, type.get(), type.get(), buf.data(), values.size(), 0);
    done(path);
  }

  void string_attr(hid_t obj, const char* name, const std::string& value, const std::string& where = "/") {
    Hid space(H5Screate(H5S_SCALAR), H5Sclose);
    Hid type = fixed_string_type(value.size());
    std::vector<char> buf(std::max<size_t>(value.size(), 1), '\0');
    std::memcpy(buf.data(), value.data(), value.size());
    Hid a(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.valid() || H5Awrite(a.get(), type.get(), buf.data()) < 0)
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
  /// Every non-empty dataset is chunked, (shuffled, deflated and) Fletcher-32 checksummed.
  void write_dataset(const std::string& path, hid_t ftype, hid_t mtype, const void* data, hsize_t rows,
                     hsize_t cols) {
    std::vector<hsize_t> dims{rows};
    if (cols > 0) dims.push_back(cols);
    Hid space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
    Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    H5Pset_obj_track_times(dcpl.get(), 0);
    if (rows > 0) {
      const hsize_t row_bytes = H5Tget_size(mtype) * std::max<hsize_t>(cols, 1);
      std::vector<hsize_t> chunk = dims;
      chunk[0] = std::clamp<hsize_t>(262144 / row_bytes, 1, rows);
      H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
      if (opt_.compression_level > 0) {
        H5Pset_shuffle(dcpl.get());
        H5Pset_deflate(dcpl.get(), static_cast<unsigned>(opt_.compression_level));
      }
      H5Pset_fletcher32(dcpl.get());
    }
    Hid ds(H5Dcreate2(file_.get(), path.c_str(), ftype, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), H5Dclose);
    if (!ds.valid()) fail("data.E103", "cannot create dataset " + path);
    if (rows > 0 && H5Dwrite(ds.get(), mtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
      fail("data.E104", "cannot write dataset " + path);
  }

  void done(const std::string& path) {
    if (opt_.on_dataset_written) opt_.on_dataset_written(path);
  }
  std::string final_;
  const WriteOptions& opt_;
  Hid file_;
  Hid gcpl_;
};

void write_observations(Writer& w, const std::string& g, const sim::ObservationBatch& o) {
  const hsize_t n = static_cast<hsize_t>(o.size());
  w.group(g);
  w.array(g + "/poses_x", Kind::kF64, o.x.data(), n, 0, "m");
  w.array(g + "/poses_y", Kind::kF64, o.y.data(), n, 0, "m");
  const Eigen::VectorXd s = o.theta.array().sin(), c = o.theta.array().cos();
  w.array(g + "/theta_sin", Kind::kF64, s.data(), n, 0);
  w.array(g + "/theta_cos", Kind::kF64, c.data(), n, 0);
  w.array(g + "/theta", Kind::kF64, o.theta.data(), n, 0, "rad");
  w.array(g + "/linear_vels_x", Kind::kF64, o.vx.data(), n, 0, "m/s");
  w.array(g + "/linear_vels_y", Kind::kF64, o.vy.data(), n, 0, "m/s");
  w.array(g + "/ang_vels_z", Kind::kF64, o.omega.data(), n, 0, "rad/s");
  w.array(g + "/previous_action_steer", Kind::kF64, o.prev_steer.data(), n, 0, "rad");
  w.array(g + "/previous_action_speed", Kind::kF64, o.prev_speed.data(), n, 0, "m/s");
  const Eigen::Matrix<std::int32_t, Eigen::Dynamic, 1> ts = o.timestep.cast<std::int32_t>();
  w.array(g + "/timestep", Kind::kI32, ts.data(), n, 0, "step");
  w.array(g + "/lidar", Kind::kF32, o.scans.data(), n, sim::kNumRays, "range / 10 m, clipped to [0, 1]");
}

// --- reader -------------------------------------------------------------------------------

/// What a column may hold in the file (tolerant: the types numpy/h5py and other tools write).
enum class Accept {
  kFloat,   ///< any IEEE float (float16/32/64), converted to the in-memory type
  kInteger, ///< any integer width and sign, range-checked after reading as int64
  kFlag,    ///< uint8/int8/any integer or numpy bool (an HDF5 enum of 1 byte); values 0/1
};

const char* accept_name(Accept a) {
  switch (a) {
    case Accept::kFloat: return "a float type (float32 or float64)";
    case Accept::kInteger: return "an integer type";
    case Accept::kFlag: return "bool or an integer type (values 0/1)";
  }
  return "?";
}

bool accepts(hid_t t, Accept a) {
  const H5T_class_t c = H5Tget_class(t);
  const size_t sz = H5Tget_size(t);
  switch (a) {
    case Accept::kFloat: return c == H5T_FLOAT && (sz == 2 || sz == 4 || sz == 8);
    case Accept::kInteger: return c == H5T_INTEGER && sz <= 8;
    case Accept::kFlag: return (c == H5T_INTEGER && sz <= 8) || (c == H5T_ENUM && sz == 1);
  }
  return false;
}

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

  bool has_attr(const char* name) {
    const htri_t e = H5Aexists(file_.get(), name);
    if (e < 0) fail("data.E117", std::string("cannot look up root attribute '") + name + "': " + hdf5_detail());
    return e > 0;
  }

  int check_schema() {
    if (!has_attr("format"))
      fail("data.E112", "not an f1ope dataset (HDF5 file without the root attribute 'format' = \"" +
                            std::string(kFormatName) + "\")");
    const std::string fmt = string_attr("format");
    if (fmt != kFormatName)
      fail("data.E112", "not an f1ope dataset (root attribute 'format' is \"" + fmt + "\", expected \"" +
                            kFormatName + "\")");
    const long long v = int_attr("schema_version");
    if (v < kOldestSchemaVersion || v > kSchemaVersion)
      fail("data.E113", "unsupported schema_version " + std::to_string(v) + " (this build reads versions " +
                            std::to_string(kOldestSchemaVersion) + ".." + std::to_string(kSchemaVersion) +
                            (v > kSchemaVersion ? "; the file is newer than this f1ope: update f1ope)" : ")"));
    return static_cast<int>(v);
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
    Hid mt(H5Tcopy(t.get()), H5Tclose);  // same cset and padding: no conversion
    if (H5Tis_variable_str(t.get()) > 0) {
      char* p = nullptr;
      if (H5Aread(a.get(), mt.get(), &p) < 0)
        fail("data.E117", std::string("cannot read root attribute '") + name + "': " + hdf5_detail());
      std::string s = p ? p : "";
      if (p) H5free_memory(p);
      return s;
    }
    const size_t sz = H5Tget_size(t.get());
    std::vector<char> buf(sz + 1, '\0');
    if (H5Aread(a.get(), mt.get(), buf.data()) < 0)
      fail("data.E117", std::string("cannot read root attribute '") + name + "': " + hdf5_detail());
    return std::string(buf.data(), strnlen(buf.data(), sz));
  }

  /// An optional string attribute: `fallback` (and `absent` set) when missing.
  std::string string_attr_or(const char* name, const std::string& fallback, bool* absent = nullptr) {
    if (!has_attr(name)) {
      if (absent) *absent = true;
      return fallback;
    }
    return string_attr(name);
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
      if (v > static_cast<std::uint64_t>(INT64_MAX))
        fail("data.E118", std::string("root attribute '") + name + "' = " + std::to_string(v) + " is out of range");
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
    Hid space(H5Aget_space(a.get()), H5Sclose);
    if (H5Sget_simple_extent_npoints(space.get()) != 1)
      fail("data.E115", std::string("root attribute '") + name + "' must be a scalar");
    if (H5Tget_sign(t.get()) != H5T_SGN_NONE) {
      std::int64_t v = 0;
      if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0)
        fail("data.E117", std::string("cannot read root attribute '") + name + "': " + hdf5_detail());
      if (v < 0) fail("data.E118", std::string("root attribute '") + name + "' = " + std::to_string(v) + " is negative");
      return static_cast<std::uint64_t>(v);
    }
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
      const htri_t e = H5Lexists(file_.get(), prefix.c_str(), H5P_DEFAULT);
      if (e < 0) fail("data.E117", "cannot look up " + prefix + ": " + hdf5_detail());
      if (e == 0) return false;
    }
    return true;
  }

  /// Opens a dataset and checks its shape: rank 1 (cols == 0) or 2 with `cols` columns, and
  /// dims[0] == rows unless rows < 0 (then any). Returns dims[0] in *n_out.
  Hid open(const std::string& path, long long rows, hsize_t cols, hsize_t* n_out = nullptr) {
    if (!exists(path)) fail("data.E114", "missing dataset " + path);
    Hid ds(H5Dopen2(file_.get(), path.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.valid())
      fail("data.E117", "cannot open dataset " + path + " (not a dataset, or its object header is corrupt): " +
                            hdf5_detail());
    Hid space(H5Dget_space(ds.get()), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0 || rank > 8) fail("data.E117", "cannot read the shape of " + path + ": " + hdf5_detail());
    std::vector<hsize_t> dims(static_cast<size_t>(rank));
    if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0)
      fail("data.E117", "cannot read the shape of " + path + ": " + hdf5_detail());
    const int want_rank = cols > 0 ? 2 : 1;
    std::string want = "(" + (rows >= 0 ? std::to_string(rows) : std::string("N")) +
                       (cols > 0 ? ", " + std::to_string(cols) + ")" : ",)");
    if (rank != want_rank || (rows >= 0 && dims[0] != static_cast<hsize_t>(rows)) || (cols > 0 && dims[1] != cols))
      fail("data.E115", "dataset " + path + " has shape " + shape_str(dims) + ", expected " + want);
    if (n_out) *n_out = dims[0];
    return ds;
  }

  Hid checked_type(const Hid& ds, const std::string& path, Accept a) {
    Hid t(H5Dget_type(ds.get()), H5Tclose);
    if (!t.valid()) fail("data.E117", "cannot read the dtype of " + path + ": " + hdf5_detail());
    if (!accepts(t.get(), a))
      fail("data.E116", "dataset " + path + " has dtype " + describe_type(t.get()) + ", expected " + accept_name(a));
    return t;
  }

  void read_raw(const Hid& ds, const std::string& path, hid_t mem_type, void* out) {
    if (H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0)
      fail("data.E117", "cannot read dataset " + path + " (corrupt data or checksum mismatch): " + hdf5_detail());
  }

  /// A float column (any float type in the file) into doubles or floats. Returns false when the
  /// dataset is absent and not required.
  template <typename T>
  bool read_float(const std::string& path, long long rows, hsize_t cols, T* out, bool required = true) {
    static_assert(std::is_same_v<T, double> || std::is_same_v<T, float>);
    if (!required && !exists(path)) return false;
    Hid ds = open(path, rows, cols);
    checked_type(ds, path, Accept::kFloat);
    if (rows > 0) read_raw(ds, path, std::is_same_v<T, double> ? H5T_NATIVE_DOUBLE : H5T_NATIVE_FLOAT, out);
    return true;
  }

  /// An integer column (any width/sign) into int64 values.
  bool read_int(const std::string& path, long long rows, std::vector<std::int64_t>* out, bool required = true) {
    if (!required && !exists(path)) return false;
    Hid ds = open(path, rows, 0);
    checked_type(ds, path, Accept::kInteger);
    out->assign(static_cast<size_t>(rows), 0);
    if (rows > 0) read_raw(ds, path, H5T_NATIVE_INT64, out->data());
    return true;
  }

  /// An integer column whose values must fit in [lo, hi] (names the first bad row).
  bool read_int_range(const std::string& path, long long rows, std::int64_t lo, std::int64_t hi,
                      std::vector<std::int64_t>* out, bool required = true) {
    if (!read_int(path, rows, out, required)) return false;
    for (size_t i = 0; i < out->size(); ++i)
      if ((*out)[i] < lo || (*out)[i] > hi)
        fail("data.E118", path + "[" + std::to_string(i) + "] = " + std::to_string((*out)[i]) + " is outside [" +
                              std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return true;
  }

  /// A 0/1 flag column: numpy bool (1-byte enum), uint8/int8 or any integer.
  bool read_flag(const std::string& path, long long rows, std::vector<std::uint8_t>* out, bool required = true) {
    if (!required && !exists(path)) return false;
    Hid ds = open(path, rows, 0);
    Hid t = checked_type(ds, path, Accept::kFlag);
    out->assign(static_cast<size_t>(rows), 0);
    if (rows == 0) return true;
    std::vector<std::int64_t> v(static_cast<size_t>(rows), 0);
    if (H5Tget_class(t.get()) == H5T_ENUM) {
      Hid mt(H5Tget_native_type(t.get(), H5T_DIR_DEFAULT), H5Tclose);
      std::vector<std::int8_t> raw(static_cast<size_t>(rows), 0);
      read_raw(ds, path, mt.get(), raw.data());
      for (size_t i = 0; i < raw.size(); ++i) v[i] = raw[i];
    } else {
      read_raw(ds, path, H5T_NATIVE_INT64, v.data());
    }
    for (size_t i = 0; i < v.size(); ++i) {
      if (v[i] != 0 && v[i] != 1)
        fail("data.E118", path + "[" + std::to_string(i) + "] = " + std::to_string(v[i]) + ": a flag must be 0 or 1");
      (*out)[i] = static_cast<std::uint8_t>(v[i]);
    }
    return true;
  }

  std::vector<std::string> read_strings(const std::string& path, long long rows) {
    hsize_t n = 0;
    Hid ds = open(path, rows, 0, &n);
    Hid t(H5Dget_type(ds.get()), H5Tclose);
    if (!t.valid() || H5Tget_class(t.get()) != H5T_STRING)
      fail("data.E116", "dataset " + path + " has dtype " + (t.valid() ? describe_type(t.get()) : std::string("?")) +
                            ", expected string");
    std::vector<std::string> out;
    out.reserve(n);
    if (n == 0) return out;
    Hid mt(H5Tcopy(t.get()), H5Tclose);  // same cset and padding: no conversion
    if (H5Tis_variable_str(t.get()) > 0) {  // h5py's str dtype; f1ope itself writes fixed-length
      std::vector<char*> ptrs(n, nullptr);
      read_raw(ds, path, mt.get(), ptrs.data());
      for (char* p : ptrs) out.emplace_back(p ? p : "");
      Hid space(H5Dget_space(ds.get()), H5Sclose);
      H5Dvlen_reclaim(mt.get(), space.get(), H5P_DEFAULT, ptrs.data());
    } else {
      const size_t sz = H5Tget_size(t.get());
      std::vector<char> buf(n * sz);
      read_raw(ds, path, mt.get(), buf.data());
      for (hsize_t i = 0; i < n; ++i) out.emplace_back(buf.data() + i * sz, strnlen(buf.data() + i * sz, sz));
    }
    return out;
  }

  hsize_t rows_of(const std::string& path) {
    hsize_t n = 0;
    Hid ds = open(path, -1, 0, &n);
    return n;
  }

  /// Rows of a 2-D dataset (its second dimension must be cols).
  hsize_t rows_of_2d(const std::string& path, hsize_t cols) {
    hsize_t n = 0;
    Hid ds = open(path, -1, cols, &n);
    return n;
  }

  /// Names of the members of a group (sorted), for the open-ended groups (message_drops).
  std::vector<std::string> members(const std::string& group) {
    std::vector<std::string> names;
    Hid g(H5Gopen2(file_.get(), group.c_str(), H5P_DEFAULT), H5Gclose);
    if (!g.valid()) fail("data.E114", group + " is not a group: " + hdf5_detail());
    H5G_info_t info;
    if (H5Gget_info(g.get(), &info) < 0) fail("data.E117", "cannot list group " + group + ": " + hdf5_detail());
    for (hsize_t i = 0; i < info.nlinks; ++i) {
      const ssize_t len = H5Lget_name_by_idx(g.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
      if (len < 0 || len > 4096) fail("data.E117", "cannot list group " + group + ": " + hdf5_detail());
      std::string name(static_cast<size_t>(len) + 1, '\0');
      H5Lget_name_by_idx(g.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size(), H5P_DEFAULT);
      name.resize(static_cast<size_t>(len));
      names.push_back(name);
    }
    return names;
  }

  const std::string& name() const { return file_name_; }

 private:
  std::string file_name_;
  Hid file_;
};

/// Collects what a read found absent or suspicious; emitted as a few warnings at the end.
struct ReadNotes {
  std::vector<std::string> absent;  ///< optional fields not in the file (with what was used instead)
  void missing(const std::string& what) { absent.push_back(what); }
};

DatasetMetadata read_meta(Reader& r, int version, ReadNotes& notes) {
  DatasetMetadata m;
  m.schema_version = version;
  bool absent = false;
  m.split = r.string_attr_or("split", "");
  m.world_yaml = r.string_attr_or("world", "", &absent);
  if (absent) notes.missing("root attribute 'world' (commands that simulate need --world)");
  absent = false;
  m.map_path = r.string_attr_or("map", "", &absent);
  if (absent) notes.missing("root attribute 'map' (commands that need the map need --map)");
  m.map_hash = r.string_attr_or("map_hash", "");
  m.seed = r.has_attr("seed") ? r.u64_attr("seed") : 0;
  m.f1ope_version = r.string_attr_or("f1ope_version", "");
  m.created_by = r.string_attr_or("created_by", "");
  m.composition_json = r.string_attr_or("composition", "");
  m.collection_id = r.string_attr_or("collection_id", "");
  return m;
}

/// Reads an observation group ("/observations" or "/final_observations") of n rows into o.
/// Required: poses, velocities, previous action, lidar and theta (or theta_sin + theta_cos).
/// `timestep_of(row)` gives a missing timestep (its step within the trajectory).
void read_observations(Reader& r, const std::string& g, long long n, sim::ObservationBatch& o, ReadNotes& notes,
                       const std::function<int(Eigen::Index)>& timestep_of) {
  o.resize(n);
  r.read_float(g + "/poses_x", n, 0, o.x.data());
  r.read_float(g + "/poses_y", n, 0, o.y.data());
  if (!r.read_float(g + "/theta", n, 0, o.theta.data(), false)) {
    if (!r.exists(g + "/theta_sin") || !r.exists(g + "/theta_cos"))
      r.fail("data.E114", "missing dataset " + g + "/theta (or both " + g + "/theta_sin and " + g + "/theta_cos)");
    Eigen::VectorXd s(n), c(n);
    r.read_float(g + "/theta_sin", n, 0, s.data());
    r.read_float(g + "/theta_cos", n, 0, c.data());
    for (Eigen::Index i = 0; i < n; ++i) o.theta(i) = wrap_to_2pi(std::atan2(s(i), c(i)));
  }
  r.read_float(g + "/linear_vels_x", n, 0, o.vx.data());
  r.read_float(g + "/linear_vels_y", n, 0, o.vy.data());
  r.read_float(g + "/ang_vels_z", n, 0, o.omega.data());
  r.read_float(g + "/previous_action_steer", n, 0, o.prev_steer.data());
  r.read_float(g + "/previous_action_speed", n, 0, o.prev_speed.data());
  r.read_float(g + "/lidar", n, sim::kNumRays, o.scans.data());
  std::vector<std::int64_t> ts;
  if (r.read_int_range(g + "/timestep", n, 0, INT32_MAX, &ts, false)) {
    for (Eigen::Index i = 0; i < n; ++i) o.timestep(i) = static_cast<int>(ts[static_cast<size_t>(i)]);
  } else {
    notes.missing(g + "/timestep (derived from the trajectory index)");
    for (Eigen::Index i = 0; i < n; ++i) o.timestep(i) = timestep_of(i);
  }
}

/// Refuses a NaN/Inf in a column the estimators read (data.E1701), naming the field and row.
template <typename Vec>
void require_finite(Reader& r, const std::string& field, const Vec& v, const Dataset& ds, bool per_trajectory) {
  const auto* p = v.data();
  const Eigen::Index n = v.size();
  const Eigen::Index cols = v.size() / std::max<Eigen::Index>(v.rows(), 1);
  for (Eigen::Index k = 0; k < n; ++k) {
    if (std::isfinite(static_cast<double>(p[k]))) continue;
    const Eigen::Index row = k / std::max<Eigen::Index>(cols, 1);
    std::string where = per_trajectory ? " (trajectory " + std::to_string(row) + ")" : "";
    if (!per_trajectory && row < ds.trajectory_id.size())
      where = " (trajectory " + std::to_string(ds.trajectory_id(row)) + ", step " +
              std::to_string(row - ds.trajectories[static_cast<size_t>(ds.trajectory_id(row))].start) + ")";
    r.fail("data.E1701", field + "[" + std::to_string(row) + (cols > 1 ? ", " + std::to_string(k % cols) : "") +
                             "] = " + std::to_string(static_cast<double>(p[k])) + " is not finite" + where +
                             ": the estimators cannot use NaN/Inf values; fix the writer or re-import");
  }
}

void require_finite_obs(Reader& r, const std::string& g, const sim::ObservationBatch& o, const Dataset& ds,
                        bool per_trajectory) {
  require_finite(r, g + "/poses_x", o.x, ds, per_trajectory);
  require_finite(r, g + "/poses_y", o.y, ds, per_trajectory);
  require_finite(r, g + "/theta", o.theta, ds, per_trajectory);
  require_finite(r, g + "/linear_vels_x", o.vx, ds, per_trajectory);
  require_finite(r, g + "/linear_vels_y", o.vy, ds, per_trajectory);
  require_finite(r, g + "/ang_vels_z", o.omega, ds, per_trajectory);
  require_finite(r, g + "/previous_action_steer", o.prev_steer, ds, per_trajectory);
  require_finite(r, g + "/previous_action_speed", o.prev_speed, ds, per_trajectory);
  require_finite(r, g + "/lidar", o.scans, ds, per_trajectory);
}

std::mutex& warning_mutex() {
  static std::mutex m;
  return m;
}

void emit(const ReadOptions& opt, const std::string& message) {
  if (opt.on_warning)
    opt.on_warning(message);
  else
    print_warning_once(message);
}

void emit_warnings(const ReadOptions& opt, const Reader& r, const Dataset& ds, const ReadNotes& notes) {
  const std::string file = "dataset file " + r.name() + ": ";
  if (!notes.absent.empty()) {
    std::string list;
    for (const std::string& a : notes.absent) list += (list.empty() ? "" : "; ") + a;
    emit(opt, "[f1ope.data.E1710] " + file + "optional field(s) absent, not needed by the estimators: " + list);
  }
  if (ds.meta.map_hash.empty())
    emit(opt, "[f1ope.data.E1711] " + file + "no map hash recorded (root attribute 'map_hash' empty or absent): the "
                  "map check is off, any map given will be used without checking that it is the collection's");
  if (ds.meta.collection_id.empty())
    emit(opt, "[f1ope.data.E1712] " + file + "no collection id recorded (schema_version " +
                  std::to_string(ds.meta.schema_version) +
                  "): the check that train/eval/ground truth come from one collection is off for this file");
  if (!ds.has_log_probs)
    emit(opt, "[f1ope.data.E1713] " + file + "no behaviour log-probs (/log_probs absent or all NaN): the importance-sampling "
                  "and doubly-robust methods will refuse this dataset");
}

}  // namespace

void print_warning_once(const std::string& message) {
  static std::set<std::string> seen;
  const std::lock_guard<std::mutex> lock(warning_mutex());
  if (!seen.insert(message).second) return;
  std::cerr << "warning: " << message << "\n";
}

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
    w.string_attr(w.file(), "collection_id",
                  ds.meta.collection_id.empty() ? collection_id_of(ds.meta) : ds.meta.collection_id);

    write_observations(w, "/observations", ds.obs);
    w.array("/actions", Kind::kF64, ds.actions.data(), n, 2, "[rad, m/s] delta");
    w.array("/actions_absolute", Kind::kF64, ds.actions_absolute.data(), n, 2, "[rad, m/s]");
    if (ds.has_log_probs) w.array("/log_probs", Kind::kF64, ds.log_probs.data(), n, 2, "log density [steer, speed]");
    w.array("/terminals", Kind::kU8, ds.terminals.data(), n, 0);
    w.array("/timeouts", Kind::kU8, ds.timeouts.data(), n, 0);
    w.group("/rewards");
    for (Reward r : kAllRewards)
      w.array(std::string("/rewards/") + reward_name(r), Kind::kF64, ds.rewards[r].data(), n, 0);
    const Eigen::Matrix<std::int32_t, Eigen::Dynamic, 1> ts = ds.obs.timestep.cast<std::int32_t>();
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
    if (ds.latency.size() > 0)
      w.array("/timestamps/latency", Kind::kF64, ds.latency.data(), n, 0, "s, command stamp - observation stamp");
    if (!ds.message_drops.empty()) {
      w.group("/message_drops");
      for (const auto& [topic, drops] : ds.message_drops) {
        const Eigen::Matrix<std::int32_t, Eigen::Dynamic, 1> d = drops.cast<std::int32_t>();
        w.array("/message_drops/" + topic, Kind::kI32, d.data(), n, 0, "messages lost since the previous step");
      }
    }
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
            "0 truncated, 1 cone safety stop, 2 collision, 3 intervention, 4 terminated (cause not recorded)");
    if (ds.has_final_observations()) write_observations(w, "/final_observations", ds.final_obs);
    w.close();
  });
}

DatasetMetadata read_metadata(const fs::path& path) {
  silence_hdf5();
  Reader r(path);
  const int version = r.check_schema();
  ReadNotes notes;
  return read_meta(r, version, notes);
}

Dataset read_dataset(const fs::path& path) { return read_dataset(path, ReadOptions{}); }

namespace {

/// Per-row id columns as the file has them (absent: derived from the trajectory index).
struct RowIds {
  bool tid = false, aid = false, sid = false;
  std::vector<std::int64_t> trajectory_id, agent_id, start_index;
};

/// The trajectory index (trajectories/length required, everything else derivable), the flags
/// and the per-row ids of n rows. Returns each row's trajectory by the index (-1: none).
Eigen::VectorXi read_index(Reader& r, long long n, Dataset& ds, ReadNotes& notes) {
  const long long nt = static_cast<long long>(r.rows_of("/trajectories/length"));
  const auto nti = static_cast<size_t>(nt);
  std::vector<std::int64_t> length, start, agent, start_idx, end;
  r.read_int_range("/trajectories/length", nt, 1, n, &length);
  if (!r.read_int_range("/trajectories/start", nt, 0, n, &start, false)) {
    start.assign(nti, 0);
    for (size_t i = 1; i < nti; ++i) start[i] = start[i - 1] + length[i - 1];
  }
  RowIds rows;
  rows.tid = r.read_int_range("/trajectory_id", n, 0, INT32_MAX, &rows.trajectory_id, false);
  rows.aid = r.read_int_range("/agent_id", n, 0, INT32_MAX, &rows.agent_id, false);
  rows.sid = r.read_int_range("/start_index", n, 0, INT32_MAX, &rows.start_index, false);
  // A per-trajectory value from the per-row column at the trajectory's first row.
  auto from_rows = [&](const std::vector<std::int64_t>& col, std::vector<std::int64_t>* out) {
    out->assign(nti, 0);
    for (size_t i = 0; i < nti; ++i)
      if (start[i] >= 0 && start[i] < n) (*out)[i] = col[static_cast<size_t>(start[i])];
  };
  if (!r.read_int_range("/trajectories/agent_id", nt, 0, INT32_MAX, &agent, false)) {
    if (!rows.aid)
      r.fail("data.E114", "missing dataset /trajectories/agent_id (or the per-row /agent_id): each trajectory's agent");
    from_rows(rows.agent_id, &agent);
  }
  if (!r.read_int_range("/trajectories/start_index", nt, 0, INT32_MAX, &start_idx, false)) {
    if (rows.sid) {
      from_rows(rows.start_index, &start_idx);
    } else {
      start_idx.assign(nti, 0);
      notes.missing("/trajectories/start_index (all 0: every trajectory counts as one start point)");
    }
  }
  std::vector<std::uint8_t> terminal, terminals, timeouts;
  r.read_flag("/terminals", n, &terminals);
  r.read_flag("/timeouts", n, &timeouts);
  const bool have_terminal = r.read_flag("/trajectories/terminal", nt, &terminal, false);
  const bool have_end = r.read_int_range("/trajectories/end_reason", nt, 0, 4, &end, false);
  if (!have_end) notes.missing("/trajectories/end_reason (4 = terminated, cause not recorded)");
  for (size_t i = 0; i < nti; ++i) {
    TrajectoryInfo t;
    t.start = start[i];
    t.length = length[i];
    t.termination = t.length - 1;
    t.agent_id = static_cast<int>(agent[i]);
    t.start_index = static_cast<int>(start_idx[i]);
    const Eigen::Index last = t.start + t.length - 1;
    const bool flagged = last >= 0 && last < n && terminals[static_cast<size_t>(last)] != 0;
    t.terminal = have_terminal ? terminal[i] != 0 : (have_end ? end[i] != 0 : flagged);
    t.end = have_end ? static_cast<EpisodeEnd>(end[i]) : (t.terminal ? EpisodeEnd::kTerminal : EpisodeEnd::kTruncated);
    ds.trajectories.push_back(t);
  }
  ds.resize(n);
  for (size_t k = 0; k < static_cast<size_t>(n); ++k) {
    ds.terminals(static_cast<Eigen::Index>(k)) = terminals[k];
    ds.timeouts(static_cast<Eigen::Index>(k)) = timeouts[k];
  }
  // Per-row ids from the index; the file's own columns, when present, replace them (validate
  // then checks that they agree with the index).
  ds.trajectory_id.setConstant(-1);
  ds.agent_id.setConstant(-1);
  ds.start_index.setConstant(-1);
  for (size_t i = 0; i < nti; ++i) {
    const TrajectoryInfo& t = ds.trajectories[i];
    if (t.start < 0 || t.end_row() > n) continue;  // validate reports it
    ds.trajectory_id.segment(t.start, t.length).setConstant(static_cast<int>(i));
    ds.agent_id.segment(t.start, t.length).setConstant(t.agent_id);
    ds.start_index.segment(t.start, t.length).setConstant(t.start_index);
  }
  const Eigen::VectorXi index_tid = ds.trajectory_id;
  for (size_t k = 0; k < static_cast<size_t>(n); ++k) {
    const auto e = static_cast<Eigen::Index>(k);
    if (rows.tid) ds.trajectory_id(e) = static_cast<int>(rows.trajectory_id[k]);
    if (rows.aid) ds.agent_id(e) = static_cast<int>(rows.agent_id[k]);
    if (rows.sid) ds.start_index(e) = static_cast<int>(rows.start_index[k]);
  }
  return index_tid;
}

/// Observations, actions, log-probs, rewards and the optional per-row extras of n rows.
/// `step_of(row)`: the row's step within its trajectory (for a missing timestep).
void read_rows(Reader& r, long long n, Dataset& ds, ReadNotes& notes,
               const std::function<int(Eigen::Index)>& step_of) {
  const auto ni = static_cast<size_t>(n);
  read_observations(r, "/observations", n, ds.obs, notes, step_of);
  std::vector<std::int64_t> ts;
  if (r.read_int_range("/timestep", n, 0, INT32_MAX, &ts, false)) {
    for (size_t k = 0; k < ni; ++k)
      if (ts[k] != ds.obs.timestep(static_cast<Eigen::Index>(k)))
        r.fail("data.E118", "/timestep differs from /observations/timestep at row " + std::to_string(k));
  }
  r.read_float("/actions", n, 2, ds.actions.data());
  if (!r.read_float("/actions_absolute", n, 2, ds.actions_absolute.data(), false)) {
    notes.missing("/actions_absolute (derived as previous action + delta)");
    ds.actions_absolute.col(0) = ds.obs.prev_steer + ds.actions.col(0);
    ds.actions_absolute.col(1) = ds.obs.prev_speed + ds.actions.col(1);
  }
  ds.has_log_probs = r.read_float("/log_probs", n, 2, ds.log_probs.data(), false);
  // All-NaN log-probs are the other way writers mark them absent (a partly NaN column is refused).
  if (ds.has_log_probs && n > 0 && ds.log_probs.array().isNaN().all()) ds.has_log_probs = false;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!ds.has_log_probs) ds.log_probs.setConstant(nan);
  for (Reward rw : kAllRewards) r.read_float(std::string("/rewards/") + reward_name(rw), n, 0, ds.rewards[rw].data());
  const bool have_ts = r.read_float("/timestamps/state", n, 0, ds.t_state.data(), false);
  const bool have_ta = r.read_float("/timestamps/action", n, 0, ds.t_action.data(), false);
  if (!have_ts) ds.t_state.setConstant(nan);
  if (!have_ta) ds.t_action.setConstant(nan);
  if (!have_ts || !have_ta) notes.missing("/timestamps/state and /timestamps/action (NaN)");
  Eigen::VectorXd latency(n);
  if (r.read_float("/timestamps/latency", n, 0, latency.data(), false)) ds.latency = std::move(latency);
  if (r.exists("/message_drops")) {
    for (const std::string& topic : r.members("/message_drops")) {
      std::vector<std::int64_t> d;
      r.read_int_range("/message_drops/" + topic, n, 0, INT32_MAX, &d);
      Eigen::VectorXi v(n);
      for (size_t k = 0; k < ni; ++k) v(static_cast<Eigen::Index>(k)) = static_cast<int>(d[k]);
      ds.message_drops[topic] = std::move(v);
    }
  }
  if (!r.read_float("/true_pose", n, 3, ds.true_pose.data(), false)) {
    ds.true_pose.setConstant(nan);
    notes.missing("/true_pose (diagnostics only; NaN)");
  }
}

/// The agents table: names required, family/parameters/role optional.
void read_agents(Reader& r, Dataset& ds, ReadNotes& notes) {
  const long long na = static_cast<long long>(r.rows_of("/agents/name"));
  const std::vector<std::string> names = r.read_strings("/agents/name", na);
  auto column = [&](const char* path, const std::string& absent_note) {
    if (r.exists(path)) return r.read_strings(path, na);
    notes.missing(absent_note);
    return std::vector<std::string>();
  };
  const AgentRole default_role = ds.meta.split == "eval" ? AgentRole::kEval : AgentRole::kTrain;
  const std::vector<std::string> fams = column("/agents/family", "/agents/family (empty: counted as neither FTG nor PP)"),
                                 params = column("/agents/parameters", "/agents/parameters (\"{}\")"),
                                 roles = column("/agents/role", std::string("/agents/role (all '") +
                                                                    role_name(default_role) + "', from the split)");
  for (long long a = 0; a < na; ++a) {
    const auto k = static_cast<size_t>(a);
    AgentRecord rec;
    rec.name = names[k];
    rec.family = fams.empty() ? "" : fams[k];
    rec.parameters_json = params.empty() ? "{}" : params[k];
    rec.role = default_role;
    if (!roles.empty()) {
      if (roles[k] != "train" && roles[k] != "eval")
        r.fail("data.E118", "/agents/role[" + std::to_string(a) + "] is \"" + roles[k] + "\", expected train or eval");
      rec.role = parse_role(roles[k]);
    }
    ds.agents.push_back(std::move(rec));
  }
}

/// Values the estimators read must be finite (a NaN reward or start pose would poison every estimate).
void require_finite_inputs(Reader& r, const Dataset& ds) {
  require_finite_obs(r, "/observations", ds.obs, ds, false);
  require_finite(r, "/actions", ds.actions, ds, false);
  require_finite(r, "/actions_absolute", ds.actions_absolute, ds, false);
  if (ds.has_log_probs) require_finite(r, "/log_probs", ds.log_probs, ds, false);
  for (Reward rw : kAllRewards) require_finite(r, std::string("/rewards/") + reward_name(rw), ds.rewards[rw], ds, false);
  if (ds.has_final_observations()) require_finite_obs(r, "/final_observations", ds.final_obs, ds, true);
}

}  // namespace

Dataset read_dataset(const fs::path& path, const ReadOptions& options) {
  silence_hdf5();
  Reader r(path);
  const int version = r.check_schema();
  ReadNotes notes;
  Dataset ds;
  ds.meta = read_meta(r, version, notes);
  const long long n = static_cast<long long>(r.rows_of_2d("/actions", 2));
  const Eigen::VectorXi index_tid = read_index(r, n, ds, notes);
  const Eigen::Index nt = ds.num_trajectories();
  read_rows(r, n, ds, notes, [&](Eigen::Index row) {
    const int tr = index_tid(row);
    return tr < 0 || tr >= nt ? 0 : static_cast<int>(row - ds.trajectories[static_cast<size_t>(tr)].start);
  });
  read_agents(r, ds, notes);
  if (r.exists("/final_observations")) {  // schema 2; optional
    read_observations(r, "/final_observations", nt, ds.final_obs, notes,
                      [&](Eigen::Index i) { return static_cast<int>(ds.trajectories[static_cast<size_t>(i)].length); });
  } else {
    notes.missing("/final_observations (each trajectory's observation after its last action; Minari export "
                  "needs it: rebuild or re-import the dataset)");
  }
  std::string err;
  if (!ds.validate(&err)) r.fail("data.E118", "inconsistent contents: " + err);
  require_finite_inputs(r, ds);
  emit_warnings(options, r, ds, notes);
  return ds;
}

}  // namespace f1ope::data
