// map_io: map_server YAML + image loading (trinary semantics, flip, modes), saving, bad input.
#include "f1ope/map/map_io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "f1ope/core/error.hpp"
#include "support/test_util.hpp"

namespace fs = std::filesystem;
using f1ope::ConfigError;
using f1ope::IoError;
using namespace f1ope::map;

namespace {

// Binary PGM with rows given top (image row 0) first.
void write_pgm(const fs::path& p, const std::vector<std::vector<int>>& rows) {
  std::ofstream f(p, std::ios::binary);
  f << "P5\n" << rows[0].size() << " " << rows.size() << "\n255\n";
  for (const auto& r : rows)
    for (int v : r) f.put(static_cast<char>(v));
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream f(p);
  f << s;
}

std::string yaml_text(const std::string& image = "m.pgm", const std::string& res = "0.1",
                      const std::string& origin = "[1.0, 2.0, 0.0]", const std::string& negate = "0",
                      const std::string& occ = "0.65", const std::string& fr = "0.196",
                      const std::string& extra = "") {
  std::ostringstream o;
  if (!image.empty()) o << "image: " << image << "\n";
  if (!res.empty()) o << "resolution: " << res << "\n";
  if (!origin.empty()) o << "origin: " << origin << "\n";
  if (!negate.empty()) o << "negate: " << negate << "\n";
  if (!occ.empty()) o << "occupied_thresh: " << occ << "\n";
  if (!fr.empty()) o << "free_thresh: " << fr << "\n";
  o << extra;
  return o.str();
}

// A temp map dir with a valid 3x2 image m.pgm and the YAML text given.
fs::path make_map(const std::string& tag, const std::string& yaml, bool with_image = true) {
  const fs::path d = f1ope::test::temp_dir("map_io_" + tag);
  if (with_image) write_pgm(d / "m.pgm", {{0, 254, 205}, {254, 254, 0}});
  write_text(d / "m.yaml", yaml);
  return d / "m.yaml";
}

}  // namespace

TEST(MapIo, LoadsBoxFixtureWithGeometry) {
  MapMetadata meta;
  const OccupancyGrid g = load_occupancy_grid(f1ope::test::test_data_path("maps/box.yaml"), &meta);
  EXPECT_EQ(g.geometry.width, 40);
  EXPECT_EQ(g.geometry.height, 30);
  EXPECT_DOUBLE_EQ(g.geometry.resolution, 0.1);
  EXPECT_DOUBLE_EQ(g.geometry.origin_x, -1.0);
  EXPECT_DOUBLE_EQ(g.geometry.origin_y, -0.5);
  EXPECT_DOUBLE_EQ(g.geometry.origin_yaw, 0.0);
  EXPECT_EQ(meta.mode, "trinary");
  EXPECT_EQ(meta.image_path.filename(), "box.pgm");
  EXPECT_FALSE(meta.negate);
  int free_cells = 0;
  for (auto c : g.cells) free_cells += c == Occupancy::kFree;
  EXPECT_EQ(free_cells, 38 * 28);
  EXPECT_EQ(g.at(0, 0), Occupancy::kOccupied);
  EXPECT_EQ(g.at(1, 1), Occupancy::kFree);
  // World point (-0.95, -0.45) is in cell (0, 0); (-0.85, -0.35) in (1, 1).
  EXPECT_TRUE(g.blocked_world(-0.95, -0.45));
  EXPECT_FALSE(g.blocked_world(-0.85, -0.35));
  EXPECT_TRUE(g.blocked_world(-1.05, 0.0));  // off the map
}

TEST(MapIo, ImageRowZeroIsTopOfMap) {
  // Corridor fixture: image top rows 0..3 unknown, bottom rows 20..23 occupied.
  const OccupancyGrid g = load_occupancy_grid(f1ope::test::test_data_path("maps/corridor.yaml"));
  ASSERT_EQ(g.geometry.height, 24);
  EXPECT_EQ(g.at(10, 23), Occupancy::kUnknown);  // grid top row = image row 0
  EXPECT_EQ(g.at(10, 20), Occupancy::kUnknown);
  EXPECT_EQ(g.at(10, 19), Occupancy::kFree);
  EXPECT_EQ(g.at(10, 0), Occupancy::kOccupied);
  EXPECT_EQ(g.at(10, 3), Occupancy::kOccupied);
  EXPECT_EQ(g.at(10, 4), Occupancy::kFree);
  EXPECT_EQ(g.at(80, 10), Occupancy::kOccupied);
}

TEST(MapIo, TrinaryThresholdsLikeMapServer) {
  // p = (255 - v) / 255; occupied iff p > 0.65 iff v <= 89; free iff p < 0.196 iff v >= 206.
  const fs::path d = f1ope::test::temp_dir("map_io_trinary");
  const std::vector<int> vals = {0, 89, 90, 205, 206, 254, 255};
  write_pgm(d / "m.pgm", {vals});
  write_text(d / "m.yaml", yaml_text());
  const OccupancyGrid g = load_occupancy_grid(d / "m.yaml");
  const Occupancy want[] = {Occupancy::kOccupied, Occupancy::kOccupied, Occupancy::kUnknown, Occupancy::kUnknown,
                            Occupancy::kFree,     Occupancy::kFree,     Occupancy::kFree};
  for (int c = 0; c < 7; ++c) EXPECT_EQ(g.at(c, 0), want[c]) << "v = " << vals[static_cast<size_t>(c)];

  // negate: p = v / 255; occupied iff v >= 166, free iff v <= 49.
  const std::vector<int> nv = {0, 49, 50, 165, 166, 255};
  write_pgm(d / "n.pgm", {nv});
  write_text(d / "n.yaml", yaml_text("n.pgm", "0.1", "[0, 0, 0]", "1"));
  const OccupancyGrid n = load_occupancy_grid(d / "n.yaml");
  const Occupancy nwant[] = {Occupancy::kFree,    Occupancy::kFree,     Occupancy::kUnknown,
                             Occupancy::kUnknown, Occupancy::kOccupied, Occupancy::kOccupied};
  for (int c = 0; c < 6; ++c) EXPECT_EQ(n.at(c, 0), nwant[c]) << "negated v = " << nv[static_cast<size_t>(c)];
}

TEST(MapIo, ScaleAndRawModes) {
  const fs::path d = f1ope::test::temp_dir("map_io_modes");
  write_pgm(d / "m.pgm", {{0, 100, 50, 254}});
  write_text(d / "raw.yaml", yaml_text("m.pgm", "0.1", "[0, 0, 0]", "0", "0.65", "0.196", "mode: raw\n"));
  const OccupancyGrid r = load_occupancy_grid(d / "raw.yaml");
  EXPECT_EQ(r.at(0, 0), Occupancy::kFree);
  EXPECT_EQ(r.at(1, 0), Occupancy::kOccupied);
  EXPECT_EQ(r.at(2, 0), Occupancy::kUnknown);
  EXPECT_EQ(r.at(3, 0), Occupancy::kUnknown);
  write_text(d / "scale.yaml", yaml_text("m.pgm", "0.1", "[0, 0, 0]", "0", "0.65", "0.196", "mode: scale\n"));
  const OccupancyGrid s = load_occupancy_grid(d / "scale.yaml");
  EXPECT_EQ(s.at(0, 0), Occupancy::kOccupied);  // p = 1
  EXPECT_EQ(s.at(1, 0), Occupancy::kUnknown);   // p = 0.61
  EXPECT_EQ(s.at(2, 0), Occupancy::kOccupied);  // p = 0.80
  EXPECT_EQ(s.at(3, 0), Occupancy::kFree);      // p = 0.004
}

TEST(MapIo, TwoRowFlipAndRelativeImagePath) {
  const fs::path d = f1ope::test::temp_dir("map_io_flip");
  fs::create_directories(d / "img");
  write_pgm(d / "img" / "m.pgm", {{0, 0}, {254, 254}});  // top occupied, bottom free
  write_text(d / "m.yaml", yaml_text("img/m.pgm"));
  const OccupancyGrid g = load_occupancy_grid(d / "m.yaml");
  EXPECT_EQ(g.at(0, 0), Occupancy::kFree);
  EXPECT_EQ(g.at(1, 1), Occupancy::kOccupied);
  EXPECT_EQ(g.source, (d / "m.yaml").string());
}

TEST(MapIo, SaveLoadRoundTripPgmAndPng) {
  OccupancyGrid g;
  g.geometry.width = 7;
  g.geometry.height = 5;
  g.geometry.resolution = 0.025;
  g.geometry.origin_x = -3.25;
  g.geometry.origin_y = 1.0 / 3.0;
  g.geometry.origin_yaw = 0.7;
  g.cells.resize(35);
  for (int i = 0; i < 35; ++i)
    g.cells[static_cast<size_t>(i)] = i % 3 == 0 ? Occupancy::kFree : (i % 3 == 1 ? Occupancy::kOccupied : Occupancy::kUnknown);
  const fs::path d = f1ope::test::temp_dir("map_io_roundtrip");
  for (const char* img : {"out.pgm", "out.png"}) {
    const fs::path y = d / (std::string(img) + ".yaml");
    save_occupancy_grid(y, g, img);
    MapMetadata meta;
    const OccupancyGrid back = load_occupancy_grid(y, &meta);
    EXPECT_EQ(back.geometry.width, 7);
    EXPECT_EQ(back.geometry.height, 5);
    EXPECT_DOUBLE_EQ(back.geometry.resolution, 0.025);
    EXPECT_DOUBLE_EQ(back.geometry.origin_x, -3.25);
    EXPECT_DOUBLE_EQ(back.geometry.origin_y, 1.0 / 3.0);
    EXPECT_DOUBLE_EQ(back.geometry.origin_yaw, 0.7);
    EXPECT_TRUE(back.cells == g.cells) << img;
    EXPECT_EQ(meta.mode, "trinary");
    // No temporaries left behind.
    int n = 0;
    for (const auto& e : fs::directory_iterator(d)) n += e.path().string().find(".tmp.") != std::string::npos;
    EXPECT_EQ(n, 0);
  }
  OccupancyGrid empty;
  EXPECT_THROW_MSG(save_occupancy_grid(d / "e.yaml", empty, "e.pgm"), ConfigError, "map.E210");
  EXPECT_THROW_MSG(save_occupancy_grid(d / "e.yaml", g, "e.bmp"), ConfigError, "map.E210");
}

// ---- Bad input: one test per case, each message names the file and the problem. ----

TEST(MapIoErrors, MissingYaml) {
  const fs::path p = f1ope::test::temp_dir("map_io_missing") / "nope.yaml";
  EXPECT_THROW_MSG(load_occupancy_grid(p), IoError, "map.E101");
  EXPECT_THROW_MSG(load_occupancy_grid(p), IoError, "nope.yaml: file does not exist");
}

TEST(MapIoErrors, YamlIsADirectory) {
  const fs::path d = f1ope::test::temp_dir("map_io_dir");
  EXPECT_THROW_MSG(load_occupancy_grid(d), IoError, "not a regular file");
}

TEST(MapIoErrors, UnparsableYaml) {
  const fs::path y = make_map("unparsable", "image: [unclosed\nresolution: 0.1\n");
  EXPECT_THROW_MSG(load_occupancy_grid(y), IoError, "map.E102");
  const fs::path s = make_map("scalar", "just a string\n");
  EXPECT_THROW_MSG(load_occupancy_grid(s), IoError, "top level is not a key/value mapping");
}

TEST(MapIoErrors, MissingRequiredKeys) {
  const char* keys[] = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"};
  for (int i = 0; i < 6; ++i) {
    std::string args[6] = {"m.pgm", "0.1", "[0, 0, 0]", "0", "0.65", "0.196"};
    args[i] = "";
    const fs::path y = make_map(std::string("nokey_") + keys[i],
                                yaml_text(args[0], args[1], args[2], args[3], args[4], args[5]));
    EXPECT_THROW_MSG(load_occupancy_grid(y), ConfigError, std::string("missing required key '") + keys[i] + "'");
    EXPECT_THROW_MSG(load_occupancy_grid(y), ConfigError, y.string());
  }
}

TEST(MapIoErrors, MissingImage) {
  const fs::path y = make_map("noimage", yaml_text("absent.pgm"), false);
  EXPECT_THROW_MSG(load_occupancy_grid(y), IoError, "map.E103");
  EXPECT_THROW_MSG(load_occupancy_grid(y), IoError, "absent.pgm");
}

TEST(MapIoErrors, UnreadableImage) {
  const fs::path y = make_map("garbage", yaml_text("g.pgm"), false);
  write_text(y.parent_path() / "g.pgm", "this is not an image at all\n");
  EXPECT_THROW_MSG(load_occupancy_grid(y), IoError, "map.E104");
  EXPECT_THROW_MSG(load_occupancy_grid(y), IoError, "g.pgm");
}

TEST(MapIoErrors, EmptyImage) {
  const fs::path y = make_map("empty0", yaml_text("e.pgm"), false);
  write_text(y.parent_path() / "e.pgm", "");
  EXPECT_THROW_MSG(load_occupancy_grid(y), IoError, "map.E105");
  write_text(y.parent_path() / "e.pgm", "P5\n0 0\n255\n");
  EXPECT_THROW_MSG(load_occupancy_grid(y), IoError, "empty image (0 x 0 pixels)");
}

TEST(MapIoErrors, NonPositiveResolution) {
  for (const char* r : {"0", "-0.05", ".nan"}) {
    const fs::path y = make_map(std::string("res") + r, yaml_text("m.pgm", r));
    EXPECT_THROW_MSG(load_occupancy_grid(y), ConfigError, "map.E202");
    EXPECT_THROW_MSG(load_occupancy_grid(y), ConfigError, "resolution");
  }
  const fs::path y = make_map("res_text", yaml_text("m.pgm", "fine"));
  EXPECT_THROW_MSG(load_occupancy_grid(y), ConfigError, "key 'resolution' is not a number");
}

TEST(MapIoErrors, OriginNotThreeNumbers) {
  for (const char* o : {"[0, 0]", "[0, 0, 0, 0]", "5", "[0, a, 0]"}) {
    const fs::path y = make_map("origin", yaml_text("m.pgm", "0.1", o));
    EXPECT_THROW_MSG(load_occupancy_grid(y), ConfigError, "map.E203");
  }
}

TEST(MapIoErrors, ThresholdsOutsideUnitInterval) {
  const fs::path a = make_map("occ_hi", yaml_text("m.pgm", "0.1", "[0,0,0]", "0", "1.5", "0.196"));
  EXPECT_THROW_MSG(load_occupancy_grid(a), ConfigError, "occupied_thresh = 1.5 is outside [0, 1]");
  const fs::path b = make_map("free_lo", yaml_text("m.pgm", "0.1", "[0,0,0]", "0", "0.65", "-0.1"));
  EXPECT_THROW_MSG(load_occupancy_grid(b), ConfigError, "free_thresh = -0.1 is outside [0, 1]");
}

TEST(MapIoErrors, FreeNotBelowOccupied) {
  for (const char* fr : {"0.65", "0.8"}) {
    const fs::path y = make_map("free_ge", yaml_text("m.pgm", "0.1", "[0,0,0]", "0", "0.65", fr));
    EXPECT_THROW_MSG(load_occupancy_grid(y), ConfigError, "map.E205");
  }
}

TEST(MapIoErrors, BadModeAndNegate) {
  const fs::path m = make_map("mode", yaml_text("m.pgm", "0.1", "[0,0,0]", "0", "0.65", "0.196", "mode: fancy\n"));
  EXPECT_THROW_MSG(load_occupancy_grid(m), ConfigError, "mode 'fancy' is not one of");
  const fs::path n = make_map("negate", yaml_text("m.pgm", "0.1", "[0,0,0]", "maybe"));
  EXPECT_THROW_MSG(load_occupancy_grid(n), ConfigError, "key 'negate' must be 0/1");
}

TEST(MapIo, LabMapLoadsAndCenterlineIsFree) {
  F1OPE_REQUIRE_SHARED(yaml, "maps/Infsaal3/Infsaal3_map.yaml");
  const OccupancyGrid g = load_occupancy_grid(yaml);
  EXPECT_EQ(g.geometry.width, 229);
  EXPECT_EQ(g.geometry.height, 173);
  EXPECT_DOUBLE_EQ(g.geometry.resolution, 0.05);
  std::ifstream csv(yaml.parent_path() / "Infsaal3_centerline.csv");
  ASSERT_TRUE(csv.good());
  std::string line;
  int n = 0, blocked = 0;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    double x, y;
    char comma;
    if (!(ls >> x >> comma >> y)) continue;  // header line, if any
    ++n;
    blocked += g.blocked_world(x, y);
  }
  EXPECT_GT(n, 100);
  EXPECT_EQ(blocked, 0) << "centerline points in blocked cells";
}

TEST(MapIoBadInput, DuplicateYamlKeysAreErrors) {
  const fs::path y = make_map("dupkey", yaml_text("m.pgm", "0.1", "[1.0, 2.0, 0.0]", "0", "0.65", "0.196",
                                                  "resolution: 0.05\n"));
  EXPECT_THROW_MSG(load_occupancy_grid(y), ConfigError, "[f1ope.map.E1442] map YAML " + y.string() +
                                                            ": duplicate key 'resolution' (line 7)");
}
