#pragma once
// A study's report rendered from its report.json (server/research/study_runner.h's
// BuildStudyReport): report.md (Markdown), report.tex (a LaTeX fragment: tables and the verdict,
// \input-able), one <metric>.svg box plot per metric a verdict reads (all metrics when none
// does), and report.json itself. The server stores these texts with the study; the CLI writes
// them into reports/<name>/.

#include <filesystem>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

namespace wmrlab {

std::string StudyReportMarkdown(const nlohmann::json& report);
std::string StudyReportLatex(const nlohmann::json& report);
// File name -> SVG text.
std::map<std::string, std::string> StudyReportFigures(const nlohmann::json& report);
// Every file of the report: report.md, report.tex, report.json and the figures.
std::map<std::string, std::string> StudyReportFiles(const nlohmann::json& report);
// Writes them into `directory` (created); throws std::runtime_error naming the file that failed.
void WriteStudyReport(const std::filesystem::path& directory, const std::map<std::string, std::string>& files);

// report.json's verdict words for people: "reproduced", "not reproduced", "unverifiable".
std::string VerdictWords(const std::string& verdict);

}  // namespace wmrlab
