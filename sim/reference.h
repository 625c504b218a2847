#pragma once
// Reference trajectories: each gives pose, velocity and acceleration feedforward at any time.

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/types.h"

namespace wmrlab {

class Reference {
 public:
  virtual ~Reference() = default;
  virtual std::string type() const = 0;
  virtual ReferencePoint At(double t) const = 0;
};

}  // namespace wmrlab
