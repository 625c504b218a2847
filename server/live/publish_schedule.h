#pragma once
// When a viewer's next frame is due: slots on a fixed grid start + k * period, so that the
// rate asked for is the rate delivered. Frames can only go out when a sample arrives, and
// samples arrive at their own pace and with jitter; scheduling each frame at `now + period`
// added that lateness to every period (asked 50 Hz, got 34.5 Hz). Here a late frame does not
// move the grid. A sample up to a quarter period before its slot counts as on time (with
// samples as frequent as the slots, jitter would otherwise miss every other one), and slots
// missed entirely (a stalled simulation) are skipped, not sent in a burst: after a frame, the
// next slot is one that `now` has not yet reached, even counting that early tolerance.

#include <chrono>

namespace wmrlab {

class PublishSchedule {
 public:
  using Clock = std::chrono::steady_clock;

  PublishSchedule(Clock::duration period, Clock::time_point start) : period_(period), next_(start) {}

  // True when a frame is due at `now`; then the schedule moves to the next slot ahead of `now`.
  bool Due(Clock::time_point now) {
    if (period_ <= Clock::duration::zero()) return true;
    if (now < next_ - tolerance()) return false;
    next_ += period_;
    if (next_ - tolerance() <= now) {
      // Missed slots: jump over them in one step.
      const auto missed = (now - (next_ - tolerance())) / period_ + 1;
      next_ += missed * period_;
    }
    return true;
  }

  // A new rate: the grid restarts at `now` (the next frame is due at once).
  void Restart(Clock::duration period, Clock::time_point now) {
    period_ = period;
    next_ = now;
  }

  Clock::duration period() const { return period_; }
  Clock::time_point next() const { return next_; }
  // The earliest time Due() can be true.
  Clock::time_point earliest() const { return next_ - tolerance(); }

 private:
  Clock::duration tolerance() const { return period_ / 4; }

  Clock::duration period_;
  Clock::time_point next_;
};

}  // namespace wmrlab
