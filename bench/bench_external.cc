// External-controller benchmark (controllers/external), ending with one JSON line of the figures:
//
//   round trip  per control tick of kanayama-circle (2000 ticks) with the controller in another
//               process over the stdio transport: from the step written to the command read
//               (pipe both ways, the controller's parse, law and answer), median and p99 over
//               every tick of every run
//   rtf         kanayama-circle's real-time factor (20 simulated s / wall s, median of the runs)
//               with the built-in kanayama and with the external controller
//
// Usage: bench_external [runs (default 5)] [controller command line (default: the C++ fake
// controller of the tests, build/fake_external_controller kanayama)]. Any command speaking the
// protocol with Kanayama's hello (k1, k2, k3) works, e.g. a Python one:
//   bench_external 3 "python3 -m wmrlab.serve_controller examples.kanayama:KanayamaLaw"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/assembly/simulation_builder.h"
#include "controllers/external/child_process_link.h"
#include "controllers/external/external_controller.h"
#include "sim/simulator.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace {

using namespace wmrlab;
using Clock = std::chrono::steady_clock;

// A link that times each step from its send to the answer received.
class TimedLink final : public ControllerLink {
 public:
  TimedLink(std::unique_ptr<ControllerLink> inner, std::vector<double>& round_trips_us)
      : inner_(std::move(inner)), round_trips_us_(round_trips_us) {}
  bool Send(std::string_view message, Clock::time_point deadline) override {
    sent_ = Clock::now();
    return inner_->Send(message, deadline);
  }
  Received Receive(std::string& message, Clock::time_point deadline, const std::atomic<bool>& cancel) override {
    const Received received = inner_->Receive(message, deadline, cancel);
    if (received == Received::kMessage && sent_ != Clock::time_point{}) {
      round_trips_us_.push_back(std::chrono::duration<double, std::micro>(Clock::now() - sent_).count());
    }
    return received;
  }
  void Close() override { inner_->Close(); }
  std::string closed_reason() const override { return inner_->closed_reason(); }
  std::string log() const override { return inner_->log(); }
  std::string description() const override { return inner_->description(); }

 private:
  std::unique_ptr<ControllerLink> inner_;
  std::vector<double>& round_trips_us_;
  Clock::time_point sent_{};
};

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const auto index = static_cast<std::size_t>(p * static_cast<double>(values.size() - 1) + 0.5);
  return values[std::min(index, values.size() - 1)];
}

nlohmann::json Preset() {
  std::ifstream file(std::string(WMRLAB_SOURCE_DIR) + "/presets/kanayama-circle.json");
  return nlohmann::json::parse(file);
}

// Wall seconds of one run; the external one records its round trips.
double RunOnce(const nlohmann::json& scenario, const std::string& command, std::vector<double>* round_trips,
               std::string& status) {
  PreparedRun prepared = PrepareRun(scenario);
  if (ExternalController* external = ExternalControllerOf(*prepared.simulation)) {
    external->Bind({[command, round_trips] {
                      return std::make_unique<TimedLink>(std::make_unique<ChildProcessLink>(command), *round_trips);
                    },
                    0, prepared.canonical, command});
  }
  const RunOutcome outcome = prepared.simulation->Run({});
  status = ToString(outcome.status);
  if (outcome.status != RunStatus::kFinished) std::fprintf(stderr, "run ended %s: %s\n", status.c_str(), outcome.message.c_str());
  return outcome.wall_seconds;
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
  const std::string command = argc > 2 ? argv[2] : std::string(WMRLAB_SOURCE_DIR) + "/build/fake_external_controller kanayama";
  const nlohmann::json built_in = Preset();
  nlohmann::json external = built_in;
  external["controller"] = {{"type", "external"},
                            {"params", {{"period", 0.01}, {"parameters", {{"k1", 1.0}, {"k2", 4.0}, {"k3", 2.0}}}}}};
  const double simulated = built_in.at("duration").get<double>();

  std::vector<double> built_in_rtf, external_rtf, round_trips;
  std::string status;
  for (int i = 0; i < runs; ++i) built_in_rtf.push_back(simulated / RunOnce(built_in, "", nullptr, status));
  for (int i = 0; i < runs; ++i) {
    const double wall = RunOnce(external, command, &round_trips, status);
    if (status != "finished") return 1;
    external_rtf.push_back(simulated / wall);
  }
  // The first answer (to the first step) includes the controller's warm-up; it stays in: it is one of 2000.
  const double median = Percentile(round_trips, 0.5), p99 = Percentile(round_trips, 0.99);
  std::printf("controller: %s\n", command.c_str());
  std::printf("round trip per tick (stdio, %zu ticks): median %.1f us, p99 %.1f us\n", round_trips.size(), median, p99);
  std::printf("kanayama-circle real-time factor (median of %d): built-in %.0f, external %.0f\n", runs,
              Percentile(built_in_rtf, 0.5), Percentile(external_rtf, 0.5));
  const nlohmann::json figures = {{"bench", "external"},
                                  {"transport", "stdio"},
                                  {"controller", command},
                                  {"ticks", round_trips.size()},
                                  {"round_trip_us_median", median},
                                  {"round_trip_us_p99", p99},
                                  {"rtf_built_in_median", Percentile(built_in_rtf, 0.5)},
                                  {"rtf_external_median", Percentile(external_rtf, 0.5)}};
  std::printf("%s\n", figures.dump().c_str());
  return 0;
}
