#pragma once
// A stored, finished one-robot run for the foxglove tests (MCAP export, replay).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/storage/store.h"

namespace wmrlab {

// A finished one-robot run of `samples` samples (t = i * 0.01, the robot on the unit circle),
// chunked as the StoreWriter chunks.
inline std::int64_t StoreCircleRun(Store& store, std::size_t samples) {
  const nlohmann::json scenario = {
      {"plant", {{"type", "unicycle"}, {"params", nlohmann::json::object()}}},
      {"reference", {{"type", "circle"}, {"params", {{"center", {0.0, 0.0}}, {"radius", 1.0}, {"rate", 0.5}, {"phase", 0.0}}}}},
      {"controller", {{"type", "kanayama"}, {"params", nlohmann::json::object()}}},
      {"duration", static_cast<double>(samples) * 0.01}};
  const std::int64_t id = store.CreateRun(NewRun{"circle", std::nullopt, "kanayama", scenario, "test-1"}, nlohmann::json{{"seed", 1}});
  const std::vector<std::string> names = {"t", "x", "y", "theta", "x_ref", "y_ref", "theta_ref", "x_e"};
  auto tx = store.BeginWrite();
  tx->MarkRunning(id, names, UnixMillisNow(), {"s", "m", "m", "rad", "m", "m", "rad", "m"});
  std::vector<std::vector<double>> columns(names.size());
  std::int64_t chunk = 0;
  for (std::size_t first = 0; first < samples; first += kSamplesPerChunk, ++chunk) {
    const std::size_t count = std::min(kSamplesPerChunk, samples - first);
    for (auto& column : columns) column.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
      const double t = static_cast<double>(first + i) * 0.01;
      const std::vector<double> row = {t, std::cos(t), std::sin(t), t + 1.5707963, std::cos(t), std::sin(t), t + 1.5707963, 1e-3 * t};
      for (std::size_t c = 0; c < row.size(); ++c) columns[c][i] = row[c];
    }
    tx->PutChunk(id, ChunkData{chunk, static_cast<std::int64_t>(first), columns});
  }
  tx->SetSampleCount(id, static_cast<std::int64_t>(samples), 0);
  tx->Finish(id, "finished", "done", static_cast<double>(samples) * 0.01, 10, 0.5, nlohmann::json{{"rms", 0.25}}, UnixMillisNow());
  tx->Commit();
  return id;
}

}  // namespace wmrlab
