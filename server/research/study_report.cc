#include "server/research/study_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

#include "server/research/study_plot.h"
#include "server/research/study_verdict.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

std::string Num(const json& value) {
  if (!value.is_number()) return value.is_string() ? value.get<std::string>() : "–";
  char text[40];
  std::snprintf(text, sizeof text, "%.5g", value.get<double>());
  return text;
}

std::string Unit(const json& metric) {
  const std::string unit = metric.value("unit", std::string());
  return unit.empty() ? "–" : unit;
}

std::string MdCell(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '|') out += "\\|";
    else if (c == '\n') out += ' ';
    else out += c;
  }
  return out;
}

std::string Tex(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '\\': out += "\\textbackslash{}"; break;
      case '&': case '%': case '$': case '#': case '_': case '{': case '}': out += '\\'; out += c; break;
      case '~': out += "\\textasciitilde{}"; break;
      case '^': out += "\\textasciicircum{}"; break;
      case '<': out += "$<$"; break;
      case '>': out += "$>$"; break;
      default: out += c;
    }
  }
  return out;
}

// The metrics the figures show: those a verdict reads, else all.
std::vector<std::string> FigureMetrics(const json& report) {
  std::vector<std::string> names;
  for (const auto& verdict : report["verdicts"]) {
    for (const auto& name : RuleMetrics(verdict.value("definition", json::object())))
      if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  }
  if (names.empty())
    for (const auto& metric : report["metrics"]) names.push_back(metric["name"]);
  return names;
}

const json* MetricSpec(const json& report, const std::string& name) {
  for (const auto& metric : report["metrics"])
    if (metric["name"] == name) return &metric;
  return nullptr;
}

std::string ProvenanceLine(const json& report) {
  char wall[32];
  std::snprintf(wall, sizeof wall, "%.1f", report.value("wall_seconds", 0.0));
  std::string batches;
  for (const auto& id : report["batch_ids"]) batches += (batches.empty() ? "" : ", ") + std::to_string(id.get<std::int64_t>());
  return "code " + report.value("code_version", std::string()) + ", run " + report.value("date", std::string()) +
         ", wall time " + wall + " s, executor " + report.value("executor", std::string("local")) + ", batches " + batches;
}

}  // namespace

std::string VerdictWords(const std::string& verdict) {
  if (verdict == "not_reproduced") return "not reproduced";
  return verdict;
}

std::string StudyReportMarkdown(const json& report) {
  std::ostringstream md;
  md << "# " << report.value("title", std::string()) << "\n\n";
  md << "Study `" << report.value("study", std::string()) << "`" << (report.value("reduced", false) ? " (reduced" : "")
     << (report.value("reduced", false) && !report.value("reduced_note", std::string()).empty()
             ? ": " + report.value("reduced_note", std::string())
             : "")
     << (report.value("reduced", false) ? ")" : "") << ", paper " << report.value("paper", std::string()) << ", "
     << report.value("where", std::string()) << ".\n\n";
  md << "> " << report.value("claim", std::string()) << "\n\n";
  md << "**Verdict: " << VerdictWords(report.value("verdict", std::string())) << "**"
     << (report.value("matches_expected", false) ? " (as expected)" : " (**differs from the expected verdict**)") << "\n\n";
  md << "## Verdicts\n\n| verdict | rule | result | expected | why |\n|---|---|---|---|---|\n";
  for (const auto& verdict : report["verdicts"])
    md << "| " << MdCell(verdict.value("name", std::string())) << " | " << verdict.value("rule", std::string())
       << (verdict.contains("where") ? " where " + MdCell(verdict["where"].dump()) : "") << " | "
       << VerdictWords(verdict.value("verdict", std::string())) << " | " << VerdictWords(verdict.value("expected", std::string()))
       << " | " << MdCell(verdict.value("reason", std::string())) << " |\n";
  for (const auto& verdict : report["verdicts"]) {
    if (verdict.value("rule", std::string()) != "paired_difference" || !verdict.contains("p_value")) continue;
    md << "\nPaired test `" << verdict.value("name", std::string()) << "` (" << verdict.value("test", std::string())
       << "): n = " << Num(verdict["n"]) << ", mean difference " << Num(verdict["mean_difference"]) << ", "
       << Num(json(100 * verdict.value("confidence", 0.95))) << " % CI [" << Num(verdict["ci"][0]) << ", "
       << Num(verdict["ci"][1]) << "], statistic " << Num(verdict["statistic"]) << ", one-sided p = "
       << Num(verdict["p_value"]) << ".\n";
  }
  md << "\n## The paper's values beside ours\n\n";
  if (report["paper_values"].empty()) {
    md << "The paper reports no value for this claim.\n";
  } else {
    md << "| quantity | paper | ours | unit |\n|---|---|---|---|\n";
    for (const auto& value : report["paper_values"])
      md << "| " << MdCell(value.value("label", std::string())) << " | " << Num(value["value"]) << " | "
         << (value.contains("ours_value") ? Num(value["ours_value"]) + " (" + MdCell(value.value("ours_text", std::string())) + ")" : "–")
         << " | " << MdCell(value.value("unit", std::string("–"))) << " |\n";
  }
  md << "\n## Our runs\n\n| group | metric | n | failed | mean | sd | min | max | 95 % CI of the mean | unit |\n"
     << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& group : report["groups"])
    for (const auto& metric : report["metrics"]) {
      const json& s = group["statistics"][metric["name"].get<std::string>()];
      md << "| " << group["label"].get<std::string>() << " | " << metric["name"].get<std::string>() << " | " << s["n"] << " | "
         << s["missing"] << " | " << Num(s["mean"]) << " | " << Num(s["sd"]) << " | " << Num(s["min"]) << " | "
         << Num(s["max"]) << " | [" << Num(s["ci95"][0]) << ", " << Num(s["ci95"][1]) << "] | " << Unit(metric) << " |\n";
    }
  md << "\n## Figures\n\n";
  for (const auto& [file, svg] : StudyReportFigures(report)) md << "![" << file << "](" << file << ")\n\n";
  if (!report["assumptions"].empty()) {
    md << "## Assumptions\n\n";
    for (const auto& assumption : report["assumptions"]) md << "- " << assumption.get<std::string>() << "\n";
    md << "\n";
  }
  if (!report.value("notes", std::string()).empty()) md << "## Notes\n\n" << report["notes"].get<std::string>() << "\n\n";
  md << "## Provenance\n\n" << ProvenanceLine(report) << ".\n\nRuns per group (open them in the dashboard: `/#batch=ID`):\n\n";
  for (const auto& group : report["groups"])
    md << "- " << group["label"].get<std::string>() << ": batch " << group["batch_id"] << ", " << group["runs"] << " runs, "
       << group["failed"] << " not finished\n";
  return md.str();
}

std::string StudyReportLatex(const json& report) {
  std::ostringstream tex;
  tex << "% " << Tex(report.value("study", std::string())) << ": generated by wmrlab study (docs/studies.md)\n";
  tex << "\\paragraph{" << Tex(report.value("title", std::string())) << "} Paper " << Tex(report.value("paper", std::string()))
      << ", " << Tex(report.value("where", std::string())) << ": ``" << Tex(report.value("claim", std::string()))
      << "''. Verdict: \\textbf{" << Tex(VerdictWords(report.value("verdict", std::string()))) << "}.\n\n";
  tex << "\\begin{tabular}{llp{9cm}}\n\\hline\nverdict & result & why \\\\\n\\hline\n";
  for (const auto& verdict : report["verdicts"])
    tex << Tex(verdict.value("name", std::string())) << " & " << Tex(VerdictWords(verdict.value("verdict", std::string())))
        << " & " << Tex(verdict.value("reason", std::string())) << " \\\\\n";
  tex << "\\hline\n\\end{tabular}\n\n";
  if (!report["paper_values"].empty()) {
    tex << "\\begin{tabular}{lrrl}\n\\hline\nquantity & paper & ours & unit \\\\\n\\hline\n";
    for (const auto& value : report["paper_values"])
      tex << Tex(value.value("label", std::string())) << " & " << Tex(Num(value["value"])) << " & "
          << (value.contains("ours_value") ? Tex(Num(value["ours_value"])) : "--") << " & "
          << Tex(value.value("unit", std::string())) << " \\\\\n";
    tex << "\\hline\n\\end{tabular}\n\n";
  }
  tex << "\\begin{tabular}{llrrrrrl}\n\\hline\ngroup & metric & $n$ & mean & sd & min & max & unit \\\\\n\\hline\n";
  for (const auto& group : report["groups"])
    for (const auto& metric : report["metrics"]) {
      const json& s = group["statistics"][metric["name"].get<std::string>()];
      tex << Tex(group["label"].get<std::string>()) << " & " << Tex(metric["name"].get<std::string>()) << " & " << s["n"]
          << " & " << Tex(Num(s["mean"])) << " & " << Tex(Num(s["sd"])) << " & " << Tex(Num(s["min"])) << " & "
          << Tex(Num(s["max"])) << " & " << Tex(metric.value("unit", std::string())) << " \\\\\n";
    }
  tex << "\\hline\n\\end{tabular}\n\n% " << Tex(ProvenanceLine(report)) << "\n";
  return tex.str();
}

std::map<std::string, std::string> StudyReportFigures(const json& report) {
  std::map<std::string, std::string> figures;
  for (const std::string& name : FigureMetrics(report)) {
    const json* metric = MetricSpec(report, name);
    if (!metric) continue;
    BoxPlot plot;
    const std::string unit = metric->value("unit", std::string());
    plot.title = report.value("study", std::string()) + ": " + name + " per group";
    plot.y_title = name + (unit.empty() ? " [–]" : " [" + unit + "]");
    for (const auto& group : report["groups"]) {
      BoxPlotGroup box{group["label"], {}};
      for (const auto& member : group["members"]) {
        const json& value = member["metrics"][name];
        box.values.push_back(value.is_number() ? value.get<double>() : std::numeric_limits<double>::quiet_NaN());
      }
      plot.groups.push_back(std::move(box));
    }
    for (const auto& value : report["paper_values"]) {
      if (value.contains("ours") && value["ours"].value("metric", std::string()) == name && value["value"].is_number()) {
        plot.reference = value["value"].get<double>();
        plot.reference_label = "paper: " + value.value("label", std::string());
        break;
      }
    }
    figures[name + ".svg"] = BoxPlotSvg(plot);
  }
  return figures;
}

std::map<std::string, std::string> StudyReportFiles(const json& report) {
  std::map<std::string, std::string> files = StudyReportFigures(report);
  files["report.md"] = StudyReportMarkdown(report);
  files["report.tex"] = StudyReportLatex(report);
  files["report.json"] = report.dump(2) + "\n";
  return files;
}

void WriteStudyReport(const std::filesystem::path& directory, const std::map<std::string, std::string>& files) {
  std::filesystem::create_directories(directory);
  for (const auto& [name, text] : files) {
    const auto path = directory / name;
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) throw std::runtime_error("cannot write " + path.string());
  }
}

}  // namespace wmrlab
