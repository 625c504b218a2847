// libFuzzer target: scenario bytes -> JSON parse -> ParseScenario (validation with the real
// catalogs) -> BuildSimulation -> 10 integration steps. Any crash, sanitizer report or exception
// other than the validation errors a user is meant to get is a finding.
//
// Built by scripts/fuzz (-DWMRLAB_FUZZ=ON, clang); seed corpus in tests/fuzz/corpus/scenario_fuzz/.

#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "controllers/assembly/simulation_builder.h"
#include "server/scenarios/json_file.h"
#include "sim/validation.h"

namespace {

constexpr std::size_t kMaxInput = 64 << 10;  // a scenario is a few KB; bigger inputs only slow the search
constexpr double kSteps = 10;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > kMaxInput) return 0;
  const nlohmann::json document = nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (document.is_discarded()) return 0;
  try {
    wmrlab::Scenario scenario = wmrlab::ParseScenario(document);
    // Ten steps of whatever was asked for, as fast as possible: the search is for crashes in
    // building and stepping, not for long runs.
    scenario.duration = kSteps * scenario.dt;
    scenario.realtime_factor = 0;
    auto simulation = wmrlab::BuildSimulation(scenario);
    simulation->Run({});
  } catch (const wmrlab::ValidationError&) {
    // The answer a bad scenario gets.
  } catch (const wmrlab::InputError&) {
    // Likewise (a file-level problem reported to the user).
  }
  return 0;
}
