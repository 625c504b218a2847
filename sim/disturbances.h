#pragma once
// The built-in disturbances (listed in sim/disturbance_catalog.cc).
//
// Each is a scalar signal s(t) routed into one field of PlantDisturbance:
//   target "torque"    -> τ_d [right, left] wheel torques [N·m]   (2 channels)
//   target "pose_rate" -> additive [ẋ, ẏ, θ̇] [m/s, m/s, rad/s]    (3 channels, kinematic plants)
//   target "slip"      -> [ċ_R, ċ_L, η̇] slip velocities [m/s]      (3 channels, paper 004)
//   target "force"     -> [F_x, F_y, F_z] on an end effector [N]  (3 channels, paper 003's wmm)
// either on one `channel` or, with `weights`, on every channel scaled by its weight.
// Signals:
//   sine      offset + amplitude · sin(frequency · t + phase)
//   step      before for t < time, after for t ≥ time
//   constant  value
//   gaussian  mean + std · N(0, 1), a fresh draw every `hold` seconds (sample and hold): the draw
//             for [k·hold, (k+1)·hold) is NoiseStream(seed, GaussianDisturbanceStream(index,
//             channel)).Gaussian(k), so the signal is a pure function of t (RK4 stages, replays)
//             and each channel and each list entry draws its own independent stream.
//   random-walk  a seeded random walk with knots every `hold` s, linear in between (continuous),
//             optionally clamped to ±limit (paper 004's slowly varying slip)
//   paper000-torque  τ_d = scale · [sin(t/20), 2 sin(t/20)] on [right, left] (paper 000, Sect. 4)
// All are deterministic for a seed; only `gaussian` and `random-walk` depend on it.

#include <cstdint>

#include "sim/catalog.h"

namespace wmrlab {

// The noise stream of a gaussian disturbance: list position `index` in the scenario and
// channel `channel`. Offset far from small stream numbers so it cannot meet the sensor noise.
inline std::uint64_t GaussianDisturbanceStream(int index, int channel) {
  return 0xD15700000000ULL + static_cast<std::uint64_t>(index) * 16U + static_cast<std::uint64_t>(channel);
}

// The entries of the disturbance catalog (sim/disturbance_catalog.cc), one per signal above.
DisturbanceCatalog::Entry SineDisturbanceEntry();
DisturbanceCatalog::Entry StepDisturbanceEntry();
DisturbanceCatalog::Entry ConstantDisturbanceEntry();
DisturbanceCatalog::Entry GaussianDisturbanceEntry();
DisturbanceCatalog::Entry RandomWalkDisturbanceEntry();
DisturbanceCatalog::Entry Paper000TorqueDisturbanceEntry();

}  // namespace wmrlab
