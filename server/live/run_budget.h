#pragma once
// The sample budget of one run, checked when it is submitted: how many samples a scenario will
// record, counted exactly as the simulation loop (sim/simulator.cc) decides to record, and the
// 400 `over_budget` refusal when that exceeds the server's --max-samples-per-run.
//
// The loop runs steps 0..N (N = round(duration / dt)) and records step k when k is a multiple
// of `record_every` or k == N. record_every is round(1 / (record.rate * dt)) when a rate is
// given, else the controller's period in steps (round(period / dt), 1 when the period is 0).
// The period is only known to a built controller, so with record.rate 0 the plant and the
// controller are made here (as scenario validation already does once).

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/scenario.h"

namespace wmrlab {

inline constexpr std::uint64_t kDefaultMaxSamplesPerRun = 20'000'000;

// Samples the loop records over `total_steps` steps when it records every `record_every`.
std::uint64_t RecordedSamples(std::uint64_t total_steps, std::uint64_t record_every);
// Samples a validated scenario will record (when it runs to its end).
std::uint64_t RecordedSamples(const Scenario& scenario);

// "200,000,001": digits grouped by thousands, for messages.
std::string GroupedNumber(std::uint64_t value);

// Throws ApiError 400 "over_budget" when `scenario` would record more than `max_samples`
// (0 = no limit). `at` prefixes the field pointer (e.g. "/members/3" for a batch member).
void CheckSampleBudget(const Scenario& scenario, std::uint64_t max_samples, const std::string& at = "");
// The same for a scenario in its canonical JSON form (server/scenarios/scenario_source.h); a document
// that is not a valid scenario is left to the validation that reports it.
void CheckSampleBudget(const nlohmann::json& scenario, std::uint64_t max_samples, const std::string& at = "");

}  // namespace wmrlab
