#pragma once
// What the server starts for external controllers (controllers/external/external_controller.h):
// the commands the operator allowed by NAME (serve --allow-controller-command NAME=CMD), which a
// scenario's /controller/params/command may name, and the one command line `wmrlab batch
// --controller-cmd` gives every external run. An external run with neither waits for its
// controller on /ws/runs/{id}/control (its ControllerMailbox). Every run starts its own process.

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "server/live/controller_mailbox.h"
#include "sim/scenario.h"
#include "sim/simulator.h"

namespace wmrlab {

struct ExternalCommands {
  std::map<std::string, std::string> allowed = {};  // NAME -> command line
  std::string every_run = {};                        // not empty: every external run starts it

  // The allowlisted NAME an external run's scenario names ("" for none, or another controller).
  static std::string NameIn(const Scenario& scenario);
  // True when a run of `scenario` has an external controller that connects over the WebSocket.
  bool ConnectsOverWebSocket(const Scenario& scenario) const;
  // Throws ValidationError at /controller/params/command (listing the allowed names) for a
  // NAME this server does not allow.
  void Check(const Scenario& scenario) const;
  // Gives the simulation's external controller (nothing for another) its transport: the
  // command's process, else the mailbox. `scenario` is the canonical one, for its setup.
  void Bind(Simulation& simulation, std::int64_t run_id, const nlohmann::json& scenario,
            const std::shared_ptr<ControllerMailbox>& mailbox) const;
};

}  // namespace wmrlab
