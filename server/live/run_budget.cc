#include "server/live/run_budget.h"

#include <algorithm>
#include <cmath>

#include "server/common/json_response.h"

namespace wmrlab {
namespace {

std::uint64_t StepsOf(double seconds, double dt) {
  return static_cast<std::uint64_t>(std::max<long long>(0, std::llround(seconds / dt)));
}

}  // namespace

std::uint64_t RecordedSamples(std::uint64_t total_steps, std::uint64_t record_every) {
  record_every = std::max<std::uint64_t>(record_every, 1);
  // Steps 0, e, 2e, ... <= N, plus step N itself when it is not a multiple of e.
  return total_steps / record_every + 1 + (total_steps % record_every != 0 ? 1 : 0);
}

std::uint64_t RecordedSamples(const Scenario& scenario, double period) {
  const double dt = scenario.dt;
  if (!(dt > 0) || !std::isfinite(scenario.duration)) return 0;
  const std::uint64_t total_steps = StepsOf(scenario.duration, dt);
  std::uint64_t record_every = 1;
  if (scenario.record.rate > 0) {
    record_every = std::max<std::uint64_t>(1, StepsOf(1.0 / scenario.record.rate, dt));
  } else {
    record_every = period <= 0 ? 1 : std::max<std::uint64_t>(1, StepsOf(period, dt));
  }
  return RecordedSamples(total_steps, record_every);
}

std::uint64_t RecordedSamples(const PreparedRun& run) {
  return RecordedSamples(run.scenario, run.simulation ? run.simulation->controller().period() : 0.0);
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

void CheckSampleBudget(const PreparedRun& run, std::uint64_t max_samples, const std::string& at) {
  if (max_samples > 0) CheckSampleBudget(RecordedSamples(run), max_samples, at);
}

void CheckSampleBudget(std::uint64_t samples, std::uint64_t max_samples, const std::string& at) {
  if (max_samples == 0) return;
  if (samples <= max_samples) return;
  // The duration multiplies every other factor, and shortening it never changes what a sample
  // means; the hint names the other knobs.
  throw ApiError(http::status::bad_request, "over_budget",
                 "the run would record " + GroupedNumber(samples) + " samples; the limit is " +
                     GroupedNumber(max_samples) + " (--max-samples-per-run)",
                 at + "/duration",
                 "shorten /duration, or record less often with /record/rate (Hz) or a longer control period");
}

}  // namespace wmrlab
