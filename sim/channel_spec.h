#pragma once
// One recorded channel as its owner declares it: the name, the SI unit and, where the name and
// unit do not say it all, what the value means. Plants declare their channels with it
// (sim/plant.h's DeclaredPlant), controllers their diagnostics (sim/controller.h), and the
// simulation lays out its samples from these declarations (sim/simulator.h), so a name and its
// unit are written in one place and cannot drift apart.
//
// Unit spelling, as the channel table uses it: "m", "rad", "s", "m/s", "rad/s", "m/s²",
// "rad/s²", "N", "N·m", "V", "kg", "kg·m²", "µs", "1" for a dimensionless value, a flag or an
// enumerated code (the description then names the codes).

#include <string>

namespace wmrlab {

struct ChannelSpec {
  std::string name;
  std::string unit;
  std::string description = {};
};

}  // namespace wmrlab
