#pragma once
// The SVG figures of a study report (server/research/study_report.h): one box plot per metric,
// a box per runs group (quartiles, median line, whiskers to min and max, every run as a dot,
// the mean as a diamond), with the paper's value as a dashed line when one is tied to the
// metric, and axis titles with units. Plain SVG 1.1 text: no script, no external font.

#include <optional>
#include <string>
#include <vector>

namespace wmrlab {

struct BoxPlotGroup {
  std::string label;
  std::vector<double> values;  // non-finite values are counted in the label, not drawn
};

struct BoxPlot {
  std::string title;
  std::string y_title;  // with its unit: "e_max,y [m]"
  std::string x_title = "runs group";
  std::vector<BoxPlotGroup> groups;
  std::optional<double> reference;  // the paper's value
  std::string reference_label;
};

std::string BoxPlotSvg(const BoxPlot& plot);

// Escapes &, <, >, " and ' for SVG/XML text and attributes.
std::string XmlEscape(const std::string& text);

}  // namespace wmrlab
