// Map loader: input = map YAML \0 image bytes (the YAML's image is read from them) \0 centerline
// CSV. Runs load_occupancy_grid, the centerline reader and the map/centerline consistency check.
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/map_io.hpp"
#include "f1ope/map/track.hpp"
#include "f1ope/map/track_map.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace f1ope;
  const std::string in(reinterpret_cast<const char*>(data), size);
  const auto [yaml, rest] = fuzz::split_at(in, '\0');
  const auto [image, csv] = fuzz::split_at(rest, '\0');
  const auto y = fuzz::write_scratch("map.yaml", yaml);
  fuzz::write_scratch("map.pgm", image);
  const auto c = fuzz::write_scratch("map_centerline.csv", csv);
  fuzz::expect_only_f1ope_errors([&] {
    const map::OccupancyGrid grid = map::load_occupancy_grid(y);
    if (grid.geometry.width * static_cast<long long>(grid.geometry.height) > 4000000) return;  // keep execs fast
    const map::DistanceField dist = map::compute_distance_field(grid);
    const map::Track track = map::Track::from_csv(c, &dist);
    map::check_centerline_on_map(track, grid, y, c);
  });
  return 0;
}
