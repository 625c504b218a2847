#pragma once
// How a run ended. Every run ends with exactly one status, a message and the time it ended.

#include <string>

namespace wmrlab {

enum class RunStatus {
  kFinished,          // reached its duration
  kStopped,           // a stop was requested
  kDiverged,          // state non-finite or out of the plant's bounds
  kControllerFailed,  // the controller reported it cannot go on
  kInterrupted,       // the server went down while it ran (set by the server, never the loop)
  kStorageFull,       // the store could not write its samples (disk full, or the store at its size
                      // cap): it was stopped; its record counts only the samples stored (server)
  kTimeout,           // ran longer than the server's wall-clock limit per run (server)
  kControllerTimeout,  // an external controller did not answer within its deadline (controllers/external)
};

inline const char* ToString(RunStatus status) {
  switch (status) {
    case RunStatus::kFinished: return "finished";
    case RunStatus::kStopped: return "stopped";
    case RunStatus::kDiverged: return "diverged";
    case RunStatus::kControllerFailed: return "controller_failed";
    case RunStatus::kInterrupted: return "interrupted";
    case RunStatus::kStorageFull: return "storage_full";
    case RunStatus::kTimeout: return "timeout";
    case RunStatus::kControllerTimeout: return "controller_timeout";
  }
  return "unknown";
}

}  // namespace wmrlab
