#pragma once
// The sample budget of one run, checked when it is submitted: how many samples a scenario will
// record, counted exactly as the simulation loop (sim/simulator.cc) decides to record, and the
// 400 `over_budget` refusal when that exceeds the server's --max-samples-per-run.
//
// The loop runs steps 0..N (N = round(duration / dt)) and records step k when k is a multiple
// of `record_every` or k == N. record_every is round(1 / (record.rate * dt)) when a rate is
// given, else the controller's period in steps (round(period / dt), 1 when the period is 0).
// The period is only known to a built controller: the one of the run's PreparedRun
// (controllers/assembly/simulation_builder.h), so counting builds nothing.

#include <cstdint>
#include <string>

#include "controllers/assembly/simulation_builder.h"
#include "sim/scenario.h"

namespace wmrlab {

inline constexpr std::uint64_t kDefaultMaxSamplesPerRun = 20'000'000;

// Samples the loop records over `total_steps` steps when it records every `record_every`.
std::uint64_t RecordedSamples(std::uint64_t total_steps, std::uint64_t record_every);
// Samples a validated scenario will record (when it runs to its end) under a controller whose
// period is `control_period` s (0: every step).
std::uint64_t RecordedSamples(const Scenario& scenario, double control_period);
// The same for a prepared run, with the period of its built controller.
std::uint64_t RecordedSamples(const PreparedRun& run);

// "200,000,001": digits grouped by thousands, for messages.
std::string GroupedNumber(std::uint64_t value);

// Throws ApiError 400 "over_budget" when `run` would record more than `max_samples`
// (0 = no limit). `at` prefixes the field pointer (e.g. "/members/3" for a batch member).
void CheckSampleBudget(const PreparedRun& run, std::uint64_t max_samples, const std::string& at = "");
// The same for a count of samples (RecordedSamples) worked out before.
void CheckSampleBudget(std::uint64_t samples, std::uint64_t max_samples, const std::string& at = "");

}  // namespace wmrlab
