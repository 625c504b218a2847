#include "controllers/open_loop_controller.h"

#include <algorithm>
#include <cmath>
#include <memory>

namespace wmrlab {

const ParameterSchema& OpenLoopController::Schema() {
  static const ParameterSchema schema{
      Table("commands", "rows [t, u0, u1, ...] held from t (s) to the next row's t; zeros before the first row"),
  };
  return schema;
}

nlohmann::json OpenLoopController::Resolve(const nlohmann::json& params, const std::string& pointer,
                                           ValidationIssues& issues) {
  const std::size_t before = issues.size();
  nlohmann::json resolved = Schema().Resolve(params, pointer, issues);
  if (issues.size() != before || !resolved.contains("commands")) return resolved;
  const nlohmann::json& rows = resolved["commands"];
  const std::string table = pointer + "/commands";
  if (rows.empty()) {
    issues.Add(table, "must hold at least one row [t, u0, u1, ...]", &rows);
    return resolved;
  }
  const std::size_t width = rows[0].size();
  if (width < 2) issues.Add(table + "/0", "must be [t, u0, ...] (at least 2 numbers)", &rows[0]);
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const std::string row = table + "/" + std::to_string(i);
    if (rows[i].size() != width)
      issues.Add(row, "must have " + std::to_string(width) + " numbers like row 0", &rows[i]);
    if (!(rows[i][0].get<double>() > rows[i - 1][0].get<double>()))
      issues.Add(row + "/0", "must be greater than the previous row's time " + RenderValue(rows[i - 1][0]),
                 &rows[i][0]);
  }
  return resolved;
}

OpenLoopController::OpenLoopController(const nlohmann::json& params, const ControllerContext& context)
    : SchemaTunedController(Schema(), params), inputs_(context.plant.input_size()) {
  const auto rows = ReadTable(params.at("commands"));
  ValidationIssues issues;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].size() != static_cast<std::size_t>(inputs_) + 1) {
      const nlohmann::json row = rows[i];
      issues.Add("/controller/params/commands/" + std::to_string(i),
                 "must have " + std::to_string(inputs_ + 1) + " numbers [t, then one per input of plant " +
                     context.plant.type() + "]",
                 &row);
    }
  }
  issues.ThrowIfAny();
  for (const auto& row : rows) {
    times_.push_back(row[0]);
    Eigen::VectorXd command(inputs_);
    for (int j = 0; j < inputs_; ++j) command[j] = row[static_cast<std::size_t>(j) + 1];
    commands_.push_back(std::move(command));
  }
}

void OpenLoopController::Reset(const Observation&, const ReferencePoint&) {}  // the table is all there is

void OpenLoopController::Compute(const ControllerInput& in, ControllerOutput& out) {
  const double t = in.observation.t;
  const double slack = 1e-9 * (1.0 + std::fabs(t));
  // The first row starting after t + slack; the one before it is in force.
  const auto next = std::upper_bound(times_.begin(), times_.end(), t + slack);
  if (next == times_.begin()) {
    out.command.setZero();
    out.diagnostics[0] = -1;
    return;
  }
  const auto row = static_cast<std::size_t>(std::distance(times_.begin(), next) - 1);
  out.command = commands_[row];
  out.diagnostics[0] = static_cast<double>(row);
}

ControllerCatalog::Entry OpenLoopEntry() {
  return ControllerEntry<OpenLoopController>(
      "open-loop", {},  // no needs: it plays whatever the plant takes
      "Plays a table of plant inputs {\"commands\": [[t, u0, u1, ...], ...]} with a zero-order hold: each "
      "row from its t to the next row's, the last row for ever after, zeros before the first row.");
}

}  // namespace wmrlab
