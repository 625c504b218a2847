#pragma once
// The bounded send queue of one WebSocket viewer. A viewer that reads slower than frames come
// loses its oldest waiting frames (counted), never stalls the sender, and never holds more than
// `capacity` frames. The frame at the front may be in flight (being written to the socket); it
// is never dropped, since Beast still reads its buffer. A frame is text unless pushed as binary
// (the Foxglove endpoint's Message Data frames); the kind travels with it through the queue.

#include <cstdint>
#include <deque>
#include <memory>
#include <string>

namespace wmrlab {

using Frame = std::shared_ptr<const std::string>;  // shared: one serialisation, many viewers

class BoundedFrameQueue {
 public:
  // capacity >= 2: one frame in flight plus at least one waiting.
  explicit BoundedFrameQueue(std::size_t capacity) : capacity_(capacity < 2 ? 2 : capacity) {}

  // Appends; when full, first drops the oldest frame not in flight. Returns true if one was dropped.
  bool Push(Frame frame, bool binary = false) {
    bool dropped = false;
    if (frames_.size() >= capacity_) {
      frames_.erase(frames_.begin() + (in_flight_ ? 1 : 0));
      ++dropped_;
      dropped = true;
    }
    frames_.push_back(Queued{std::move(frame), binary});
    return dropped;
  }

  bool empty() const { return frames_.empty(); }
  std::size_t size() const { return frames_.size(); }
  std::size_t capacity() const { return capacity_; }
  std::uint64_t dropped() const { return dropped_; }
  bool in_flight() const { return in_flight_; }

  // Marks the front frame as being written and returns it. Requires !empty() && !in_flight().
  const Frame& BeginWrite() {
    in_flight_ = true;
    return frames_.front().bytes;
  }
  // Whether the frame BeginWrite returned goes out as a binary frame.
  bool front_is_binary() const { return !frames_.empty() && frames_.front().binary; }
  // The front frame was written (or failed): remove it.
  void EndWrite() {
    in_flight_ = false;
    frames_.pop_front();
  }
  void Clear() {
    // Keep the frame in flight: its buffer is in use until the write completes.
    while (frames_.size() > (in_flight_ ? 1u : 0u)) frames_.pop_back();
  }

 private:
  struct Queued {
    Frame bytes;
    bool binary = false;
  };
  std::size_t capacity_;
  std::deque<Queued> frames_;
  bool in_flight_ = false;
  std::uint64_t dropped_ = 0;
};

}  // namespace wmrlab
