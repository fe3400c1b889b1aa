#include "f1ope/eval/plots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"

namespace f1ope::eval {

namespace {

const cv::Scalar kBlack(0, 0, 0), kGrid(215, 215, 215), kWhite(255, 255, 255), kGreyText(90, 90, 90);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

cv::Scalar cv_color(map::Bgr c) { return cv::Scalar(c.b, c.g, c.r); }

Image8 to_image(const cv::Mat& img) {
  Image8 out;
  out.width = img.cols;
  out.height = img.rows;
  out.bgr.assign(img.data, img.data + img.total() * img.elemSize());  // continuous (freshly allocated)
  return out;
}

std::string num(double v, const char* f = "%.3g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

int text_width(const std::string& s, double scale) {
  int base = 0;
  return cv::getTextSize(s, kFont, scale, 1, &base).width;
}

void text(cv::Mat& img, const std::string& s, int x, int y, double scale, const cv::Scalar& c = kBlack) {
  cv::putText(img, s, {x, y}, kFont, scale, c, 1, cv::LINE_AA);
}

// Text rotated 90 degrees counter-clockwise (reads bottom to top) into a w x h box whose top-left
// corner is (x, y); right_align puts the end of the text at the top of the box.
void vertical_text(cv::Mat& img, const std::string& s, int x, int y, int box_len, double scale, bool right_align) {
  cv::Mat t(16, box_len, CV_8UC3, kWhite);
  const int w = text_width(s, scale);
  text(t, s, right_align ? std::max(0, box_len - 2 - w) : 2, 12, scale);
  cv::Mat rot;
  cv::rotate(t, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
  if (x < 0 || y < 0 || x + rot.cols > img.cols || y + rot.rows > img.rows) return;
  rot.copyTo(img(cv::Rect(x, y, rot.cols, rot.rows)));
}

// Median of the non-zero |v| (0 when none).
double median_abs(std::vector<double> v) {
  for (double& x : v) x = std::fabs(x);
  v.erase(std::remove(v.begin(), v.end(), 0.0), v.end());
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::vector<double> defined_means(const BarChart& c) {
  std::vector<double> m;
  for (const auto& g : c.groups)
    for (const auto& b : g.bars)
      if (b.value.n > 0 && std::isfinite(b.value.mean)) m.push_back(b.value.mean);
  return m;
}

}  // namespace

void write_png(const std::filesystem::path& png, const Image8& image) {
  if (image.width < 1 || image.height < 1 ||
      image.bgr.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 3)
    F1OPE_THROW(IoError, "eval.E1604", "cannot encode ", png.string(), ": ", image.width, " x ", image.height,
                " image with ", image.bgr.size(), " bytes");
  const cv::Mat img(image.height, image.width, CV_8UC3, const_cast<unsigned char*>(image.bgr.data()));
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) F1OPE_THROW(IoError, "eval.E1604", "cannot encode the chart ", png.string());
  write_file_atomically(png, std::string(buf.begin(), buf.end()));
}

map::Bgr family_color(Family f) {
  switch (f) {
    case Family::kSimulation: return {40, 39, 214};
    case Family::kModelBased: return {14, 127, 255};
    case Family::kFqe: return {44, 160, 44};
    case Family::kIs: return {180, 119, 31};
    case Family::kDr: return {189, 103, 148};
    default: return {127, 127, 127};
  }
}

// --- Bar chart ------------------------------------------------------------------------------

double nice_ceil(double v) {
  if (!(v > 0.0) || !std::isfinite(v)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * p >= v * (1.0 - 1e-12)) return m * p;
  return 10.0 * p;
}

bool bar_off_scale(const BarChart& c, double value) {
  if (c.src_axis) return false;
  const double med = median_abs(defined_means(c));
  return med > 0.0 && std::fabs(value) > kOffScaleFactor * med;
}

BarAxis bar_axis(const BarChart& c) {
  if (c.src_axis) return {-1.0, 1.0};
  double lo = 0.0, top = 0.0;
  for (const auto& g : c.groups)
    for (const auto& b : g.bars) {
      if (b.value.n == 0 || !std::isfinite(b.value.mean) || bar_off_scale(c, b.value.mean)) continue;
      lo = std::min(lo, b.value.mean);
      top = std::max(top, b.value.mean + (std::isfinite(b.value.std) ? b.value.std : 0.0));
    }
  return {lo, nice_ceil(top)};
}

Image8 render_bar_chart(const BarChart& c) {
  int n_bars = 0;
  for (const auto& g : c.groups) n_bars += static_cast<int>(g.bars.size());
  const int n_groups = static_cast<int>(c.groups.size());
  const int width = kBarLeft + n_groups * kBarGroupGap + n_bars * kBarPitch + kBarRight;
  const int height = kBarTop + kBarHeight + kBarBottom;
  cv::Mat img(height, std::max(width, 1), CV_8UC3, kWhite);
  const BarAxis ax = bar_axis(c);
  auto row = [&](double v) {
    const double x = std::clamp(v, ax.lo, ax.hi);
    return static_cast<int>(std::lround(kBarTop + (ax.hi - x) / (ax.hi - ax.lo) * kBarHeight));
  };
  const int right = width - kBarRight;
  // Grid, ticks, y label.
  const int n_ticks = c.src_axis ? 4 : 5;
  for (int k = 0; k <= n_ticks; ++k) {
    const double v = ax.lo + (ax.hi - ax.lo) * k / n_ticks;
    const int y = row(v);
    cv::line(img, {kBarLeft, y}, {right, y}, kGrid, 1);
    const std::string s = num(v);
    text(img, s, kBarLeft - 4 - text_width(s, 0.35), y + 4, 0.35);
  }
  cv::line(img, {kBarLeft, row(0.0)}, {right, row(0.0)}, kBlack, 1);
  cv::line(img, {kBarLeft, kBarTop}, {kBarLeft, kBarTop + kBarHeight}, kBlack, 1);
  vertical_text(img, c.y_label, 2, kBarTop, kBarHeight, 0.4, false);
  text(img, c.title, kBarLeft, 20, 0.5);
  // Legend (one row below the title).
  int lx = kBarLeft;
  for (const auto& [name, col] : c.legend) {
    cv::rectangle(img, {lx, 32}, {lx + 9, 41}, cv_color(col), cv::FILLED);
    text(img, name, lx + 13, 41, 0.35);
    lx += 13 + text_width(name, 0.35) + 12;
  }
  // Bars.
  int k = 0;
  for (int g = 0; g < n_groups; ++g) {
    const auto& grp = c.groups[static_cast<std::size_t>(g)];
    const int gx0 = kBarLeft + g * kBarGroupGap + k * kBarPitch;
    for (const Bar& b : grp.bars) {
      const int xs = kBarLeft + g * kBarGroupGap + k * kBarPitch;
      const int x0 = xs + kBarInset, x1 = xs + kBarPitch - kBarInset, xc = (x0 + x1) / 2;
      const MeanStd& v = b.value;
      if (v.n > 0 && std::isfinite(v.mean)) {
        const bool off = bar_off_scale(c, v.mean);
        const int y0 = row(0.0), y1 = off ? row(v.mean > 0 ? ax.hi : ax.lo) : row(v.mean);
        if (y0 != y1) cv::rectangle(img, {x0, std::min(y0, y1)}, {x1 - 1, std::max(y0, y1) - 1}, cv_color(b.color),
                                    cv::FILLED);
        if (off) {  // broken bar: white notch, value printed above the plot
          cv::rectangle(img, {x0, kBarTop + 8}, {x1 - 1, kBarTop + 11}, kWhite, cv::FILLED);
          const std::string s = num(v.mean, "%.2g");
          text(img, s, xc - text_width(s, 0.3) / 2, kBarTop - 4, 0.3, kGreyText);
        } else if (v.std > 0 && std::isfinite(v.std)) {
          const int ya = row(v.mean - v.std), yb = row(v.mean + v.std);
          cv::line(img, {xc, ya}, {xc, yb}, kBlack, 1);
          cv::line(img, {xc - 3, ya}, {xc + 3, ya}, kBlack, 1);
          cv::line(img, {xc - 3, yb}, {xc + 3, yb}, kBlack, 1);
        }
      } else {
        text(img, "n/a", xc - text_width("n/a", 0.3) / 2, row(0.0) - 4, 0.3, kGreyText);
      }
      vertical_text(img, b.label, xc - 8, kBarTop + kBarHeight + 4, 112, 0.38, true);
      ++k;
    }
    const int gx1 = kBarLeft + g * kBarGroupGap + k * kBarPitch;
    const int tw = text_width(grp.label, 0.38);
    text(img, grp.label, (gx0 + gx1) / 2 - tw / 2, kBarTop + kBarHeight + 136, 0.38);
    if (gx1 > gx0) cv::line(img, {gx0 + 2, kBarTop + kBarHeight + 121}, {gx1 - 2, kBarTop + kBarHeight + 121}, kGrid, 1);
  }
  return to_image(img);
}

// --- Scatter --------------------------------------------------------------------------------

ScatterRange scatter_range(const ScatterPanel& p) {
  double lo = INFINITY, hi = -INFINITY;
  for (const auto* v : {&p.truth, &p.estimate})
    for (double x : *v)
      if (std::isfinite(x)) {
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
  if (!(lo <= hi)) return {-1.0, 1.0};
  const double span = hi - lo;
  if (span == 0.0) return {lo - 1.0, hi + 1.0};
  return {lo - 0.05 * span, hi + 0.05 * span};
}

Image8 render_scatter(const std::vector<ScatterPanel>& panels, const std::string& title) {
  const int n = static_cast<int>(panels.size());
  const int width = kScatterLeft + std::max(n, 1) * kScatterPitch, height = kScatterTop + kScatterSize + 50;
  cv::Mat img(height, width, CV_8UC3, kWhite);
  text(img, title, 8, 18, 0.5);
  const cv::Scalar red(0, 0, 220);
  for (int p = 0; p < n; ++p) {
    const ScatterPanel& pan = panels[static_cast<std::size_t>(p)];
    const int left = kScatterLeft + p * kScatterPitch, top = kScatterTop, s = kScatterSize;
    const ScatterRange r = scatter_range(pan);
    auto px = [&](double v) { return static_cast<int>(std::lround((v - r.lo) / (r.hi - r.lo) * s)); };
    const double step = nice_ceil((r.hi - r.lo) / 5.0);  // grid at multiples of a round step
    for (double v = std::ceil(r.lo / step) * step; v <= r.hi; v += step) {
      if (std::fabs(v) < 1e-9 * step) v = 0.0;
      const int o = px(v);
      cv::line(img, {left + o, top}, {left + o, top + s}, kGrid, 1);
      cv::line(img, {left, top + s - o}, {left + s, top + s - o}, kGrid, 1);
      const std::string t = num(v);
      text(img, t, left + o - text_width(t, 0.32) / 2, top + s + 13, 0.32);
      text(img, t, left - 3 - text_width(t, 0.32), top + s - o + 4, 0.32);
    }
    cv::rectangle(img, {left, top}, {left + s, top + s}, kBlack, 1);
    cv::line(img, {left, top + s}, {left + s, top}, red, 1, cv::LINE_8);  // y = x
    std::string t = pan.title;
    if (pan.n_left_out > 0) t += " [" + std::to_string(pan.n_left_out) + " left out]";
    text(img, t, left, top - 8, 0.42);
    text(img, "ground truth", left + s / 2 - text_width("ground truth", 0.38) / 2, top + s + 32, 0.38);
    vertical_text(img, "estimate", left - 56, top + s / 2 - 50, 100, 0.38, false);
    const std::size_t m = std::min(pan.truth.size(), pan.estimate.size());
    for (std::size_t i = 0; i < m; ++i) {
      if (!std::isfinite(pan.truth[i]) || !std::isfinite(pan.estimate[i])) continue;
      const cv::Point c(left + px(pan.truth[i]), top + s - px(pan.estimate[i]));
      const cv::Scalar colour = cv_color(i < pan.point_color.size() ? pan.point_color[i] : pan.color);
      if (i < pan.square.size() && pan.square[i])
        cv::rectangle(img, c - cv::Point(3, 3), c + cv::Point(3, 3), colour, cv::FILLED, cv::LINE_8);
      else
        cv::circle(img, c, 3, colour, cv::FILLED, cv::LINE_8);
    }
  }
  return to_image(img);
}

// --- Cumulative IS ratios -------------------------------------------------------------------

Image8 render_ratio_plot(const std::vector<RatioCurve>& curves, const std::string& title) {
  const int width = kRatioLeft + kRatioWidth + 30, height = kRatioTop + kRatioHeight + 50;
  cv::Mat img(height, width, CV_8UC3, kWhite);
  Eigen::Index t_max = 1;
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& c : curves) {
    t_max = std::max<Eigen::Index>(t_max, c.log10_ratio.size() - 1);
    for (Eigen::Index t = 0; t < c.log10_ratio.size() && std::isfinite(c.log10_ratio(t)); ++t) {
      lo = std::min(lo, c.log10_ratio(t));
      hi = std::max(hi, c.log10_ratio(t));
    }
  }
  double ymin = lo <= hi ? std::floor(lo) : -1.0, ymax = lo <= hi ? std::ceil(hi) : 0.0;
  if (ymax - ymin < 1.0) ymax = ymin + 1.0;
  auto col = [&](double t) { return kRatioLeft + static_cast<int>(std::lround(t / static_cast<double>(t_max) * kRatioWidth)); };
  auto row = [&](double v) { return kRatioTop + static_cast<int>(std::lround((ymax - v) / (ymax - ymin) * kRatioHeight)); };
  // Grid and ticks.
  const double ystep = nice_ceil((ymax - ymin) / 8.0);
  for (double v = std::ceil(ymin / ystep) * ystep; v <= ymax + 1e-9; v += ystep) {
    cv::line(img, {kRatioLeft, row(v)}, {kRatioLeft + kRatioWidth, row(v)}, kGrid, 1);
    const std::string s = num(v, "%g");
    text(img, s, kRatioLeft - 4 - text_width(s, 0.35), row(v) + 4, 0.35);
  }
  const double xstep = nice_ceil(static_cast<double>(t_max) / 10.0);
  for (double t = 0; t <= static_cast<double>(t_max) + 1e-9; t += xstep) {
    cv::line(img, {col(t), kRatioTop}, {col(t), kRatioTop + kRatioHeight}, kGrid, 1);
    const std::string s = num(t, "%g");
    text(img, s, col(t) - text_width(s, 0.35) / 2, kRatioTop + kRatioHeight + 14, 0.35);
  }
  cv::rectangle(img, {kRatioLeft, kRatioTop}, {kRatioLeft + kRatioWidth, kRatioTop + kRatioHeight}, kBlack, 1);
  const std::size_t split = title.find('\n');  // optional second title line
  text(img, title.substr(0, split), kRatioLeft, 18, 0.5);
  if (split != std::string::npos) text(img, title.substr(split + 1), kRatioLeft, 38, 0.4, kGreyText);
  text(img, "time step t", kRatioLeft + kRatioWidth / 2 - 35, kRatioTop + kRatioHeight + 36, 0.4);
  vertical_text(img, "log10 cumulative IS ratio", 4, kRatioTop + kRatioHeight / 2 - 110, 220, 0.4, false);
  for (const auto& c : curves) {
    std::vector<cv::Point> pts;
    for (Eigen::Index t = 0; t < c.log10_ratio.size() && std::isfinite(c.log10_ratio(t)); ++t)
      pts.emplace_back(col(static_cast<double>(t)), row(c.log10_ratio(t)));
    if (pts.size() >= 2) cv::polylines(img, pts, false, cv_color(c.color), 1, cv::LINE_8);
    if (pts.size() == 1) cv::circle(img, pts[0], 1, cv_color(c.color), cv::FILLED, cv::LINE_8);
  }
  for (const auto& c : curves) {  // markers on top of every curve
    if (!c.terminated || c.log10_ratio.size() == 0 || !c.log10_ratio.allFinite()) continue;
    const cv::Point p(col(static_cast<double>(c.log10_ratio.size() - 1)), row(c.log10_ratio(c.log10_ratio.size() - 1)));
    cv::line(img, p + cv::Point(-4, -4), p + cv::Point(4, 4), cv_color(c.color), 2, cv::LINE_8);
    cv::line(img, p + cv::Point(-4, 4), p + cv::Point(4, -4), cv_color(c.color), 2, cv::LINE_8);
  }
  return to_image(img);
}

}  // namespace f1ope::eval
