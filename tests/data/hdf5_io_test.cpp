#include "f1ope/data/hdf5_io.hpp"

#include <gtest/gtest.h>
#include <hdf5/serial/hdf5.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <map>

#include "data/synthetic_dataset.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

using namespace f1ope;
namespace fs = std::filesystem;

namespace {

template <typename A>
bool same_bytes(const A& a, const A& b) {
  return a.size() == b.size() && a.rows() == b.rows() &&
         std::memcmp(a.data(), b.data(), sizeof(typename A::Scalar) * static_cast<size_t>(a.size())) == 0;
}

fs::path write_small(const std::string& tag) {
  const fs::path p = test::temp_dir(tag) / "train.h5";
  data::write_dataset(p, test::small_dataset());
  return p;
}

/// Opens a written file read-write with the raw HDF5 API to damage it in a controlled way.
struct RawFile {
  explicit RawFile(const fs::path& p) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    id = H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    EXPECT_GE(id, 0);
  }
  ~RawFile() { H5Fclose(id); }
  hid_t id;
};

}  // namespace

TEST(Hdf5Io, RoundTripIsBitIdentical) {
  const data::Dataset a = test::small_dataset();
  const fs::path p = write_small("h5rt");
  const data::Dataset b = data::read_dataset(p);
  ASSERT_EQ(b.num_rows(), a.num_rows());
  EXPECT_TRUE(same_bytes(a.obs.scans, b.obs.scans));
  EXPECT_TRUE(same_bytes(a.obs.x, b.obs.x));
  EXPECT_TRUE(same_bytes(a.obs.y, b.obs.y));
  EXPECT_TRUE(same_bytes(a.obs.theta, b.obs.theta));
  EXPECT_TRUE(same_bytes(a.obs.vx, b.obs.vx));
  EXPECT_TRUE(same_bytes(a.obs.vy, b.obs.vy));
  EXPECT_TRUE(same_bytes(a.obs.omega, b.obs.omega));
  EXPECT_TRUE(same_bytes(a.obs.prev_steer, b.obs.prev_steer));
  EXPECT_TRUE(same_bytes(a.obs.prev_speed, b.obs.prev_speed));
  EXPECT_TRUE(same_bytes(a.obs.timestep, b.obs.timestep));
  EXPECT_TRUE(same_bytes(a.actions, b.actions));
  EXPECT_TRUE(same_bytes(a.actions_absolute, b.actions_absolute));
  EXPECT_TRUE(same_bytes(a.log_probs, b.log_probs));
  EXPECT_TRUE(same_bytes(a.terminals, b.terminals));
  EXPECT_TRUE(same_bytes(a.timeouts, b.timeouts));
  for (data::Reward r : data::kAllRewards) EXPECT_TRUE(same_bytes(a.rewards[r], b.rewards[r])) << data::reward_name(r);
  EXPECT_TRUE(same_bytes(a.trajectory_id, b.trajectory_id));
  EXPECT_TRUE(same_bytes(a.agent_id, b.agent_id));
  EXPECT_TRUE(same_bytes(a.start_index, b.start_index));
  EXPECT_TRUE(same_bytes(a.t_state, b.t_state));
  EXPECT_TRUE(same_bytes(a.t_action, b.t_action));
  EXPECT_TRUE(same_bytes(a.true_pose, b.true_pose));
  ASSERT_EQ(b.agents.size(), a.agents.size());
  for (size_t i = 0; i < a.agents.size(); ++i) {
    EXPECT_EQ(b.agents[i].name, a.agents[i].name);
    EXPECT_EQ(b.agents[i].family, a.agents[i].family);
    EXPECT_EQ(b.agents[i].parameters_json, a.agents[i].parameters_json);
    EXPECT_EQ(b.agents[i].role, a.agents[i].role);
  }
  ASSERT_EQ(b.trajectories.size(), a.trajectories.size());
  for (size_t i = 0; i < a.trajectories.size(); ++i) {
    EXPECT_EQ(b.trajectories[i].start, a.trajectories[i].start);
    EXPECT_EQ(b.trajectories[i].length, a.trajectories[i].length);
    EXPECT_EQ(b.trajectories[i].end, a.trajectories[i].end);
    EXPECT_EQ(b.trajectories[i].start_index, a.trajectories[i].start_index);
  }
  EXPECT_EQ(b.meta.seed, 0xFFFFFFFFFFFFFFF1ULL);
  EXPECT_EQ(b.meta.world_yaml, a.meta.world_yaml);
  EXPECT_EQ(b.meta.map_path, a.meta.map_path);
  EXPECT_EQ(b.meta.map_hash, a.meta.map_hash);
  EXPECT_EQ(b.meta.split, "train");
  EXPECT_EQ(b.meta.created_by, "unit test");
  EXPECT_EQ(b.meta.schema_version, 2);
  EXPECT_EQ(b.meta.collection_id, data::collection_id_of(a.meta));  // derived: meta had none
  EXPECT_TRUE(same_bytes(a.latency, b.latency));  // from_episodes: t_action - t_state
  EXPECT_TRUE(b.has_log_probs);
  // Composition attribute defaults to the dataset's own composition.
  EXPECT_EQ(b.meta.composition_json, data::composition_json(a.composition()));
  EXPECT_EQ(data::read_metadata(p).seed, a.meta.seed);
}

TEST(Hdf5Io, StoredCyclicEncodingMatchesTheta) {
  const fs::path p = write_small("h5sin");
  const data::Dataset a = test::small_dataset();
  RawFile f(p);
  hid_t d = H5Dopen2(f.id, "/observations/theta_sin", H5P_DEFAULT);
  ASSERT_GE(d, 0);
  std::vector<double> s(static_cast<size_t>(a.num_rows()));
  ASSERT_GE(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, s.data()), 0);
  H5Dclose(d);
  for (Eigen::Index i = 0; i < a.num_rows(); ++i) EXPECT_EQ(s[static_cast<size_t>(i)], std::sin(a.obs.theta(i)));
}

TEST(Hdf5Io, EmptyDatasetRoundTrips) {
  const fs::path p = test::temp_dir("h5empty") / "e.h5";
  data::Dataset ds = data::Dataset::from_episodes({}, {});
  data::write_dataset(p, ds);
  const data::Dataset b = data::read_dataset(p);
  EXPECT_EQ(b.num_rows(), 0);
  EXPECT_EQ(b.num_trajectories(), 0);
}

TEST(Hdf5Io, SameDatasetGivesIdenticalBytes) {
  const fs::path d = test::temp_dir("h5det");
  data::write_dataset(d / "a.h5", test::small_dataset());
  data::write_dataset(d / "b.h5", test::small_dataset());
  EXPECT_EQ(read_file(d / "a.h5"), read_file(d / "b.h5"));
}

TEST(Hdf5Io, InterruptedWriteLeavesPreviousFileIntact) {
  const fs::path p = write_small("h5int");
  const std::string before = read_file(p);
  data::Dataset other = test::small_dataset(99);
  data::WriteOptions opt;
  std::vector<std::string> written;
  opt.on_dataset_written = [&](const std::string& path) {
    written.push_back(path);
    if (path == "/observations/lidar") throw std::runtime_error("killed");
  };
  EXPECT_THROW(data::write_dataset(p, other, opt), std::runtime_error);
  EXPECT_GT(written.size(), 5u);  // it was interrupted mid-way
  EXPECT_EQ(read_file(p), before);
  EXPECT_FALSE(fs::exists(temp_path_for(p)));
  // Same for a first write: no file under the final name.
  const fs::path q = p.parent_path() / "new.h5";
  EXPECT_THROW(data::write_dataset(q, other, opt), std::runtime_error);
  EXPECT_FALSE(fs::exists(q));
  EXPECT_FALSE(fs::exists(temp_path_for(q)));
}

TEST(Hdf5Io, InvalidDatasetIsNotWritten) {
  data::Dataset ds = test::small_dataset();
  ds.agent_id(0) = 2;
  const fs::path p = test::temp_dir("h5inv") / "x.h5";
  EXPECT_THROW_MSG(data::write_dataset(p, ds), ShapeError, "data.E100");
  EXPECT_FALSE(fs::exists(p));
  data::WriteOptions opt;
  opt.compression_level = 11;
  EXPECT_THROW_MSG(data::write_dataset(p, test::small_dataset(), opt), ConfigError, "data.E107");
}

TEST(Hdf5Io, MissingFile) {
  EXPECT_THROW_MSG(data::read_dataset("/nonexistent/train.h5"), IoError,
                   "[f1ope.data.E110] dataset file /nonexistent/train.h5 does not exist");
}

TEST(Hdf5IoBadInput, NotAnHdf5File) {
  const fs::path p = test::temp_dir("h5txt") / "train.h5";
  write_file_atomically(p, "x,y\n1,2\n");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "data.E111");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, p.string());
}

TEST(Hdf5IoBadInput, TruncatedFile) {
  const fs::path p = write_small("h5trunc");
  const std::string bytes = read_file(p);
  write_file_atomically(p, bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "data.E111");
}

TEST(Hdf5IoBadInput, CorruptChunkIsDetectedByChecksum) {
  const fs::path p = write_small("h5corrupt");
  haddr_t addr = 0;
  {
    RawFile f(p);
    hid_t d = H5Dopen2(f.id, "/observations/lidar", H5P_DEFAULT);
    hsize_t offset[2];
    unsigned mask = 0;
    hsize_t size = 0;
    hid_t space = H5Dget_space(d);
    ASSERT_GE(H5Dget_chunk_info(d, space, 0, offset, &mask, &addr, &size), 0);
    H5Sclose(space);
    H5Dclose(d);
  }
  std::string bytes = read_file(p);
  ASSERT_LT(addr + 20, bytes.size());
  bytes[addr + 20] = static_cast<char>(bytes[addr + 20] ^ 0x5A);
  write_file_atomically(p, bytes);
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "cannot read dataset /observations/lidar");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "data.E117");
}

TEST(Hdf5IoBadInput, ForeignHdf5File) {
  const fs::path p = test::temp_dir("h5foreign") / "other.h5";
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  hsize_t n = 3;
  hid_t s = H5Screate_simple(1, &n, nullptr);
  hid_t d = H5Dcreate2(f, "observations", H5T_NATIVE_DOUBLE, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dclose(d);
  H5Sclose(s);
  H5Fclose(f);
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "[f1ope.data.E112] dataset file " + p.string() +
                                                       ": not an f1ope dataset");
}

namespace {
/// Overwrites the root attribute schema_version of a written file.
void set_schema_version(const fs::path& p, int v) {
  RawFile f(p);
  hid_t a = H5Aopen(f.id, "schema_version", H5P_DEFAULT);
  ASSERT_GE(H5Awrite(a, H5T_NATIVE_INT, &v), 0);
  H5Aclose(a);
}
}  // namespace

TEST(Hdf5IoBadInput, WrongSchemaVersion) {
  const fs::path p = write_small("h5ver");
  set_schema_version(p, 3);
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "[f1ope.data.E113]");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "unsupported schema_version 3");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "update f1ope");
}

TEST(Hdf5IoBadInput, MissingDatasetIsNamed) {
  const fs::path p = write_small("h5miss");
  {
    RawFile f(p);
    ASSERT_GE(H5Ldelete(f.id, "/rewards/checkpoint", H5P_DEFAULT), 0);
  }
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "data.E114");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "missing dataset /rewards/checkpoint");
}

TEST(Hdf5IoBadInput, MissingRequiredAttributeIsNamed) {
  const fs::path p = write_small("h5missa");
  {
    RawFile f(p);
    ASSERT_GE(H5Adelete(f.id, "schema_version"), 0);
  }
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "[f1ope.data.E114]");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "missing root attribute 'schema_version'");
}

namespace {
/// Replaces a dataset by one of another type/shape.
void replace_dataset(const fs::path& p, const char* path, hid_t type, std::vector<hsize_t> dims) {
  RawFile f(p);
  ASSERT_GE(H5Ldelete(f.id, path, H5P_DEFAULT), 0);
  hid_t s = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  hid_t d = H5Dcreate2(f.id, path, type, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(d, 0);
  H5Dclose(d);
  H5Sclose(s);
}
}  // namespace

TEST(Hdf5IoBadInput, WrongDtypeIsNamed) {
  const fs::path p = write_small("h5dtype");
  replace_dataset(p, "/observations/poses_x", H5T_STD_I32LE, {56});
  EXPECT_THROW_MSG(data::read_dataset(p), IoError,
                   "dataset /observations/poses_x has dtype int32, expected a float type (float32 or float64)");
  const fs::path q = write_small("h5dtype2");
  replace_dataset(q, "/terminals", H5T_IEEE_F64LE, {56});
  EXPECT_THROW_MSG(data::read_dataset(q), IoError, "dataset /terminals has dtype float64, expected bool");
}

TEST(Hdf5IoBadInput, WrongShapeIsNamed) {
  const fs::path p = write_small("h5shape");
  replace_dataset(p, "/observations/lidar", H5T_IEEE_F32LE, {56, 53});
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "dataset /observations/lidar has shape (56, 53), expected (56, 54)");
  const fs::path q = write_small("h5rows");
  replace_dataset(q, "/terminals", H5T_STD_U8LE, {55});
  EXPECT_THROW_MSG(data::read_dataset(q), IoError, "data.E115");
}

namespace {
/// Reads `n` values of a dataset, lets `edit` change them and writes them back.
template <typename T>
void edit_dataset(const fs::path& p, const char* path, hid_t mem_type, size_t n,
                  const std::function<void(std::vector<T>&)>& edit) {
  RawFile f(p);
  hid_t d = H5Dopen2(f.id, path, H5P_DEFAULT);
  std::vector<T> v(n);
  ASSERT_GE(H5Dread(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
  edit(v);
  ASSERT_GE(H5Dwrite(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
  H5Dclose(d);
}
}  // namespace

TEST(Hdf5IoBadInput, InconsistentContents) {
  const fs::path p = write_small("h5incons");
  edit_dataset<std::int64_t>(p, "/trajectories/length", H5T_NATIVE_INT64, 7, [](std::vector<std::int64_t>& len) {
    len[0] += 1;
    len[1] -= 1;
  });
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "data.E118");
}

TEST(Hdf5Io, FixedLengthStringsAreAccepted) {
  // Writers such as h5py with dtype "S8" store fixed-length strings; the reader accepts them.
  const fs::path p = write_small("h5fixed");
  {
    RawFile f(p);
    ASSERT_GE(H5Ldelete(f.id, "/agents/family", H5P_DEFAULT), 0);
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, 4);
    const hsize_t n = 3;
    hid_t s = H5Screate_simple(1, &n, nullptr);
    hid_t d = H5Dcreate2(f.id, "/agents/family", t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const char buf[12] = {'P', 'P', 0, 0, 'P', 'P', 0, 0, 'F', 'T', 'G', 0};
    ASSERT_GE(H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf), 0);
    H5Dclose(d);
    H5Sclose(s);
    H5Tclose(t);
  }
  const data::Dataset b = data::read_dataset(p);
  EXPECT_EQ(b.agents[0].family, "PP");
  EXPECT_EQ(b.agents[2].family, "FTG");
  EXPECT_EQ(b.composition().ftg, 1);
}

// --- schema 2: final observations, importer fields, tolerant reading, warnings ---------------

namespace {

/// The small dataset with a final observation per trajectory (values unlike any row).
data::Dataset small_with_final_obs() {
  data::Dataset ds = test::small_dataset();
  const Eigen::Index m = ds.num_trajectories();
  ds.final_obs.resize(m);
  for (Eigen::Index i = 0; i < m; ++i) {
    const data::TrajectoryInfo& t = ds.trajectories[static_cast<size_t>(i)];
    const Eigen::Index last = t.end_row() - 1;
    ds.final_obs.set_row(i, ds.obs, last);
    ds.final_obs.x[i] += 0.125 * static_cast<double>(i + 1);
    ds.final_obs.scans(i, 7) = 0.25f;
    ds.final_obs.timestep[i] = static_cast<int>(t.length);
    ds.final_obs.prev_steer[i] = ds.actions_absolute(last, 0);
    ds.final_obs.prev_speed[i] = ds.actions_absolute(last, 1);
  }
  return ds;
}

/// Every field of two datasets bit-identical (rows, tables, metadata).
::testing::AssertionResult same_dataset(const data::Dataset& a, const data::Dataset& b) {
  auto obs_same = [](const sim::ObservationBatch& x, const sim::ObservationBatch& y) {
    return same_bytes(x.scans, y.scans) && same_bytes(x.x, y.x) && same_bytes(x.y, y.y) &&
           same_bytes(x.theta, y.theta) && same_bytes(x.vx, y.vx) && same_bytes(x.vy, y.vy) &&
           same_bytes(x.omega, y.omega) && same_bytes(x.prev_steer, y.prev_steer) &&
           same_bytes(x.prev_speed, y.prev_speed) && same_bytes(x.timestep, y.timestep);
  };
  if (!obs_same(a.obs, b.obs)) return ::testing::AssertionFailure() << "observations differ";
  if (!obs_same(a.final_obs, b.final_obs)) return ::testing::AssertionFailure() << "final observations differ";
  if (!same_bytes(a.actions, b.actions) || !same_bytes(a.actions_absolute, b.actions_absolute) ||
      !same_bytes(a.log_probs, b.log_probs) || !same_bytes(a.terminals, b.terminals) ||
      !same_bytes(a.timeouts, b.timeouts) || !same_bytes(a.trajectory_id, b.trajectory_id) ||
      !same_bytes(a.agent_id, b.agent_id) || !same_bytes(a.start_index, b.start_index) ||
      !same_bytes(a.t_state, b.t_state) || !same_bytes(a.t_action, b.t_action) ||
      !same_bytes(a.true_pose, b.true_pose) || !same_bytes(a.latency, b.latency))
    return ::testing::AssertionFailure() << "per-row columns differ";
  for (data::Reward r : data::kAllRewards)
    if (!same_bytes(a.rewards[r], b.rewards[r])) return ::testing::AssertionFailure() << "rewards differ";
  if (a.agents.size() != b.agents.size()) return ::testing::AssertionFailure() << "agent count differs";
  for (size_t i = 0; i < a.agents.size(); ++i)
    if (a.agents[i].name != b.agents[i].name || a.agents[i].family != b.agents[i].family ||
        a.agents[i].parameters_json != b.agents[i].parameters_json || a.agents[i].role != b.agents[i].role)
      return ::testing::AssertionFailure() << "agent " << i << " differs";
  if (a.trajectories.size() != b.trajectories.size()) return ::testing::AssertionFailure() << "trajectory count";
  for (size_t i = 0; i < a.trajectories.size(); ++i) {
    const auto &x = a.trajectories[i], &y = b.trajectories[i];
    if (x.start != y.start || x.length != y.length || x.end != y.end || x.terminal != y.terminal ||
        x.agent_id != y.agent_id || x.start_index != y.start_index)
      return ::testing::AssertionFailure() << "trajectory " << i << " differs";
  }
  const auto &m = a.meta, &n = b.meta;
  if (m.split != n.split || m.world_yaml != n.world_yaml || m.map_path != n.map_path || m.map_hash != n.map_hash ||
      m.seed != n.seed || m.f1ope_version != n.f1ope_version || m.created_by != n.created_by ||
      m.composition_json != n.composition_json || m.collection_id != n.collection_id ||
      m.schema_version != n.schema_version)
    return ::testing::AssertionFailure() << "metadata differs";
  if (a.has_log_probs != b.has_log_probs || a.message_drops != b.message_drops)
    return ::testing::AssertionFailure() << "log-prob flag or message drops differ";
  return ::testing::AssertionSuccess();
}

std::vector<std::string> warnings_of(const fs::path& p) {
  std::vector<std::string> w;
  data::ReadOptions opt;
  opt.on_warning = [&](const std::string& m) { w.push_back(m); };
  (void)data::read_dataset(p, opt);
  return w;
}

bool any_contains(const std::vector<std::string>& v, const std::string& s) {
  for (const std::string& x : v)
    if (x.find(s) != std::string::npos) return true;
  return false;
}

}  // namespace

TEST(Hdf5Io, FinalObservationRoundTrip) {
  data::Dataset a = small_with_final_obs();
  a.meta.collection_id = data::collection_id_of(a.meta);
  a.meta.composition_json = data::composition_json(a.composition());
  const fs::path p = test::temp_dir("h5final") / "train.h5";
  data::write_dataset(p, a);
  const data::Dataset b = data::read_dataset(p);
  ASSERT_TRUE(b.has_final_observations());
  EXPECT_EQ(b.num_rows(), a.num_rows());  // the transition rows are unchanged: estimators see N rows
  EXPECT_TRUE(same_dataset(a, b));
  const sim::ObservationBatch f = b.trajectory(3).final_observation();
  EXPECT_EQ(f.timestep[0], b.trajectories[3].length);
  EXPECT_EQ(f.x[0], a.final_obs.x[3]);
  EXPECT_EQ(f.scans(0, 7), 0.25f);
  // Without final observations: none stored, none read, and the view says so.
  const fs::path q = write_small("h5nofinal");
  const data::Dataset c = data::read_dataset(q);
  EXPECT_FALSE(c.has_final_observations());
  EXPECT_THROW_MSG(c.trajectory(0).final_observation(), ShapeError, "records no final observations");
}

TEST(Hdf5Io, FinalObservationFromEpisodes) {
  std::vector<data::EpisodeLog> eps = test::small_episodes();
  for (data::EpisodeLog& e : eps) {
    e.final_obs.resize(1);
    e.final_obs.set_row(0, e.obs, e.length() - 1);
    e.final_obs.timestep[0] = static_cast<int>(e.length());
  }
  const data::Dataset ds = data::Dataset::from_episodes(eps, test::small_agents());
  ASSERT_TRUE(ds.has_final_observations());
  for (size_t i = 0; i < eps.size(); ++i) EXPECT_EQ(ds.final_obs.timestep[static_cast<Eigen::Index>(i)], eps[i].length());
  eps[2].final_obs.resize(0);  // all or none
  EXPECT_THROW_MSG(data::Dataset::from_episodes(eps, test::small_agents()), ShapeError, "all or none");
}

TEST(Hdf5Io, ImporterFieldsRoundTrip) {
  data::Dataset a = test::small_dataset();
  a.meta.collection_id = "import:abc";
  a.latency.setConstant(0.0375);
  a.latency(4) = std::numeric_limits<double>::quiet_NaN();  // unknown for one row
  a.message_drops["scan"] = Eigen::VectorXi::Zero(a.num_rows());
  a.message_drops["scan"](10) = 2;
  a.message_drops["pose"] = Eigen::VectorXi::Constant(a.num_rows(), 1);
  a.has_log_probs = false;
  a.log_probs.setConstant(std::numeric_limits<double>::quiet_NaN());
  const fs::path p = test::temp_dir("h5imp") / "eval.h5";
  data::write_dataset(p, a);
  std::vector<std::string> w;
  data::ReadOptions opt;
  opt.on_warning = [&](const std::string& m) { w.push_back(m); };
  const data::Dataset b = data::read_dataset(p, opt);
  EXPECT_EQ(b.meta.collection_id, "import:abc");
  EXPECT_FALSE(b.has_log_probs);
  EXPECT_TRUE(b.log_probs.array().isNaN().all());
  EXPECT_EQ(b.latency(0), 0.0375);
  EXPECT_TRUE(std::isnan(b.latency(4)));
  ASSERT_EQ(b.message_drops.size(), 2u);
  EXPECT_EQ(b.message_drops.at("scan")(10), 2);
  EXPECT_EQ(b.message_drops.at("pose").sum(), b.num_rows());
  EXPECT_TRUE(any_contains(w, "[f1ope.data.E1713]"));
  EXPECT_THROW_MSG(b.require_log_probs("estimate --method tpdwis"), ConfigError, "[f1ope.data.E1707] estimate --method tpdwis");
  // The other way to mark them absent: an all-NaN /log_probs column (a partly NaN one is refused).
  a.has_log_probs = true;
  data::write_dataset(p, a);
  EXPECT_FALSE(data::read_dataset(p, opt).has_log_probs);
  a.log_probs.setConstant(-1.0);
  a.log_probs(3, 1) = std::numeric_limits<double>::quiet_NaN();
  data::write_dataset(p, a);
  EXPECT_THROW_MSG(data::read_dataset(p, opt), IoError, "/log_probs[3, 1] = nan is not finite");
}

TEST(Hdf5Io, MissingOptionalFieldsAreOneWarning) {
  const fs::path p = write_small("h5opt");
  {
    RawFile f(p);
    ASSERT_GE(H5Ldelete(f.id, "/true_pose", H5P_DEFAULT), 0);
    ASSERT_GE(H5Ldelete(f.id, "/timestamps", H5P_DEFAULT), 0);
    ASSERT_GE(H5Adelete(f.id, "world"), 0);
  }
  const std::vector<std::string> w = warnings_of(p);
  int optional = 0;
  for (const std::string& m : w) optional += m.find("[f1ope.data.E1710]") != std::string::npos ? 1 : 0;
  EXPECT_EQ(optional, 1) << "one warning lists every absent optional field";
  EXPECT_TRUE(any_contains(w, "/true_pose"));
  EXPECT_TRUE(any_contains(w, "/timestamps/state"));
  EXPECT_TRUE(any_contains(w, "root attribute 'world'"));
  EXPECT_TRUE(any_contains(w, p.string()));
  const data::Dataset b = data::read_dataset(p, data::ReadOptions{[](const std::string&) {}});
  EXPECT_TRUE(b.true_pose.array().isNaN().all());
  EXPECT_TRUE(b.t_state.array().isNaN().all());
  EXPECT_EQ(b.meta.world_yaml, "");
  // The default sink prints each distinct warning once per process.
  testing::internal::CaptureStderr();
  (void)data::read_dataset(p);
  (void)data::read_dataset(p);
  const std::string err = testing::internal::GetCapturedStderr();
  size_t count = 0;
  for (size_t at = err.find("[f1ope.data.E1710]"); at != std::string::npos; at = err.find("[f1ope.data.E1710]", at + 1))
    ++count;
  EXPECT_EQ(count, 1u) << err;
}

TEST(Hdf5Io, EmptyMapHashWarnsThatTheMapCheckIsOff) {
  const fs::path p = write_small("h5nohash");  // small_dataset records no map hash
  const std::vector<std::string> w = warnings_of(p);
  EXPECT_TRUE(any_contains(w, "[f1ope.data.E1711]")) << (w.empty() ? "" : w[0]);
  EXPECT_TRUE(any_contains(w, "the map check is off"));
  data::Dataset ds = test::small_dataset();
  ds.meta.map_hash = "0123456789abcdef";
  const fs::path q = test::temp_dir("h5hash") / "t.h5";
  data::write_dataset(q, ds);
  EXPECT_FALSE(any_contains(warnings_of(q), "[f1ope.data.E1711]"));
}

TEST(Hdf5Io, Version1FileReadsCompatibly) {
  // A schema-1 file: no collection id, no final observations, variable-length strings.
  const fs::path p = write_small("h5v1");
  set_schema_version(p, 1);
  {
    RawFile f(p);
    ASSERT_GE(H5Adelete(f.id, "collection_id"), 0);
    ASSERT_GE(H5Ldelete(f.id, "/agents/name", H5P_DEFAULT), 0);
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, H5T_CSET_UTF8);
    const hsize_t n = 3;
    hid_t s = H5Screate_simple(1, &n, nullptr);
    hid_t d = H5Dcreate2(f.id, "/agents/name", t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const auto agents = test::small_agents();
    const char* names[3] = {agents[0].name.c_str(), agents[1].name.c_str(), agents[2].name.c_str()};
    ASSERT_GE(H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, names), 0);
    H5Dclose(d);
    H5Sclose(s);
    H5Tclose(t);
  }
  const std::vector<std::string> w = warnings_of(p);
  EXPECT_TRUE(any_contains(w, "[f1ope.data.E1712]"));
  EXPECT_TRUE(any_contains(w, "/final_observations"));
  const data::Dataset b = data::read_dataset(p, data::ReadOptions{[](const std::string&) {}});
  EXPECT_EQ(b.meta.schema_version, 1);
  EXPECT_EQ(b.meta.collection_id, "");
  EXPECT_EQ(b.agents[2].name, test::small_agents()[2].name);
  EXPECT_TRUE(same_bytes(b.rewards.progress, test::small_dataset().rewards.progress));
}

// A file as h5py writes it from numpy (bool masks, float32 arrays, int64 ids, vlen strings,
// int64 attributes), with only the fields the estimators need: it loads, with warnings.
TEST(Hdf5Io, MinimalH5pyStyleFileLoads) {
  const fs::path p = test::temp_dir("h5py") / "minimal.h5";
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  hid_t vstr = H5Tcopy(H5T_C_S1);
  H5Tset_size(vstr, H5T_VARIABLE);
  H5Tset_cset(vstr, H5T_CSET_UTF8);
  auto attr_str = [&](const char* name, const char* value) {
    hid_t s = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(f, name, vstr, s, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, vstr, &value);
    H5Aclose(a);
    H5Sclose(s);
  };
  attr_str("format", "f1ope.dataset");
  attr_str("split", "eval");
  {
    const std::int64_t v = 2;
    hid_t s = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(f, "schema_version", H5T_STD_I64LE, s, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
    H5Sclose(s);
  }
  // numpy bool = HDF5 enum {FALSE = 0, TRUE = 1} over int8 (h5py's mapping).
  hid_t boolean = H5Tenum_create(H5T_NATIVE_INT8);
  std::int8_t fv = 0, tv = 1;
  H5Tenum_insert(boolean, "FALSE", &fv);
  H5Tenum_insert(boolean, "TRUE", &tv);
  auto put = [&](const char* path, hid_t type, std::vector<hsize_t> dims, const void* data) {
    hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    hid_t s = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
    hid_t d = H5Dcreate2(f, path, type, s, lcpl, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(d, 0) << path;
    ASSERT_GE(H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), 0) << path;
    H5Dclose(d);
    H5Sclose(s);
    H5Pclose(lcpl);
  };
  // Two trajectories of 3 and 2 rows: the first truncated, the second terminated.
  const hsize_t n = 5;
  std::vector<float> x{0.f, 0.1f, 0.2f, 1.f, 1.25f}, zeros(n, 0.f), theta{0.5f, 0.5f, 0.5f, 1.f, 1.f};
  std::vector<float> speed(n, 0.5f), lidar(n * 54, 0.75f), actions(n * 2, 0.0625f);
  for (const char* k : {"/observations/poses_x", "/observations/poses_y"}) put(k, H5T_NATIVE_FLOAT, {n}, x.data());
  put("/observations/theta", H5T_NATIVE_FLOAT, {n}, theta.data());
  for (const char* k : {"/observations/linear_vels_x", "/observations/linear_vels_y", "/observations/ang_vels_z",
                        "/observations/previous_action_steer"})
    put(k, H5T_NATIVE_FLOAT, {n}, zeros.data());
  put("/observations/previous_action_speed", H5T_NATIVE_FLOAT, {n}, speed.data());
  put("/observations/lidar", H5T_NATIVE_FLOAT, {n, 54}, lidar.data());
  put("/actions", H5T_NATIVE_FLOAT, {n, 2}, actions.data());
  std::vector<double> lp(n * 2, -1.5);
  put("/log_probs", H5T_NATIVE_DOUBLE, {n, 2}, lp.data());
  const std::int8_t term[] = {0, 0, 0, 0, 1}, tout[] = {0, 0, 1, 0, 0};
  put("/terminals", boolean, {n}, term);
  put("/timeouts", boolean, {n}, tout);
  std::vector<float> r{1.f, 2.f, 0.f, 4.f, 0.f};
  for (const char* k : {"/rewards/progress", "/rewards/checkpoint", "/rewards/lifetime", "/rewards/min_action"})
    put(k, H5T_NATIVE_FLOAT, {n}, r.data());
  const std::int64_t len[] = {3, 2}, agent[] = {1, 0};
  put("/trajectories/length", H5T_STD_I64LE, {2}, len);
  put("/trajectories/agent_id", H5T_STD_I64LE, {2}, agent);
  const char* names[] = {"agentA", "agentB"};
  put("/agents/name", vstr, {2}, names);
  H5Tclose(boolean);
  H5Tclose(vstr);
  H5Fclose(f);

  std::vector<std::string> w;
  data::ReadOptions opt;
  opt.on_warning = [&](const std::string& m) { w.push_back(m); };
  const data::Dataset ds = data::read_dataset(p, opt);
  ASSERT_EQ(ds.num_rows(), 5);
  ASSERT_EQ(ds.num_trajectories(), 2);
  EXPECT_EQ(ds.trajectories[1].start, 3);
  EXPECT_FALSE(ds.trajectories[0].terminal);
  EXPECT_TRUE(ds.trajectories[1].terminal);
  EXPECT_EQ(ds.trajectories[1].end, data::EpisodeEnd::kTerminal);
  EXPECT_EQ(ds.trajectories[0].agent_id, 1);
  EXPECT_EQ(ds.agent_id(4), 0);
  EXPECT_EQ(ds.obs.x(4), 1.25);  // float32 -> float64 exactly
  EXPECT_EQ(ds.obs.timestep(4), 1);  // derived: step within its trajectory
  EXPECT_EQ(ds.obs.scans(2, 53), 0.75f);
  EXPECT_EQ(ds.actions(1, 1), 0.0625);
  EXPECT_EQ(ds.actions_absolute(1, 1), 0.5625);  // derived: previous action + delta
  EXPECT_EQ(ds.rewards.checkpoint(3), 4.0);
  EXPECT_EQ(ds.agents[0].name, "agentA");
  EXPECT_EQ(ds.agents[1].role, data::AgentRole::kEval);  // from the split
  EXPECT_TRUE(ds.has_log_probs);
  EXPECT_TRUE(any_contains(w, "[f1ope.data.E1710]"));
  EXPECT_TRUE(any_contains(w, "/true_pose"));
  EXPECT_TRUE(any_contains(w, "/final_observations"));
  EXPECT_TRUE(any_contains(w, "[f1ope.data.E1711]"));
  EXPECT_TRUE(any_contains(w, "[f1ope.data.E1712]"));
}

TEST(Hdf5IoBadInput, NanRewardOrStartPoseIsRefused) {
  data::Dataset ds = test::small_dataset();
  ds.rewards.progress(ds.trajectories[2].start + 1) = std::numeric_limits<double>::quiet_NaN();
  const fs::path p = test::temp_dir("h5nan") / "eval.h5";
  data::write_dataset(p, ds);
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "[f1ope.data.E1701]");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "/rewards/progress[" + std::to_string(ds.trajectories[2].start + 1) +
                                                       "] = nan is not finite (trajectory 2, step 1)");
  data::Dataset d2 = test::small_dataset();
  d2.obs.x(d2.trajectories[4].start) = std::numeric_limits<double>::infinity();  // a start pose
  data::write_dataset(p, d2);
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "/observations/poses_x[");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "(trajectory 4, step 0)");
}

TEST(Hdf5IoBadInput, FlagOtherThanZeroOrOneIsRefused) {
  const fs::path p = write_small("h5flag");
  edit_dataset<std::uint8_t>(p, "/timeouts", H5T_NATIVE_UINT8, 56, [](std::vector<std::uint8_t>& v) { v[4] = 2; });
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "/timeouts[4] = 2: a flag must be 0 or 1");
}

namespace {

/// Byte ranges [begin, end) of the raw data chunks of every dataset in the file (everything else
/// is metadata: superblock, object headers with attributes, chunk indexes, gaps).
std::vector<std::pair<haddr_t, haddr_t>> chunk_ranges(const fs::path& p) {
  std::vector<std::pair<haddr_t, haddr_t>> out;
  RawFile f(p);
  struct Ctx {
    hid_t file;
    std::vector<std::pair<haddr_t, haddr_t>>* out;
  } ctx{f.id, &out};
  H5Ovisit(
      f.id, H5_INDEX_NAME, H5_ITER_INC,
      [](hid_t, const char* name, const H5O_info_t* info, void* data) -> herr_t {
        auto* c = static_cast<Ctx*>(data);
        if (info->type != H5O_TYPE_DATASET) return 0;
        hid_t d = H5Dopen2(c->file, name, H5P_DEFAULT);
        hid_t s = H5Dget_space(d);
        hsize_t nchunks = 0;
        if (H5Dget_num_chunks(d, s, &nchunks) >= 0) {
          for (hsize_t i = 0; i < nchunks; ++i) {
            hsize_t off[2];
            unsigned mask = 0;
            haddr_t addr = 0;
            hsize_t size = 0;
            if (H5Dget_chunk_info(d, s, i, off, &mask, &addr, &size) >= 0) c->out->emplace_back(addr, addr + size);
          }
        }
        H5Sclose(s);
        H5Dclose(d);
        return 0;
      },
      &ctx);
  return out;
}

}  // namespace

// Issue: a one-byte change in the strings region crashed the reader (SIGSEGV in H5HG_read). Every
// mutant of the metadata bytes (and of the agents' string chunks) must either load data
// identical to the original or fail with an f1ope error id; each runs in a child process, so a
// crash is reported with its offset instead of ending the test. F1OPE_H5_MUTANTS=all flips every
// such byte, F1OPE_H5_MUTANTS=K flips K evenly spread ones (default 150).
TEST(Hdf5IoBadInput, OneByteCorruptionNeverCrashesOrLies) {
  const data::Dataset original = small_with_final_obs();
  const fs::path dir = test::temp_dir("h5mut");
  const fs::path clean = dir / "clean.h5";
  data::write_dataset(clean, original);
  const data::Dataset reference = data::read_dataset(clean, data::ReadOptions{[](const std::string&) {}});
  const std::string bytes = read_file(clean);
  const auto chunks = chunk_ranges(clean);
  std::vector<size_t> candidates;
  for (size_t i = 0; i < bytes.size(); ++i) {
    bool in_chunk = false;
    for (const auto& [b, e] : chunks) in_chunk = in_chunk || (i >= b && i < e);
    if (!in_chunk) candidates.push_back(i);
  }
  // The strings (agents table, attributes) are in chunks / object headers: add the agents' chunks.
  {
    RawFile f(clean);
    for (const char* path : {"/agents/name", "/agents/family", "/agents/parameters", "/agents/role"}) {
      hid_t d = H5Dopen2(f.id, path, H5P_DEFAULT);
      hid_t s = H5Dget_space(d);
      hsize_t off[1];
      unsigned mask = 0;
      haddr_t addr = 0;
      hsize_t size = 0;
      if (H5Dget_chunk_info(d, s, 0, off, &mask, &addr, &size) >= 0)
        for (hsize_t k = 0; k < size; ++k) candidates.push_back(static_cast<size_t>(addr + k));
      H5Sclose(s);
      H5Dclose(d);
    }
  }
  ASSERT_GT(candidates.size(), 1000u);
  const char* env = std::getenv("F1OPE_H5_MUTANTS");
  const bool all = env && std::string(env) == "all";
  const size_t asked = env && !all ? static_cast<size_t>(std::strtoul(env, nullptr, 10)) : 0;
  const size_t count = all ? candidates.size() : std::clamp<size_t>(asked > 0 ? asked : 150, 1, candidates.size());
  int identical = 0, refused = 0;
  std::map<std::string, int> ids;
  for (size_t m = 0; m < count; ++m) {
    const size_t at = candidates[all ? m : m * candidates.size() / count];
    std::string mutant = bytes;
    mutant[at] = static_cast<char>(mutant[at] ^ 0xFF);
    const fs::path p = dir / "mutant.h5";
    {
      std::ofstream out(p, std::ios::binary | std::ios::trunc);
      out.write(mutant.data(), static_cast<std::streamsize>(mutant.size()));
    }
    fflush(nullptr);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {  // child: 0 identical, 1 refused with an id, 2 loaded changed data, 3 error without id
      int code = 3;
      try {
        const data::Dataset d = data::read_dataset(p, data::ReadOptions{[](const std::string&) {}});
        code = same_dataset(reference, d) ? 0 : 2;
      } catch (const Error& e) {
        const std::string what = e.what();
        code = what.rfind("[f1ope.data.E", 0) == 0 ? 1 : 3;
        if (code == 1) {
          std::ofstream id(dir / "id.txt", std::ios::trunc);
          id << what.substr(1, what.find(']') - 1);
          if (std::getenv("F1OPE_H5_MUTANTS_VERBOSE")) std::fprintf(stderr, "mutant %zu: %s\n", at, what.c_str());
        }
      } catch (...) {
      }
      _exit(code);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status)) << "mutant at byte " << at << " crashed the reader (signal "
                                   << (WIFSIGNALED(status) ? WTERMSIG(status) : 0) << ")";
    const int code = WEXITSTATUS(status);
    ASSERT_TRUE(code == 0 || code == 1) << "mutant at byte " << at << ": "
                                        << (code == 2 ? "loaded silently changed data" : "error without an f1ope id");
    identical += code == 0;
    refused += code == 1;
    if (code == 1) ids[read_file(dir / "id.txt")] += 1;
  }
  std::string summary;
  for (const auto& [id, k] : ids) summary += " " + id + ":" + std::to_string(k);
  std::printf("[ mutants  ] %zu one-byte mutants of %zu candidate bytes (file %zu bytes): %d identical, %d refused (%s)\n",
              count, candidates.size(), bytes.size(), identical, refused, summary.c_str());
  EXPECT_GT(refused, static_cast<int>(count) / 3);  // the checksums do notice
}
