// f1ope._core.map: tracks (map/track_map.hpp), the lidar (map/lidar.hpp) and rendering
// (map/render.hpp) with numpy in and out.
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <memory>
#include <string>
#include <vector>

#include "common.hpp"
#include "f1ope/core/frames.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/raycast.hpp"
#include "f1ope/map/render.hpp"
#include "f1ope/map/track_map.hpp"
#include "python_types.hpp"

namespace f1ope::python {
namespace {

using map::TrackMap;

constexpr int kNumStarts = 10;  // §3.3: ten start points along the centerline

nb::dict raceline_dict(const map::Raceline& r) {
  nb::dict d;
  d["name"] = r.name;
  d["x"] = to_numpy(Eigen::VectorXd(r.x));
  d["y"] = to_numpy(Eigen::VectorXd(r.y));
  d["v"] = to_numpy(Eigen::VectorXd(r.v));
  return d;
}

PosesX poses_from(const Array2<double>& poses) {
  if (poses.shape(1) != 3)
    F1OPE_THROW(ShapeError, "python.E1107", "poses: expected N x 3 (x, y, theta), got ", poses.shape(0), "x",
                poses.shape(1));
  return to_eigen<PosesX>(poses);
}

}  // namespace

void bind_map(nb::module_& m) {
  nb::class_<MapHandle>(m, "Map", "A track: occupancy grid, distance field, centerline and racelines")
      .def_static(
          "load",
          [](const std::string& yaml) {
            auto tm = std::make_shared<TrackMap>();
            {
              nb::gil_scoped_release unlocked;
              *tm = map::load_track_map(yaml);
            }
            return MapHandle{tm};
          },
          nb::arg("yaml"), "Loads a map_server YAML with its centerline and racelines (map.E1xx on bad files).")
      .def_prop_ro("yaml", [](const MapHandle& h) { return h.map->yaml.string(); })
      .def_prop_ro("hash", [](const MapHandle& h) { return map::track_map_hash(*h.map); },
                   "Content hash a dataset records (a changed map is refused)")
      .def_prop_ro("raceline_names", [](const MapHandle& h) { return h.map->raceline_names(); })
      .def("raceline", [](const MapHandle& h, const std::string& name) { return raceline_dict(h.map->raceline(name)); },
           nb::arg("name"), "Raceline points x, y [m] and speed profile v [m/s]")
      .def_prop_ro(
          "centerline",
          [](const MapHandle& h) {
            const map::Track& t = h.map->track;
            nb::dict d;
            d["x"] = to_numpy(Eigen::VectorXd(t.x()));
            d["y"] = to_numpy(Eigen::VectorXd(t.y()));
            d["s"] = to_numpy(Eigen::VectorXd(t.s()));
            d["width_left"] = to_numpy(Eigen::VectorXd(t.width_left()));
            d["length"] = t.length();
            return d;
          },
          "Centerline points, arc length and widths [m]")
      .def(
          "start_points",
          [](const MapHandle& h, int n) {
            const auto pts = h.map->track.start_points(n);
            PosesX out(static_cast<Eigen::Index>(pts.size()), 3);
            for (std::size_t k = 0; k < pts.size(); ++k)
              out.row(static_cast<Eigen::Index>(k)) << pts[k].x, pts[k].y, pts[k].theta;
            return to_numpy(std::move(out));
          },
          nb::arg("n") = kNumStarts, "n start poses (x, y, theta) evenly spaced along the centerline (§3.3)")
      .def(
          "progress",
          [](const MapHandle& h, const Array2<double>& xy) {
            if (xy.shape(1) != 2)
              F1OPE_THROW(ShapeError, "python.E1107", "xy: expected N x 2, got ", xy.shape(0), "x", xy.shape(1));
            const auto pts = to_eigen<Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>(xy);
            return to_numpy(h.map->track.progress(pts));
          },
          nb::arg("xy"), "Track progress in [0, 1) of N points (x, y)")
      .def_prop_ro(
          "occupancy",
          [](const MapHandle& h) {
            const auto& g = *h.map->grid;
            Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> img(g.geometry.height,
                                                                                            g.geometry.width);
            for (int r = 0; r < g.geometry.height; ++r)
              for (int c = 0; c < g.geometry.width; ++c) img(r, c) = static_cast<std::uint8_t>(g.at(c, r));
            return to_numpy(std::move(img));
          },
          nb::rv_policy::reference, "Occupancy per cell (0 free, 100 occupied, 255 unknown), rows from the bottom (row 0 = origin)")
      .def_prop_ro(
          "geometry",
          [](const MapHandle& h) {
            const auto& g = h.map->grid->geometry;
            nb::dict d;
            d["width"] = g.width;
            d["height"] = g.height;
            d["resolution"] = g.resolution;
            d["origin"] = nb::make_tuple(g.origin_x, g.origin_y, g.origin_yaw);
            return d;
          })
      .def(
          "scan",
          [](const MapHandle& h, const Array2<double>& poses, int beams, double angle_min_deg,
             double angle_increment_deg, double max_range, double noise_std, std::uint64_t seed, bool preprocess,
             const std::string& caster) {
            constexpr double kDeg = 3.14159265358979323846 / 180.0;
            map::LidarConfig cfg;
            cfg.num_beams = beams;
            cfg.angle_min_rad = angle_min_deg * kDeg;
            cfg.angle_increment_rad = angle_increment_deg * kDeg;
            cfg.max_range_m = max_range;
            cfg.range_noise_std_m = noise_std;
            std::string err;
            if (!cfg.validate(&err)) F1OPE_THROW(ConfigError, "python.E1108", "Map.scan: ", err);
            const PosesX p = poses_from(poses);
            const map::Lidar lidar(cfg, h.map->grid, h.map->dist, map::parse_caster_kind(caster));
            RangesXf out(p.rows(), beams);
            {
              nb::gil_scoped_release unlocked;
              if (noise_std > 0.0)
                lidar.scan_noisy(p, seed, out);
              else
                lidar.scan(p, out);
            }
            if (!preprocess) return to_numpy(std::move(out));
            return to_numpy(RangesXf(map::preprocess_scans(out)));
          },
          nb::arg("poses"), nb::arg("beams") = 1080, nb::arg("angle_min_deg") = -135.0,
          nb::arg("angle_increment_deg") = 0.25, nb::arg("max_range") = 30.0,
          nb::arg("noise_std") = 0.0, nb::arg("seed") = 0, nb::arg("preprocess") = false,
          nb::arg("caster") = "raymarch",
          "Lidar ranges [m] (N x beams, float32) from N poses (x, y, theta), beam i at car-frame angle "
          "angle_min + i * increment (default: the car's 1080-beam Hokuyo fan, §3.1.1); preprocess=True gives the "
          "54 normalised rays of Table 3.1 (needs >= 1061 beams)")
      .def(
          "render",
          [](const MapHandle& h, int scale, bool centerline, bool racelines, bool start_points, bool legend,
             const std::string& title) {
            map::RenderOptions o;
            o.scale = scale;
            o.draw_centerline = centerline;
            o.draw_racelines = racelines;
            o.draw_start_points = start_points;
            o.draw_legend = legend;
            o.title = title;
            map::Image img;
            {
              nb::gil_scoped_release unlocked;
              img = map::render_track(*h.map, o);
            }
            auto* rgb = new std::vector<std::uint8_t>(img.bgr.size());
            for (std::size_t i = 0; i + 2 < img.bgr.size(); i += 3) {  // BGR -> RGB
              (*rgb)[i] = img.bgr[i + 2];
              (*rgb)[i + 1] = img.bgr[i + 1];
              (*rgb)[i + 2] = img.bgr[i];
            }
            nb::capsule owner(rgb, [](void* p) noexcept { delete static_cast<std::vector<std::uint8_t>*>(p); });
            const std::size_t shape[3] = {static_cast<std::size_t>(img.height), static_cast<std::size_t>(img.width), 3};
            return nb::ndarray<nb::numpy, std::uint8_t>(rgb->data(), 3, shape, owner);
          },
          nb::arg("scale") = 4, nb::arg("centerline") = true, nb::arg("racelines") = true,
          nb::arg("start_points") = true, nb::arg("legend") = true, nb::arg("title") = "",
          "The map render of `f1ope_cli map render` as an H x W x 3 uint8 RGB image (plt.imshow-ready)");
}

}  // namespace f1ope::python
