#pragma once
// A sink that keeps everything a run records in memory: the layout, every sample's values
// (row-major, one row per sample), the events and the outcome. For tests (determinism: compare
// two runs bit for bit), for writers that need the whole run before they can write, and for
// short runs inspected in code.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sim/sink.h"

namespace wmrlab {

class SampleRecorder : public SampleSink {
 public:
  void OnStart(const ChannelLayout& layout) override;
  void OnSample(const Sample& sample) override;
  void OnEvent(const RunEvent& event) override { events_.push_back(event); }
  void OnFinish(const RunOutcome& outcome) override { outcome_ = outcome; }

  const ChannelLayout& layout() const { return layout_; }
  std::size_t size() const { return times_.size(); }
  double time(std::size_t row) const { return times_[row]; }
  std::span<const double> row(std::size_t row) const;
  // Every value of one channel; empty when the layout has no such channel.
  std::vector<double> Column(const std::string& name) const;
  const std::vector<double>& values() const { return values_; }  // row-major
  const std::vector<double>& times() const { return times_; }
  const std::vector<std::uint64_t>& sequence_numbers() const { return sequence_; }
  const std::vector<RunEvent>& events() const { return events_; }
  const std::optional<RunOutcome>& outcome() const { return outcome_; }

 private:
  ChannelLayout layout_;
  std::size_t width_ = 0;
  std::vector<double> values_;
  std::vector<double> times_;
  std::vector<std::uint64_t> sequence_;
  std::vector<RunEvent> events_;
  std::optional<RunOutcome> outcome_;
};

}  // namespace wmrlab
