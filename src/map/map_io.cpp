// map_server YAML + image loading/saving (see map_io.hpp for the semantics).
#include "../core/yaml_checks.hpp"
#include "f1ope/map/map_io.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/data_dir.hpp"
#include "f1ope/core/error.hpp"

namespace fs = std::filesystem;

namespace f1ope::map {
namespace {

double read_number(const YAML::Node& root, const char* key, const fs::path& yaml) {
  const YAML::Node n = root[key];
  if (!n) F1OPE_THROW(ConfigError, "map.E201", "map YAML ", yaml.string(), ": missing required key '", key, "'");
  try {
    return n.as<double>();
  } catch (const YAML::Exception&) {
    F1OPE_THROW(ConfigError, "map.E207", "map YAML ", yaml.string(), ": key '", key, "' is not a number");
  }
}

bool read_bool01(const YAML::Node& n, const char* key, const fs::path& yaml) {
  // map_server writes 0/1; accept true/false too.
  try {
    const std::string s = n.as<std::string>();
    if (s == "0" || s == "false" || s == "False") return false;
    if (s == "1" || s == "true" || s == "True") return true;
  } catch (const YAML::Exception&) {
  }
  F1OPE_THROW(ConfigError, "map.E207", "map YAML ", yaml.string(), ": key '", key, "' must be 0/1 or true/false");
}

void check_threshold(double v, const char* key, const fs::path& yaml) {
  if (!(v >= 0.0 && v <= 1.0))
    F1OPE_THROW(ConfigError, "map.E204", "map YAML ", yaml.string(), ": ", key, " = ", v, " is outside [0, 1]");
}

// Reads the width/height of a binary or ASCII PNM header; false if not a PNM.
bool pnm_size(const fs::path& p, long* w, long* h) {
  std::ifstream in(p, std::ios::binary);
  char magic[2] = {0, 0};
  if (!in.read(magic, 2) || magic[0] != 'P' || magic[1] < '1' || magic[1] > '6') return false;
  long vals[2];
  for (long& v : vals) {
    int c;
    while ((c = in.peek()) != EOF) {
      if (std::isspace(c)) {
        in.get();
      } else if (c == '#') {
        std::string line;
        std::getline(in, line);
      } else {
        break;
      }
    }
    if (!(in >> v)) return false;
  }
  *w = vals[0];
  *h = vals[1];
  return true;
}

}  // namespace

MapMetadata load_map_metadata(const fs::path& yaml_arg) {
  const fs::path yaml = resolve_data_path(yaml_arg);  // relative: the working directory, then the data dirs
  std::error_code ec;
  if (!fs::exists(yaml, ec))
    F1OPE_THROW(IoError, "map.E101", "map YAML ", yaml.string(), ": file does not exist");
  if (!fs::is_regular_file(yaml, ec))
    F1OPE_THROW(IoError, "map.E101", "map YAML ", yaml.string(), ": not a regular file");
  std::ifstream probe(yaml);
  if (!probe) F1OPE_THROW(IoError, "map.E101", "map YAML ", yaml.string(), ": cannot open for reading");
  YAML::Node root;
  try {
    root = YAML::Load(probe);
  } catch (const YAML::Exception& e) {
    F1OPE_THROW(IoError, "map.E102", "map YAML ", yaml.string(), ": not valid YAML (", e.what(), ")");
  }
  if (!root.IsMap())
    F1OPE_THROW(IoError, "map.E102", "map YAML ", yaml.string(), ": top level is not a key/value mapping");
  ::f1ope::detail::check_unique_keys(root, "map YAML " + yaml.string(), "map.E1442");

  MapMetadata m;
  m.yaml_path = yaml;
  const YAML::Node img = root["image"];
  if (!img) F1OPE_THROW(ConfigError, "map.E201", "map YAML ", yaml.string(), ": missing required key 'image'");
  std::string image;
  try {
    image = img.as<std::string>();
  } catch (const YAML::Exception&) {
    F1OPE_THROW(ConfigError, "map.E207", "map YAML ", yaml.string(), ": key 'image' is not a string");
  }
  if (image.empty()) F1OPE_THROW(ConfigError, "map.E207", "map YAML ", yaml.string(), ": key 'image' is empty");
  const fs::path ip(image);
  m.image_path = ip.is_absolute() ? ip : yaml.parent_path() / ip;

  m.resolution = read_number(root, "resolution", yaml);
  if (!(m.resolution > 0.0) || !std::isfinite(m.resolution))
    F1OPE_THROW(ConfigError, "map.E202", "map YAML ", yaml.string(), ": resolution = ", m.resolution,
                " must be a positive finite number [m/cell]");

  const YAML::Node origin = root["origin"];
  if (!origin) F1OPE_THROW(ConfigError, "map.E201", "map YAML ", yaml.string(), ": missing required key 'origin'");
  if (!origin.IsSequence() || origin.size() != 3)
    F1OPE_THROW(ConfigError, "map.E203", "map YAML ", yaml.string(), ": origin must be a sequence [x, y, yaw]");
  for (int i = 0; i < 3; ++i) {
    try {
      m.origin[i] = origin[i].as<double>();
    } catch (const YAML::Exception&) {
      F1OPE_THROW(ConfigError, "map.E203", "map YAML ", yaml.string(), ": origin[", i, "] is not a number");
    }
    if (!std::isfinite(m.origin[i]))
      F1OPE_THROW(ConfigError, "map.E203", "map YAML ", yaml.string(), ": origin[", i, "] is not finite");
  }

  const YAML::Node neg = root["negate"];
  if (!neg) F1OPE_THROW(ConfigError, "map.E201", "map YAML ", yaml.string(), ": missing required key 'negate'");
  m.negate = read_bool01(neg, "negate", yaml);

  m.occupied_thresh = read_number(root, "occupied_thresh", yaml);
  m.free_thresh = read_number(root, "free_thresh", yaml);
  check_threshold(m.occupied_thresh, "occupied_thresh", yaml);
  check_threshold(m.free_thresh, "free_thresh", yaml);
  if (m.free_thresh >= m.occupied_thresh)
    F1OPE_THROW(ConfigError, "map.E205", "map YAML ", yaml.string(), ": free_thresh = ", m.free_thresh,
                " must be smaller than occupied_thresh = ", m.occupied_thresh);

  if (const YAML::Node mode = root["mode"]) {
    try {
      m.mode = mode.as<std::string>();
    } catch (const YAML::Exception&) {
      m.mode.clear();
    }
    if (m.mode != "trinary" && m.mode != "scale" && m.mode != "raw")
      F1OPE_THROW(ConfigError, "map.E206", "map YAML ", yaml.string(), ": mode '", m.mode,
                  "' is not one of trinary, scale, raw");
  }
  return m;
}

OccupancyGrid load_occupancy_grid(const fs::path& yaml, MapMetadata* meta) {
  MapMetadata m = load_map_metadata(yaml);
  const fs::path& ip = m.image_path;
  std::error_code ec;
  if (!fs::exists(ip, ec))
    F1OPE_THROW(IoError, "map.E103", "map image ", ip.string(), " (from ", yaml.string(), "): file does not exist");
  if (!fs::is_regular_file(ip, ec))
    F1OPE_THROW(IoError, "map.E103", "map image ", ip.string(), " (from ", yaml.string(), "): not a regular file");
  if (fs::file_size(ip, ec) == 0)
    F1OPE_THROW(IoError, "map.E105", "map image ", ip.string(), " (from ", yaml.string(), "): empty image (0 bytes)");
  long pw = -1, ph = -1;
  if (pnm_size(ip, &pw, &ph) && (pw <= 0 || ph <= 0))
    F1OPE_THROW(IoError, "map.E105", "map image ", ip.string(), " (from ", yaml.string(), "): empty image (",
                pw, " x ", ph, " pixels)");
  cv::Mat raw;
  try {
    raw = cv::imread(ip.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {  // e.g. OpenCV's pixel cap (CV_IO_MAX_IMAGE_PIXELS)
    F1OPE_THROW(IoError, "map.E1446", "map image ", ip.string(), " (from ", yaml.string(), "): cannot decode (",
                e.what(), ")");
  }
  if (raw.empty())
    F1OPE_THROW(IoError, "map.E104", "map image ", ip.string(), " (from ", yaml.string(),
                "): cannot decode (not a readable PGM/PNG image)");
  // map_server averages the colour channels (alpha ignored); 16-bit images are scaled to 8 bit.
  cv::Mat gray;
  if (raw.channels() == 1) {
    gray = raw;
  } else if (raw.channels() != 3 && raw.channels() != 4) {
    F1OPE_THROW(IoError, "map.E104", "map image ", ip.string(), ": unsupported channel count ", raw.channels());
  }
  if (raw.channels() != 1) {
    // Plain channel mean, as map_server does (cvtColor uses luma weights).
    std::vector<cv::Mat> ch;
    cv::split(raw, ch);
    cv::Mat acc = cv::Mat::zeros(raw.size(), CV_64F);
    for (int c = 0; c < 3; ++c) {
      cv::Mat f;
      ch[static_cast<size_t>(c)].convertTo(f, CV_64F);
      acc += f;
    }
    acc /= 3.0;
    acc.convertTo(gray, raw.depth());
  }
  if (gray.depth() == CV_16U) gray.convertTo(gray, CV_8U, 1.0 / 257.0);
  if (gray.depth() != CV_8U)
    F1OPE_THROW(IoError, "map.E104", "map image ", ip.string(), ": unsupported pixel depth (need 8 or 16 bit)");
  if (gray.rows <= 0 || gray.cols <= 0)
    F1OPE_THROW(IoError, "map.E105", "map image ", ip.string(), " (from ", yaml.string(), "): empty image");

  OccupancyGrid g;
  g.geometry.width = gray.cols;
  g.geometry.height = gray.rows;
  g.geometry.resolution = m.resolution;
  g.geometry.origin_x = m.origin[0];
  g.geometry.origin_y = m.origin[1];
  g.geometry.origin_yaw = m.origin[2];
  g.source = yaml.string();
  g.cells.resize(static_cast<size_t>(gray.cols) * static_cast<size_t>(gray.rows));
  const bool raw_mode = m.mode == "raw";
  for (int r = 0; r < gray.rows; ++r) {
    const std::uint8_t* px = gray.ptr<std::uint8_t>(r);
    const int row = gray.rows - 1 - r;  // image row 0 = top -> grid row H-1
    for (int c = 0; c < gray.cols; ++c) {
      const int v = px[c];
      Occupancy o;
      if (raw_mode) {
        o = v == 0 ? Occupancy::kFree : (v == 100 ? Occupancy::kOccupied : Occupancy::kUnknown);
      } else {
        const double p = m.negate ? v / 255.0 : (255.0 - v) / 255.0;
        o = p > m.occupied_thresh ? Occupancy::kOccupied
                                  : (p < m.free_thresh ? Occupancy::kFree : Occupancy::kUnknown);
      }
      g.cells[static_cast<size_t>(g.geometry.index(c, row))] = o;
    }
  }
  if (meta) *meta = std::move(m);
  return g;
}

void save_occupancy_grid(const fs::path& yaml, const OccupancyGrid& grid, const std::string& image_name) {
  const GridGeometry& geo = grid.geometry;
  if (geo.width <= 0 || geo.height <= 0 ||
      grid.cells.size() != static_cast<size_t>(geo.width) * static_cast<size_t>(geo.height))
    F1OPE_THROW(ConfigError, "map.E210", "save_occupancy_grid ", yaml.string(), ": grid is empty or has ",
                grid.cells.size(), " cells for ", geo.width, " x ", geo.height);
  if (!(geo.resolution > 0.0))
    F1OPE_THROW(ConfigError, "map.E202", "save_occupancy_grid ", yaml.string(), ": resolution must be positive");
  if (image_name.empty())
    F1OPE_THROW(ConfigError, "map.E210", "save_occupancy_grid ", yaml.string(), ": empty image name");
  fs::path ext = fs::path(image_name).extension();
  std::string e = ext.string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  if (e != ".pgm" && e != ".png")
    F1OPE_THROW(ConfigError, "map.E210", "save_occupancy_grid ", yaml.string(), ": image name '", image_name,
                "' must end in .pgm or .png");

  cv::Mat img(geo.height, geo.width, CV_8U);
  for (int r = 0; r < geo.height; ++r) {
    std::uint8_t* px = img.ptr<std::uint8_t>(r);
    const int row = geo.height - 1 - r;
    for (int c = 0; c < geo.width; ++c) {
      const Occupancy o = grid.at(c, row);
      px[c] = o == Occupancy::kFree ? 254 : (o == Occupancy::kOccupied ? 0 : 205);
    }
  }
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(e, img, bytes))
    F1OPE_THROW(IoError, "map.E110", "save_occupancy_grid: cannot encode image ", image_name);
  const fs::path image_path = yaml.parent_path() / image_name;
  write_file_atomically(image_path, std::string(bytes.begin(), bytes.end()));

  std::ostringstream y;
  y << std::setprecision(17);
  y << "image: " << image_name << "\n"
    << "mode: trinary\n"
    << "resolution: " << geo.resolution << "\n"
    << "origin: [" << geo.origin_x << ", " << geo.origin_y << ", " << geo.origin_yaw << "]\n"
    << "negate: 0\n"
    << "occupied_thresh: 0.65\n"
    << "free_thresh: 0.196\n";
  write_file_atomically(yaml, y.str());
}

}  // namespace f1ope::map
