#include "server/research/study_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace wmrlab {
namespace {

std::string Format(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", value);
  return text;
}

std::string Px(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f", value);
  return text;
}

double Quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0;
  const double position = q * static_cast<double>(sorted.size() - 1);
  const std::size_t below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, sorted.size() - 1);
  return sorted[below] + (position - static_cast<double>(below)) * (sorted[above] - sorted[below]);
}

// Round tick steps (1, 2, 5 x 10^k) covering [low, high] with about five ticks.
std::vector<double> Ticks(double low, double high) {
  const double span = high - low;
  const double raw = span / 5;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double factor : {1.0, 2.0, 5.0, 10.0}) {
    step = factor * magnitude;
    if (span / step <= 6) break;
  }
  std::vector<double> ticks;
  for (double tick = std::ceil(low / step) * step; tick <= high + 1e-9 * span && ticks.size() < 20; tick += step)
    ticks.push_back(std::fabs(tick) < 1e-12 * span ? 0.0 : tick);
  return ticks;
}

}  // namespace

std::string XmlEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string BoxPlotSvg(const BoxPlot& plot) {
  const double width = std::max(360.0, 120.0 + 110.0 * static_cast<double>(plot.groups.size()));
  const double height = 320;
  const double left = 80, right = 20, top = 40, bottom = 70;
  const double plot_width = width - left - right, plot_height = height - top - bottom;
  double low = std::numeric_limits<double>::infinity(), high = -std::numeric_limits<double>::infinity();
  for (const auto& group : plot.groups)
    for (double v : group.values)
      if (std::isfinite(v)) {
        low = std::min(low, v);
        high = std::max(high, v);
      }
  if (plot.reference && std::isfinite(*plot.reference)) {
    low = std::min(low, *plot.reference);
    high = std::max(high, *plot.reference);
  }
  if (!std::isfinite(low)) {
    low = 0;
    high = 1;
  }
  if (high - low <= 1e-12 * std::max(1.0, std::fabs(high))) {
    const double pad = std::max(std::fabs(high) * 0.05, 1e-9);
    low -= pad;
    high += pad;
  } else {
    const double pad = (high - low) * 0.08;
    low -= pad;
    high += pad;
  }
  auto y = [&](double v) { return top + plot_height * (1 - (v - low) / (high - low)); };

  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << Px(width) << "\" height=\"" << Px(height)
      << "\" viewBox=\"0 0 " << Px(width) << " " << Px(height) << "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  svg << "<title>" << XmlEscape(plot.title) << "</title>\n";
  svg << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg << "<text x=\"" << Px(width / 2) << "\" y=\"22\" text-anchor=\"middle\" font-size=\"14\" font-weight=\"bold\">"
      << XmlEscape(plot.title) << "</text>\n";
  // Axes, ticks and grid.
  svg << "<line x1=\"" << Px(left) << "\" y1=\"" << Px(top) << "\" x2=\"" << Px(left) << "\" y2=\"" << Px(top + plot_height)
      << "\" stroke=\"black\"/>\n";
  svg << "<line x1=\"" << Px(left) << "\" y1=\"" << Px(top + plot_height) << "\" x2=\"" << Px(left + plot_width)
      << "\" y2=\"" << Px(top + plot_height) << "\" stroke=\"black\"/>\n";
  for (double tick : Ticks(low, high)) {
    svg << "<line x1=\"" << Px(left - 4) << "\" y1=\"" << Px(y(tick)) << "\" x2=\"" << Px(left + plot_width) << "\" y2=\""
        << Px(y(tick)) << "\" stroke=\"#ddd\"/>\n";
    svg << "<text x=\"" << Px(left - 6) << "\" y=\"" << Px(y(tick) + 4) << "\" text-anchor=\"end\">" << Format(tick)
        << "</text>\n";
  }
  svg << "<text transform=\"translate(16 " << Px(top + plot_height / 2) << ") rotate(-90)\" text-anchor=\"middle\">"
      << XmlEscape(plot.y_title) << "</text>\n";
  svg << "<text x=\"" << Px(left + plot_width / 2) << "\" y=\"" << Px(height - 12) << "\" text-anchor=\"middle\">"
      << XmlEscape(plot.x_title) << "</text>\n";
  const double slot = plot_width / static_cast<double>(std::max<std::size_t>(plot.groups.size(), 1));
  for (std::size_t g = 0; g < plot.groups.size(); ++g) {
    const auto& group = plot.groups[g];
    std::vector<double> sorted;
    for (double v : group.values)
      if (std::isfinite(v)) sorted.push_back(v);
    std::sort(sorted.begin(), sorted.end());
    const double center = left + slot * (static_cast<double>(g) + 0.5);
    const double half = std::min(30.0, slot * 0.3);
    const std::size_t missing = group.values.size() - sorted.size();
    svg << "<text x=\"" << Px(center) << "\" y=\"" << Px(top + plot_height + 18) << "\" text-anchor=\"middle\">"
        << XmlEscape(group.label) << "</text>\n";
    svg << "<text x=\"" << Px(center) << "\" y=\"" << Px(top + plot_height + 32)
        << "\" text-anchor=\"middle\" font-size=\"10\" fill=\"#555\">n = " << sorted.size()
        << (missing ? ", " + std::to_string(missing) + " failed" : "") << "</text>\n";
    if (sorted.empty()) continue;
    const double q1 = Quantile(sorted, 0.25), median = Quantile(sorted, 0.5), q3 = Quantile(sorted, 0.75);
    double mean = 0;
    for (double v : sorted) mean += v;
    mean /= static_cast<double>(sorted.size());
    svg << "<line x1=\"" << Px(center) << "\" y1=\"" << Px(y(sorted.front())) << "\" x2=\"" << Px(center) << "\" y2=\""
        << Px(y(sorted.back())) << "\" stroke=\"#333\"/>\n";
    for (double whisker : {sorted.front(), sorted.back()})
      svg << "<line x1=\"" << Px(center - half / 2) << "\" y1=\"" << Px(y(whisker)) << "\" x2=\"" << Px(center + half / 2)
          << "\" y2=\"" << Px(y(whisker)) << "\" stroke=\"#333\"/>\n";
    svg << "<rect x=\"" << Px(center - half) << "\" y=\"" << Px(y(q3)) << "\" width=\"" << Px(2 * half) << "\" height=\""
        << Px(std::max(1.0, y(q1) - y(q3))) << "\" fill=\"#9ecae1\" stroke=\"#2171b5\"/>\n";
    svg << "<line x1=\"" << Px(center - half) << "\" y1=\"" << Px(y(median)) << "\" x2=\"" << Px(center + half) << "\" y2=\""
        << Px(y(median)) << "\" stroke=\"#08306b\" stroke-width=\"2\"/>\n";
    for (std::size_t i = 0; i < sorted.size(); ++i) {
      // Spread the dots sideways deterministically so that equal values stay visible.
      const double offset = (static_cast<double>(i % 7) - 3.0) * half / 8;
      svg << "<circle cx=\"" << Px(center + offset) << "\" cy=\"" << Px(y(sorted[i])) << "\" r=\"2\" fill=\"#555\" fill-opacity=\"0.6\"/>\n";
    }
    svg << "<path d=\"M" << Px(center) << " " << Px(y(mean) - 5) << " l5 5 l-5 5 l-5 -5 z\" fill=\"#e6550d\"><title>mean "
        << Format(mean) << "</title></path>\n";
  }
  if (plot.reference && std::isfinite(*plot.reference)) {
    svg << "<line x1=\"" << Px(left) << "\" y1=\"" << Px(y(*plot.reference)) << "\" x2=\"" << Px(left + plot_width)
        << "\" y2=\"" << Px(y(*plot.reference)) << "\" stroke=\"#d62728\" stroke-dasharray=\"6 4\"/>\n";
    svg << "<text x=\"" << Px(left + plot_width - 4) << "\" y=\"" << Px(y(*plot.reference) - 4)
        << "\" text-anchor=\"end\" fill=\"#d62728\">" << XmlEscape(plot.reference_label) << "</text>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace wmrlab
