#include "f1ope/data/hdf5_io.hpp"

#include <gtest/gtest.h>
#include <hdf5/serial/hdf5.h>

#include <cstring>
#include <fstream>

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
  EXPECT_EQ(b.meta.schema_version, 1);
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

TEST(Hdf5Io, NotAnHdf5File) {
  const fs::path p = test::temp_dir("h5txt") / "train.h5";
  write_file_atomically(p, "x,y\n1,2\n");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "data.E111");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, p.string());
}

TEST(Hdf5Io, TruncatedFile) {
  const fs::path p = write_small("h5trunc");
  const std::string bytes = read_file(p);
  write_file_atomically(p, bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "data.E111");
}

TEST(Hdf5Io, CorruptChunkIsDetectedByChecksum) {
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

TEST(Hdf5Io, ForeignHdf5File) {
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

TEST(Hdf5Io, WrongSchemaVersion) {
  const fs::path p = write_small("h5ver");
  {
    RawFile f(p);
    hid_t a = H5Aopen(f.id, "schema_version", H5P_DEFAULT);
    const int v = 2;
    H5Awrite(a, H5T_NATIVE_INT, &v);
    H5Aclose(a);
  }
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "[f1ope.data.E113]");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "unsupported schema_version 2");
}

TEST(Hdf5Io, MissingDatasetIsNamed) {
  const fs::path p = write_small("h5miss");
  {
    RawFile f(p);
    ASSERT_GE(H5Ldelete(f.id, "/rewards/checkpoint", H5P_DEFAULT), 0);
  }
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "data.E114");
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "missing dataset /rewards/checkpoint");
}

TEST(Hdf5Io, MissingGroupIsNamed) {
  const fs::path p = write_small("h5missg");
  {
    RawFile f(p);
    ASSERT_GE(H5Ldelete(f.id, "/timestamps", H5P_DEFAULT), 0);
  }
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "missing dataset /timestamps/state");
}

TEST(Hdf5Io, MissingAttributeIsNamed) {
  const fs::path p = write_small("h5missa");
  {
    RawFile f(p);
    ASSERT_GE(H5Adelete(f.id, "map_hash"), 0);
  }
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "missing root attribute 'map_hash'");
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

TEST(Hdf5Io, WrongDtypeIsNamed) {
  const fs::path p = write_small("h5dtype");
  replace_dataset(p, "/observations/poses_x", H5T_IEEE_F32LE, {56});
  EXPECT_THROW_MSG(data::read_dataset(p), IoError,
                   "dataset /observations/poses_x has dtype float32, expected float64");
}

TEST(Hdf5Io, WrongShapeIsNamed) {
  const fs::path p = write_small("h5shape");
  replace_dataset(p, "/observations/lidar", H5T_IEEE_F32LE, {56, 53});
  EXPECT_THROW_MSG(data::read_dataset(p), IoError, "dataset /observations/lidar has shape (56, 53), expected (56, 54)");
  const fs::path q = write_small("h5rows");
  replace_dataset(q, "/terminals", H5T_STD_U8LE, {55});
  EXPECT_THROW_MSG(data::read_dataset(q), IoError, "data.E115");
}

TEST(Hdf5Io, InconsistentContents) {
  const fs::path p = write_small("h5incons");
  {
    RawFile f(p);
    hid_t d = H5Dopen2(f.id, "/trajectories/length", H5P_DEFAULT);
    std::vector<std::int64_t> len(7);
    H5Dread(d, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, len.data());
    len[0] += 1;
    len[1] -= 1;
    H5Dwrite(d, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, len.data());
    H5Dclose(d);
  }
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
