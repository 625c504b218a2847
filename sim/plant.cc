#include "sim/plant.h"

#include <cmath>

namespace wmrlab {

bool StateFiniteAndBounded(const Eigen::VectorXd& x, double position_bound) {
  for (Eigen::Index i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i])) return false;
  return x.size() < 2 || (std::fabs(x[0]) < position_bound && std::fabs(x[1]) < position_bound);
}

const std::vector<std::string>& Plant::tracking_error_names() const {
  static const std::vector<std::string> none;
  return none;
}

const std::vector<std::string>& Plant::tracking_reference_names() const {
  static const std::vector<std::string> none;
  return none;
}

bool Plant::WithinBounds(const Eigen::VectorXd& x) const { return StateFiniteAndBounded(x, 1e4); }

}  // namespace wmrlab
