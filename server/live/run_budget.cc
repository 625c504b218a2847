#include "server/live/run_budget.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "controllers/assembly/simulation_builder.h"
#include "server/api/json_response.h"

namespace wmrlab {
namespace {

std::uint64_t StepsOf(double seconds, double dt) {
  return static_cast<std::uint64_t>(std::max<long long>(0, std::llround(seconds / dt)));
}

// The controller's period, from a controller built for the scenario's plant (0 when it cannot
// be built: validation reports that; 0 means "every step", the largest count, so a budget
// check never lets a scenario through by guessing low).
double ControlPeriod(const Scenario& scenario) {
  try {
    const SimulationCatalogs catalogs = BuiltInCatalogs();
    const auto* plant_entry = catalogs.plants.Find(scenario.plant.type);
    const auto* controller_entry = catalogs.controllers.Find(scenario.controller.type);
    if (!plant_entry || !controller_entry) return 0.0;
    const std::unique_ptr<Plant> plant = plant_entry->make(scenario.plant.params);
    const ControllerContext context{*plant, scenario.dt, scenario.seed};
    const std::unique_ptr<Controller> controller = controller_entry->make(scenario.controller.params, context);
    return controller->period();
  } catch (const std::exception&) {
    return 0.0;
  }
}

}  // namespace

std::uint64_t RecordedSamples(std::uint64_t total_steps, std::uint64_t record_every) {
  record_every = std::max<std::uint64_t>(record_every, 1);
  // Steps 0, e, 2e, ... <= N, plus step N itself when it is not a multiple of e.
  return total_steps / record_every + 1 + (total_steps % record_every != 0 ? 1 : 0);
}

std::uint64_t RecordedSamples(const Scenario& scenario) {
  const double dt = scenario.dt;
  if (!(dt > 0) || !std::isfinite(scenario.duration)) return 0;
  const std::uint64_t total_steps = StepsOf(scenario.duration, dt);
  std::uint64_t record_every = 1;
  if (scenario.record.rate > 0) {
    record_every = std::max<std::uint64_t>(1, StepsOf(1.0 / scenario.record.rate, dt));
  } else {
    const double period = ControlPeriod(scenario);
    record_every = period <= 0 ? 1 : std::max<std::uint64_t>(1, StepsOf(period, dt));
  }
  return RecordedSamples(total_steps, record_every);
}

std::string GroupedNumber(std::uint64_t value) {
  std::string digits = std::to_string(value);
  std::string out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

void CheckSampleBudget(const Scenario& scenario, std::uint64_t max_samples, const std::string& at) {
  if (max_samples == 0) return;
  const std::uint64_t samples = RecordedSamples(scenario);
  if (samples <= max_samples) return;
  // The duration multiplies every other factor, and shortening it never changes what a sample
  // means; the hint names the other knobs.
  throw ApiError(http::status::bad_request, "over_budget",
                 "the run would record " + GroupedNumber(samples) + " samples; the limit is " +
                     GroupedNumber(max_samples) + " (--max-samples-per-run)",
                 at + "/duration",
                 "shorten /duration, or record less often with /record/rate (Hz) or a longer control period");
}

void CheckSampleBudget(const nlohmann::json& scenario, std::uint64_t max_samples, const std::string& at) {
  if (max_samples == 0) return;
  Scenario parsed;
  try {
    parsed = ParseScenario(scenario);
  } catch (const std::exception&) {
    return;  // not a valid scenario: its validation says why
  }
  CheckSampleBudget(parsed, max_samples, at);
}

}  // namespace wmrlab
