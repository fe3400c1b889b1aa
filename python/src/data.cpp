// f1ope._core.data: datasets (data/dataset.hpp, data/hdf5_io.hpp). Every per-row column of a
// loaded Dataset is exposed as a read-only numpy view of the library's own storage (no copy);
// the view keeps the dataset alive.
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <filesystem>
#include <memory>
#include <string>

#include "common.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/dataset_map.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "python_types.hpp"

namespace f1ope::python {
namespace {

using data::Dataset;

/// Owner of the views of one dataset: the capsule holds a reference to it.
nb::capsule keep(const std::shared_ptr<const Dataset>& ds) {
  return nb::capsule(new std::shared_ptr<const Dataset>(ds),
                     [](void* p) noexcept { delete static_cast<std::shared_ptr<const Dataset>*>(p); });
}

template <typename Vector>
auto column(const DatasetHandle& h, const Vector& v) {
  return view(v.data(), static_cast<std::size_t>(v.size()), keep(h.ds));
}
template <typename RowMajorMatrix>
auto rows(const DatasetHandle& h, const RowMajorMatrix& m) {
  static_assert(RowMajorMatrix::IsRowMajor, "row-major storage");
  return view(m.data(), static_cast<std::size_t>(m.rows()), static_cast<std::size_t>(m.cols()), keep(h.ds),
              static_cast<std::int64_t>(m.cols()));
}

}  // namespace

nb::dict observation_views(const DatasetHandle& h) {
  const auto& o = h.ds->obs;
  nb::dict d;
  d["scans"] = rows(h, o.scans);
  d["x"] = column(h, o.x);
  d["y"] = column(h, o.y);
  d["theta"] = column(h, o.theta);
  d["vx"] = column(h, o.vx);
  d["vy"] = column(h, o.vy);
  d["omega"] = column(h, o.omega);
  d["prev_steer"] = column(h, o.prev_steer);
  d["prev_speed"] = column(h, o.prev_speed);
  d["timestep"] = column(h, o.timestep);
  return d;
}

void bind_data(nb::module_& m) {
  nb::class_<DatasetHandle>(m, "Dataset", "A loaded f1ope dataset (train.h5 / eval.h5); columns are numpy views")
      .def_static(
          "load",
          [](const std::string& path) {
            auto ds = std::make_shared<Dataset>();
            {
              nb::gil_scoped_release unlocked;
              *ds = data::read_dataset(path);
            }
            return DatasetHandle{ds, path};
          },
          nb::arg("path"), "Reads an f1ope HDF5 dataset (IoError naming the file and field when it is missing, corrupt or foreign).")
      .def(
          "save",
          [](const DatasetHandle& h, const std::string& path, int compression_level) {
            data::WriteOptions o;
            o.compression_level = compression_level;
            nb::gil_scoped_release unlocked;
            data::write_dataset(path, *h.ds, o);
          },
          nb::arg("path"), nb::arg("compression_level") = 4, "Writes the dataset atomically (same bytes as the CLI).")
      .def_ro("path", &DatasetHandle::path)
      .def_prop_ro("num_rows", [](const DatasetHandle& h) { return static_cast<long long>(h.ds->num_rows()); })
      .def_prop_ro("num_trajectories",
                   [](const DatasetHandle& h) { return static_cast<long long>(h.ds->num_trajectories()); })
      .def_prop_ro("observations", &observation_views, "Table 3.1 observation columns (views), one row per step")
      .def_prop_ro("actions", [](const DatasetHandle& h) { return rows(h, h.ds->actions); }, nb::rv_policy::reference,
                   "N x 2 delta actions [d_steer rad, d_speed m/s] (view)")
      .def_prop_ro("actions_absolute", [](const DatasetHandle& h) { return rows(h, h.ds->actions_absolute); }, nb::rv_policy::reference,
                   "N x 2 absolute commands [steer rad, speed m/s] (view)")
      .def_prop_ro("log_probs", [](const DatasetHandle& h) { return rows(h, h.ds->log_probs); }, nb::rv_policy::reference,
                   "N x 2 behaviour log-densities per dim [steer, speed] (view)")
      .def_prop_ro("terminals", [](const DatasetHandle& h) { return column(h, h.ds->terminals); }, nb::rv_policy::reference,
                   "uint8, 1 on the last row of a crash / safety-stopped trajectory (view)")
      .def_prop_ro("timeouts", [](const DatasetHandle& h) { return column(h, h.ds->timeouts); }, nb::rv_policy::reference,
                   "uint8, 1 on the last row of a truncated trajectory (view)")
      .def_prop_ro(
          "rewards",
          [](const DatasetHandle& h) {
            nb::dict d;
            for (data::Reward r : data::kAllRewards) d[data::reward_name(r)] = column(h, h.ds->rewards[r]);
            return d;
          },
          "The four §3.1.2 rewards per row (views)")
      .def_prop_ro("trajectory_id", [](const DatasetHandle& h) { return column(h, h.ds->trajectory_id); }, nb::rv_policy::reference)
      .def_prop_ro("agent_id", [](const DatasetHandle& h) { return column(h, h.ds->agent_id); }, nb::rv_policy::reference)
      .def_prop_ro("start_index", [](const DatasetHandle& h) { return column(h, h.ds->start_index); }, nb::rv_policy::reference)
      .def_prop_ro("t_state", [](const DatasetHandle& h) { return column(h, h.ds->t_state); }, nb::rv_policy::reference)
      .def_prop_ro("t_action", [](const DatasetHandle& h) { return column(h, h.ds->t_action); }, nb::rv_policy::reference)
      .def_prop_ro("true_pose", [](const DatasetHandle& h) { return rows(h, h.ds->true_pose); }, nb::rv_policy::reference,
                   "N x 3 ground-truth (x, y, theta) (view)")
      .def_prop_ro(
          "agents",
          [](const DatasetHandle& h) {
            nb::list out;
            for (const auto& a : h.ds->agents) {
              nb::dict d;
              d["name"] = a.name;
              d["family"] = a.family;
              d["parameters_json"] = a.parameters_json;
              d["role"] = std::string(data::role_name(a.role));
              out.append(d);
            }
            return out;
          },
          "The agents table (one dict per agent, table order)")
      .def_prop_ro(
          "trajectory_table",
          [](const DatasetHandle& h) {
            const auto& tr = h.ds->trajectories;
            const Eigen::Index n = static_cast<Eigen::Index>(tr.size());
            Eigen::Matrix<long long, Eigen::Dynamic, 1> start(n), length(n);
            Eigen::VectorXi agent(n), start_index(n), end(n);
            Eigen::Matrix<bool, Eigen::Dynamic, 1> terminal(n);
            for (Eigen::Index i = 0; i < n; ++i) {
              const auto& t = tr[static_cast<std::size_t>(i)];
              start(i) = static_cast<long long>(t.start);
              length(i) = static_cast<long long>(t.length);
              agent(i) = t.agent_id;
              start_index(i) = t.start_index;
              end(i) = static_cast<int>(t.end);
              terminal(i) = t.terminal;
            }
            nb::dict d;
            d["start"] = to_numpy(std::move(start));
            d["length"] = to_numpy(std::move(length));
            d["terminal"] = to_numpy(std::move(terminal));
            d["end"] = to_numpy(std::move(end));
            d["agent_id"] = to_numpy(std::move(agent));
            d["start_index"] = to_numpy(std::move(start_index));
            return d;
          },
          "Per-trajectory index: start row, length, terminal, end (0 truncated, 1 cone safety, 2 collision, "
          "3 intervention), agent_id, start_index")
      .def_prop_ro(
          "metadata",
          [](const DatasetHandle& h) {
            const auto& md = h.ds->meta;
            nb::dict d;
            d["schema_version"] = md.schema_version;
            d["split"] = md.split;
            d["world_yaml"] = md.world_yaml;
            d["map_path"] = md.map_path;
            d["map_hash"] = md.map_hash;
            d["seed"] = md.seed;
            d["f1ope_version"] = md.f1ope_version;
            d["created_by"] = md.created_by;
            d["composition_json"] = md.composition_json;
            return d;
          },
          "File-level attributes")
      .def(
          "load_map",
          [](const DatasetHandle& h, const std::string& override_path) {
            std::shared_ptr<const map::TrackMap> tm;
            {
              nb::gil_scoped_release unlocked;
              tm = data::load_dataset_map(h.ds->meta, override_path, "Dataset.load_map");
            }
            return MapHandle{tm};
          },
          nb::arg("override_path") = "",
          "The map the dataset was collected on (or override_path), checked against the recorded content hash "
          "(a ConfigError when the map changed since the collection)")
      .def(
          "agent_names",
          [](const DatasetHandle& h, const std::string& role) { return h.ds->agent_names(data::parse_role(role)); },
          nb::arg("role"), "Agents with role 'train' or 'eval', table order")
      .def(
          "agent_trajectories",
          [](const DatasetHandle& h, const std::string& name) {
            const auto v = h.ds->agent_trajectories(name);
            Eigen::Matrix<long long, Eigen::Dynamic, 1> out(static_cast<Eigen::Index>(v.size()));
            for (std::size_t k = 0; k < v.size(); ++k) out(static_cast<Eigen::Index>(k)) = v[k];
            return to_numpy(std::move(out));
          },
          nb::arg("name"), "Trajectory numbers of an agent (ConfigError if unknown)");
}

}  // namespace f1ope::python
