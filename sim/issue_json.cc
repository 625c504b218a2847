#include "sim/issue_json.h"

namespace wmrlab {

nlohmann::json IssueJson(const ValidationIssue& issue) {
  return {{"pointer", issue.pointer},
          {"rule", issue.rule},
          {"got", issue.got.empty() ? nlohmann::json(nullptr) : nlohmann::json(issue.got)},
          {"message", issue.Message()}};
}

nlohmann::json IssuesJson(const std::vector<ValidationIssue>& issues) {
  nlohmann::json listed = nlohmann::json::array();
  for (const ValidationIssue& issue : issues) listed.push_back(IssueJson(issue));
  return listed;
}

}  // namespace wmrlab
