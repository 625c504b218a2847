#include "server/live/external_commands.h"

#include <utility>

#include "controllers/external/child_process_link.h"
#include "controllers/external/external_controller.h"
#include "sim/validation.h"

namespace wmrlab {

std::string ExternalCommands::NameIn(const Scenario& scenario) {
  if (scenario.controller.type != "external") return {};
  const auto command = scenario.controller.params.find("command");
  return command != scenario.controller.params.end() && command->is_string() ? command->get<std::string>() : "";
}

bool ExternalCommands::ConnectsOverWebSocket(const Scenario& scenario) const {
  return scenario.controller.type == "external" && every_run.empty() && NameIn(scenario).empty();
}

void ExternalCommands::Check(const Scenario& scenario) const {
  const std::string name = NameIn(scenario);
  if (name.empty() || !every_run.empty() || allowed.count(name)) return;
  std::string names;
  for (const auto& [known, command] : allowed) names += (names.empty() ? "" : ", ") + known;
  const nlohmann::json got = name;
  throw ValidationError("/controller/params/command",
                        "must name a controller command this server allows (" +
                            (names.empty() ? std::string("none is: the operator allows one with wmrlab serve "
                                                         "--allow-controller-command NAME=CMD")
                                           : "allowed: " + names) +
                            "); leave it out to connect the controller over /ws/runs/{id}/control",
                        &got);
}

void ExternalCommands::Bind(Simulation& simulation, std::int64_t run_id, const nlohmann::json& scenario,
                            const std::shared_ptr<ControllerMailbox>& mailbox) const {
  ExternalController* external = ExternalControllerOf(simulation);
  if (!external) return;
  ExternalBinding binding;
  binding.run_id = run_id;
  binding.scenario = scenario;
  std::string command_line;
  if (!every_run.empty()) {
    command_line = every_run;
    binding.command = command_line;
  } else if (const std::string& name = external->command_name(); !name.empty()) {
    if (const auto found = allowed.find(name); found != allowed.end()) {
      command_line = found->second;
      binding.command = name + "=" + command_line;
    }
  }
  if (!command_line.empty()) {
    binding.open = [command_line] { return std::make_unique<ChildProcessLink>(command_line); };
  } else if (mailbox) {
    binding.open = [mailbox] { return mailbox->Link(); };
  }
  external->Bind(std::move(binding));
}

}  // namespace wmrlab
