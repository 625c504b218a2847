#include "sim/sample_recorder.h"

#include <algorithm>
#include <cmath>

namespace wmrlab {

void SampleRecorder::OnStart(const ChannelLayout& layout) {
  layout_ = layout;
  width_ = layout.names.size();
  values_.clear();
  times_.clear();
  sequence_.clear();
  events_.clear();
  outcome_.reset();
}

void SampleRecorder::OnSample(const Sample& sample) {
  times_.push_back(sample.t);
  sequence_.push_back(sample.seq);
  // A sample always carries one value per layout channel; pad or cut defensively so rows stay
  // aligned even if a producer broke that promise.
  const std::size_t n = std::min(width_, sample.values.size());
  values_.insert(values_.end(), sample.values.begin(), sample.values.begin() + static_cast<std::ptrdiff_t>(n));
  values_.resize(times_.size() * width_, std::nan(""));
}

std::span<const double> SampleRecorder::row(std::size_t index) const {
  return std::span<const double>(values_).subspan(index * width_, width_);
}

std::vector<double> SampleRecorder::Column(const std::string& name) const {
  std::vector<double> column;
  const int index = layout_.IndexOf(name);
  if (index < 0) return column;
  column.reserve(size());
  for (std::size_t r = 0; r < size(); ++r) column.push_back(values_[r * width_ + static_cast<std::size_t>(index)]);
  return column;
}

}  // namespace wmrlab
