// `f1ope_cli map info | render | generate`: inspect, draw and procedurally create tracks.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "cli_common.hpp"
#include "command_registry.hpp"
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/map_io.hpp"
#include "f1ope/map/racelines.hpp"
#include "f1ope/map/render.hpp"
#include "f1ope/map/track_generator.hpp"
#include "f1ope/map/track_map.hpp"

namespace fs = std::filesystem;

namespace {

std::string fmt(double v, int prec = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

double min_of(const Eigen::VectorXd& v) { return *std::min_element(v.data(), v.data() + v.size()); }
double max_of(const Eigen::VectorXd& v) { return *std::max_element(v.data(), v.data() + v.size()); }
// Loops instead of Eigen reductions: GCC 12 warns (-Wmaybe-uninitialized) inside Eigen's AVX-512 redux.
double mean_of(const Eigen::VectorXd& v) {
  double s = 0;
  for (Eigen::Index i = 0; i < v.size(); ++i) s += v[i];
  return s / static_cast<double>(v.size());
}

void print_info(const f1ope::map::TrackMap& m, std::ostream& os) {
  const auto& g = m.grid->geometry;
  const auto& t = m.track;
  os << "map:          " << m.yaml.string() << "\n";
  os << "size:         " << g.width << " x " << g.height << " cells, " << fmt(g.width_m(), 2) << " x "
     << fmt(g.height_m(), 2) << " m\n";
  os << "resolution:   " << fmt(g.resolution, 4) << " m/cell\n";
  os << "origin:       " << fmt(g.origin_x) << ", " << fmt(g.origin_y) << ", " << fmt(g.origin_yaw) << "\n";
  os << "centerline:   " << m.centerline_csv.string() << " (" << t.size() << " points, "
     << (t.clockwise() ? "clockwise" : "counter-clockwise") << " in the world frame, y up)\n";
  os << "track length: " << fmt(t.length()) << " m\n";
  Eigen::VectorXd w(t.size());
  for (int i = 0; i < t.size(); ++i) w[i] = t.width_left()[i] + t.width_right()[i];
  os << "width:        min " << fmt(min_of(w)) << " / mean " << fmt(mean_of(w)) << " / max " << fmt(max_of(w))
     << " m (left+right)\n";
  os << "racelines:    " << m.racelines.size() << (m.racelines_generated ? " (generated in memory)" : " (from CSV)")
     << "\n";
  for (const auto& r : m.racelines) {
    os << "  " << r.name << ": " << r.size() << " points, length " << fmt(f1ope::map::closed_length(r)) << " m, v "
       << fmt(min_of(r.v), 2) << ".." << fmt(max_of(r.v), 2) << " m/s\n";
  }
}

void write_centerline_csv(const fs::path& csv, const f1ope::map::Track& t) {
  std::ostringstream os;
  os.precision(10);
  os << "# f1ope centerline (closed loop, points in the driving direction)\n";
  os << "x_m,y_m,w_tr_right_m,w_tr_left_m\n";
  for (int i = 0; i < t.size(); ++i)
    os << t.x()[i] << ',' << t.y()[i] << ',' << t.width_right()[i] << ',' << t.width_left()[i] << '\n';
  f1ope::write_file_atomically(csv, os.str());
}

}  // namespace

F1OPE_REGISTER_COMMANDS(10, [](CLI::App& root) {
  CLI::App* group = f1ope::cli::map_group(root);

  // --- map info ---
  {
    auto* c = group->add_subcommand("info", "Print map size, resolution, track length, widths and racelines");
    auto map = std::make_shared<std::string>();
    c->add_option("--map", *map, "map YAML (ROS map_server format)")->required();
    c->callback([map] { print_info(f1ope::map::load_track_map(*map), std::cout); });
  }

  // --- map render ---
  {
    auto* c = group->add_subcommand("render", "Draw the map, centerline, racelines and start points to a PNG");
    auto map = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto opt = std::make_shared<f1ope::map::RenderOptions>();
    auto no_racelines = std::make_shared<bool>(false);
    auto no_starts = std::make_shared<bool>(false);
    auto no_legend = std::make_shared<bool>(false);
    c->add_option("--map", *map, "map YAML (ROS map_server format)")->required();
    c->add_option("--out", *out, "output PNG")->required();
    c->add_option("--scale", opt->scale, "output pixels per map cell")->capture_default_str()->check(CLI::Range(1, 64));
    c->add_option("--start-points", opt->num_start_points, "number of start points drawn")
        ->capture_default_str()
        ->check(CLI::Range(1, 1000));
    c->add_option("--title", opt->title, "title text drawn top-left");
    c->add_flag("--no-racelines", *no_racelines, "do not draw the racelines");
    c->add_flag("--no-start-points", *no_starts, "do not draw the start points");
    c->add_flag("--no-legend", *no_legend, "do not draw the legend");
    c->callback([=] {
      const auto m = f1ope::map::load_track_map(*map);
      auto o = *opt;
      o.draw_racelines = !*no_racelines;
      o.draw_start_points = !*no_starts;
      o.draw_legend = !*no_legend;
      f1ope::map::render_track_png(*out, m, o);
      std::cout << "wrote " << *out << "\n";
    });
  }

  // --- map generate ---
  {
    auto* c = group->add_subcommand("generate",
                                    "Generate a lab-sized circuit: PGM+YAML, <stem>_centerline.csv, "
                                    "centerline.csv and raceline1..8.csv next to the YAML");
    auto seed = std::make_shared<std::uint64_t>(1);
    auto out = std::make_shared<std::string>();
    auto render = std::make_shared<std::string>();
    auto go = std::make_shared<f1ope::map::TrackGeneratorOptions>();
    c->add_option("--seed", *seed, "random seed (the track is a deterministic function of it)")->capture_default_str();
    c->add_option("--out", *out, "output map YAML, e.g. maps/lab_circuit/lab_circuit.yaml")->required();
    c->add_option("--width", go->width_m, "map width [m]")->capture_default_str();
    c->add_option("--height", go->height_m, "map height [m]")->capture_default_str();
    c->add_option("--resolution", go->resolution, "cell size [m]")->capture_default_str();
    c->add_option("--render", *render, "also render the result to this PNG");
    c->callback([=] {
      const fs::path yaml(*out);
      if (yaml.extension() != ".yaml" && yaml.extension() != ".yml")
        F1OPE_THROW(ConfigError, "cli.E101", "--out must be a .yaml path, got ", *out);
      const auto g = f1ope::map::generate_track(*seed, *go);
      const std::string stem = yaml.stem().string();
      f1ope::map::save_occupancy_grid(yaml, g.grid, stem + ".pgm");
      write_centerline_csv(yaml.parent_path() / (stem + "_centerline.csv"), g.track);
      // Racelines from the saved map exactly as load_track_map would see it.
      const auto grid = f1ope::map::load_occupancy_grid(yaml);
      const auto dist = f1ope::map::compute_distance_field(grid);
      const f1ope::map::RacelineOptions ro;
      f1ope::map::save_raceline_csv(yaml.parent_path() / "centerline.csv", f1ope::map::centerline_raceline(g.track, ro));
      for (const auto& r : f1ope::map::generate_racelines(g.track, dist, ro))
        f1ope::map::save_raceline_csv(yaml.parent_path() / (r.name + ".csv"), r);
      std::cout << "seed " << *seed << " (" << g.attempts << " candidate(s)): wrote " << yaml.string() << "\n";
      const auto m = f1ope::map::load_track_map(yaml);
      print_info(m, std::cout);
      if (!render->empty()) {
        f1ope::map::RenderOptions ropt;
        ropt.title = "seed " + std::to_string(*seed);
        f1ope::map::render_track_png(*render, m, ropt);
        std::cout << "wrote " << *render << "\n";
      }
    });
  }
});
