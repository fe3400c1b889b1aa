#include "f1ope/map/track_map.hpp"

#include <sstream>

#include "f1ope/core/data_dir.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/hash.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/map_io.hpp"

namespace f1ope::map {

namespace fs = std::filesystem;

const Raceline& TrackMap::raceline(const std::string& name) const {
  for (const auto& r : racelines)
    if (r.name == name) return r;
  std::ostringstream os;
  for (size_t i = 0; i < racelines.size(); ++i) os << (i ? ", " : "") << racelines[i].name;
  F1OPE_THROW(ConfigError, "map.E701", "raceline '", name, "' not found for map ", yaml.string(), "; available: ",
              os.str());
}

std::vector<std::string> TrackMap::raceline_names() const {
  std::vector<std::string> n;
  for (const auto& r : racelines) n.push_back(r.name);
  return n;
}

void check_centerline_on_map(const Track& track, const OccupancyGrid& grid, const fs::path& yaml,
                             const fs::path& csv) {
  // A centerline point off the map or in a blocked cell means the map and its centerline
  // contradict each other (another map's line, a shifted origin, a wrong resolution).
  int bad = 0, first = -1;
  for (int i = 0; i < track.size(); ++i)
    if (grid.blocked_world(track.x()(i), track.y()(i))) {
      if (first < 0) first = i;
      ++bad;
    }
  if (bad > 0)
    F1OPE_THROW(ConfigError, "map.E1448", "map ", yaml.string(), " contradicts its centerline ", csv.string(), ": ",
                bad, " of ", track.size(), " centerline points lie off the map or in occupied/unknown cells (first: ",
                "point ", first, " at ", track.x()(first), ", ", track.y()(first), ")");
}

fs::path find_centerline_csv(const fs::path& yaml_arg) {
  const fs::path yaml = resolve_data_path(yaml_arg);  // relative: the working directory, then the data dirs
  const fs::path dir = yaml.parent_path();
  const std::string stem = yaml.stem().string();
  const fs::path a = dir / (stem + "_centerline.csv");
  if (fs::exists(a)) return a;
  const std::string suffix = "_map";
  if (stem.size() > suffix.size() && stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0) {
    const fs::path b = dir / (stem.substr(0, stem.size() - suffix.size()) + "_centerline.csv");
    if (fs::exists(b)) return b;
  }
  return {};
}

TrackMap load_track_map(const fs::path& yaml_arg, const RacelineOptions& options) {
  TrackMap m;
  const fs::path yaml = resolve_data_path(yaml_arg);  // relative: the working directory, then the data dirs
  m.yaml = yaml;
  auto grid = std::make_shared<OccupancyGrid>(load_occupancy_grid(m.yaml));
  auto dist = std::make_shared<DistanceField>(compute_distance_field(*grid));
  m.grid = grid;
  m.dist = dist;
  m.centerline_csv = find_centerline_csv(yaml);
  if (m.centerline_csv.empty())
    F1OPE_THROW(IoError, "map.E702", "no centerline CSV next to map ", yaml.string(), " (looked for ",
                (yaml.parent_path() / (yaml.stem().string() + "_centerline.csv")).string(),
                " and the same name with \"_map\" stripped)");
  m.track = Track::from_csv(m.centerline_csv, dist.get());
  check_centerline_on_map(m.track, *grid, yaml, m.centerline_csv);
  // Raceline CSVs next to the YAML win; any missing one is generated in memory.
  const fs::path dir = yaml.parent_path();
  std::vector<std::string> names{"centerline"};
  for (const auto& n : map::raceline_names()) names.push_back(n);
  bool missing = false;
  for (const auto& n : names) missing = missing || !fs::exists(dir / (n + ".csv"));
  std::vector<Raceline> generated;
  if (missing) {
    generated.push_back(centerline_raceline(m.track, options));
    for (auto& r : generate_racelines(m.track, *dist, options)) generated.push_back(std::move(r));
  }
  for (size_t k = 0; k < names.size(); ++k) {
    const fs::path csv = dir / (names[k] + ".csv");
    if (fs::exists(csv)) {
      m.racelines.push_back(load_raceline_csv(csv, names[k]));
    } else {
      m.racelines.push_back(std::move(generated[k]));
      m.racelines_generated = true;
    }
  }
  return m;
}

std::string track_map_hash(const TrackMap& tm) {
  auto part = [](std::uint64_t h, const std::string& name) { return fnv1a64(std::to_string(name.size()) + ":" + name, h); };
  std::uint64_t h = fnv1a64_file(tm.yaml, part(kFnvOffset, "yaml"));
  h = fnv1a64_file(load_map_metadata(tm.yaml).image_path, part(h, "image"));
  h = fnv1a64_file(tm.centerline_csv, part(h, "centerline_csv"));
  const fs::path dir = tm.yaml.parent_path();
  for (const Raceline& r : tm.racelines) {
    const fs::path csv = dir / (r.name + ".csv");
    h = fs::exists(csv) ? fnv1a64_file(csv, part(h, r.name)) : part(h, "generated:" + r.name);
  }
  return hex64(h);
}

}  // namespace f1ope::map
