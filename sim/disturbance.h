#pragma once
// Disturbances: deterministic functions of time (and of the seed, for noise), added into the
// PlantDisturbance the plant reads. Pure functions of t, so RK4 can evaluate them at its stages.

#include <string>

#include "sim/types.h"

namespace wmrlab {

class Disturbance {
 public:
  virtual ~Disturbance() = default;
  virtual std::string type() const = 0;
  // Adds this disturbance's contribution at time t.
  virtual void AddTo(double t, PlantDisturbance& out) const = 0;
};

}  // namespace wmrlab
