#include "f1ope/map/render.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"

namespace f1ope::map {

Bgr raceline_color(int k) {
  // centerline grey, then the tab10 palette (B, G, R).
  static const Bgr kColors[] = {{110, 110, 110}, {180, 119, 31}, {14, 127, 255}, {44, 160, 44},  {40, 39, 214},
                                {189, 103, 148}, {75, 86, 140},  {194, 119, 227}, {34, 189, 188}, {207, 190, 23}};
  const int n = static_cast<int>(sizeof(kColors) / sizeof(kColors[0]));
  return kColors[((k % n) + n) % n];
}

void world_to_pixel(const GridGeometry& g, int scale, double x, double y, double* px, double* py) {
  double cx, cy;
  g.world_to_map_cells(x, y, &cx, &cy);
  *px = cx * scale;
  *py = (g.height - cy) * scale;  // image row 0 is the top of the map
}

namespace {

cv::Scalar to_cv(Bgr c) { return cv::Scalar(c.b, c.g, c.r); }

constexpr int kShift = 4;  // sub-pixel bits for anti-aliased drawing

cv::Point to_px(const GridGeometry& g, int scale, double x, double y) {
  double px, py;
  world_to_pixel(g, scale, x, y, &px, &py);
  return cv::Point(static_cast<int>(std::lround(px * (1 << kShift))), static_cast<int>(std::lround(py * (1 << kShift))));
}

void draw_polyline(cv::Mat& img, const GridGeometry& g, int scale, const Eigen::VectorXd& x, const Eigen::VectorXd& y,
                   Bgr color, int thickness, bool closed) {
  if (x.size() < 2 || y.size() != x.size()) return;
  std::vector<cv::Point> pts;
  pts.reserve(static_cast<size_t>(x.size()));
  for (Eigen::Index i = 0; i < x.size(); ++i) pts.push_back(to_px(g, scale, x[i], y[i]));
  const cv::Point* p = pts.data();
  const int n = static_cast<int>(pts.size());
  cv::polylines(img, &p, &n, 1, closed, to_cv(color), std::max(1, thickness), cv::LINE_AA, kShift);
}

void draw_marker(cv::Mat& img, const GridGeometry& g, int scale, const Marker& m) {
  const cv::Point c = to_px(g, scale, m.x, m.y);
  const int r = std::max(1, m.radius * scale / 2);
  cv::circle(img, c, r << kShift, to_cv(m.color), cv::FILLED, cv::LINE_AA, kShift);
  if (std::isfinite(m.heading)) {
    const double len = 0.5;  // [m]
    const cv::Point e = to_px(g, scale, m.x + len * std::cos(m.heading), m.y + len * std::sin(m.heading));
    cv::arrowedLine(img, c, e, to_cv(m.color), std::max(1, scale / 2), cv::LINE_AA, kShift, 0.3);
  }
  if (!m.label.empty()) {
    const double fs = 0.35 * std::max(1, scale) / 2.0 + 0.2;
    const cv::Point tp(c.x / (1 << kShift) + r + 2, c.y / (1 << kShift) - r - 2);
    cv::putText(img, m.label, tp, cv::FONT_HERSHEY_SIMPLEX, fs, cv::Scalar(255, 255, 255), 3, cv::LINE_AA);
    cv::putText(img, m.label, tp, cv::FONT_HERSHEY_SIMPLEX, fs, to_cv(m.color), 1, cv::LINE_AA);
  }
}

cv::Mat render_mat(const TrackMap& map, const RenderOptions& o, const std::vector<Polyline>& extra,
                   const std::vector<Marker>& markers) {
  if (o.scale < 1 || o.scale > 64) F1OPE_THROW(ConfigError, "map.E901", "render scale must be in [1, 64], got ", o.scale);
  if (!map.grid) F1OPE_THROW(ConfigError, "map.E902", "render: the track map has no occupancy grid");
  const GridGeometry& g = map.grid->geometry;
  cv::Mat base(g.height, g.width, CV_8UC3);
  for (int row = 0; row < g.height; ++row) {
    auto* out = base.ptr<cv::Vec3b>(g.height - 1 - row);
    for (int col = 0; col < g.width; ++col) {
      const Occupancy v = map.grid->at(col, row);
      out[col] = v == Occupancy::kFree ? cv::Vec3b(255, 255, 255)
                 : v == Occupancy::kOccupied ? cv::Vec3b(40, 40, 40)
                                              : cv::Vec3b(170, 170, 170);
    }
  }
  cv::Mat img;
  cv::resize(base, img, cv::Size(g.width * o.scale, g.height * o.scale), 0, 0, cv::INTER_NEAREST);
  const int lw = std::max(1, o.scale / 2);
  std::vector<std::pair<std::string, Bgr>> legend;
  if (o.draw_racelines) {
    for (size_t k = 0; k < map.racelines.size(); ++k) {
      const auto& r = map.racelines[k];
      if (r.name == "centerline") continue;
      const int idx = r.name.rfind("raceline", 0) == 0 ? std::atoi(r.name.c_str() + 8) : static_cast<int>(k);
      draw_polyline(img, g, o.scale, r.x, r.y, raceline_color(idx), lw, true);
      legend.emplace_back(r.name, raceline_color(idx));
    }
  }
  if (o.draw_centerline && map.track.size() > 0) {
    draw_polyline(img, g, o.scale, map.track.x(), map.track.y(), raceline_color(0), lw, true);
    legend.insert(legend.begin(), {"centerline", raceline_color(0)});
  }
  for (const auto& p : extra) {
    draw_polyline(img, g, o.scale, p.x, p.y, p.color, p.thickness, p.closed);
    if (!p.label.empty()) legend.emplace_back(p.label, p.color);
  }
  if (o.draw_start_points && map.track.size() > 0) {
    const auto sp = map.track.start_points(o.num_start_points);
    for (size_t k = 0; k < sp.size(); ++k) {
      Marker m;
      m.x = sp[k].x;
      m.y = sp[k].y;
      m.heading = sp[k].theta;
      m.color = Bgr{0, 0, 200};
      m.label = std::to_string(k);
      draw_marker(img, g, o.scale, m);
    }
  }
  for (const auto& m : markers) draw_marker(img, g, o.scale, m);
  const double fs = 0.4 + 0.05 * o.scale;
  const int lh = static_cast<int>(18 * fs / 0.6);
  if (o.draw_legend && !legend.empty()) {
    int wmax = 0;
    for (const auto& [name, c] : legend) {
      int base_line = 0;
      wmax = std::max(wmax, cv::getTextSize(name, cv::FONT_HERSHEY_SIMPLEX, fs, 1, &base_line).width);
    }
    const int bw = wmax + 40, bh = lh * static_cast<int>(legend.size()) + 8;
    // The corner where the box covers the fewest free / drawn pixels (the map's blocked colours
    // are the only "empty" ones).
    cv::Point tl(img.cols - bw - 6, 6);
    long best = -1;
    for (const cv::Point c : {cv::Point(img.cols - bw - 6, 6), cv::Point(6, 6), cv::Point(img.cols - bw - 6, img.rows - bh - 6),
                              cv::Point(6, img.rows - bh - 6)}) {
      const cv::Rect r = cv::Rect(c.x, c.y, bw, bh) & cv::Rect(0, 0, img.cols, img.rows);
      long busy = 0;
      for (int y = r.y; y < r.y + r.height; ++y)
        for (int x = r.x; x < r.x + r.width; ++x) {
          const auto& v = img.at<cv::Vec3b>(y, x);
          const bool blocked_colour = (v == cv::Vec3b(40, 40, 40)) || (v == cv::Vec3b(170, 170, 170));
          busy += blocked_colour ? 0 : 1;
        }
      if (best < 0 || busy < best) best = busy, tl = c;
    }
    cv::Mat roi = img(cv::Rect(tl.x, tl.y, bw, bh) & cv::Rect(0, 0, img.cols, img.rows));
    roi = roi * 0.3 + cv::Scalar(255, 255, 255) * 0.7;
    for (size_t k = 0; k < legend.size(); ++k) {
      const int y = tl.y + 4 + lh * static_cast<int>(k) + lh / 2;
      cv::line(img, cv::Point(tl.x + 4, y), cv::Point(tl.x + 28, y), to_cv(legend[k].second), 3, cv::LINE_AA);
      cv::putText(img, legend[k].first, cv::Point(tl.x + 34, y + lh / 3), cv::FONT_HERSHEY_SIMPLEX, fs,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
  }
  if (!o.title.empty())
    cv::putText(img, o.title, cv::Point(8, lh + 4), cv::FONT_HERSHEY_SIMPLEX, fs, cv::Scalar(0, 0, 160), 1, cv::LINE_AA);
  return img;
}

}  // namespace

Image render_track(const TrackMap& map, const RenderOptions& options, const std::vector<Polyline>& extra,
                   const std::vector<Marker>& markers) {
  const cv::Mat m = render_mat(map, options, extra, markers);
  Image im;
  im.width = m.cols;
  im.height = m.rows;
  im.bgr.resize(static_cast<size_t>(m.cols) * m.rows * 3);
  for (int r = 0; r < m.rows; ++r) std::copy(m.ptr<uint8_t>(r), m.ptr<uint8_t>(r) + m.cols * 3, im.bgr.data() + static_cast<size_t>(r) * m.cols * 3);
  return im;
}

void write_png(const std::filesystem::path& png, const Image& image) {
  if (image.width <= 0 || image.height <= 0 || image.bgr.size() != static_cast<size_t>(image.width) * image.height * 3)
    F1OPE_THROW(ConfigError, "map.E903", "write_png ", png.string(), ": empty or inconsistent image");
  const cv::Mat m(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.bgr.data()));
  std::vector<uint8_t> buf;
  if (!cv::imencode(".png", m, buf)) F1OPE_THROW(IoError, "map.E904", "cannot encode PNG for ", png.string());
  try {
    write_file_atomically(png, std::string(buf.begin(), buf.end()));
  } catch (const std::exception& e) {
    F1OPE_THROW(IoError, "map.E905", "cannot write PNG ", png.string(), ": ", e.what());
  }
}

void render_track_png(const std::filesystem::path& png, const TrackMap& map, const RenderOptions& options,
                      const std::vector<Polyline>& extra, const std::vector<Marker>& markers) {
  write_png(png, render_track(map, options, extra, markers));
}

}  // namespace f1ope::map
