#pragma once
// `heading` — a proportional heading controller, the worked example of
// docs/adding-a-controller.md:
//   v = v_r
//   ω = k · wrap(θ_r − θ)
// It turns the robot towards the reference's heading and drives at the reference's speed. It
// does not correct position (a cross-track offset stays), which makes it the smallest complete
// law: use kanayama to track a path.
//
// Inputs: the observed heading and the ReferencePoint (θ_r, v_r).
// Output: command [v (m/s), ω (rad/s)] — the input of the `unicycle` and `velcmd` plants (its
// catalog entry declares them; the catalog refuses the others).
// Parameters:
//   k [1/s]  > 0, tunable, default 2
//   period [s]  control period, default 0.01 (0 = every integration step)
// Diagnostics: heading_error = wrap(θ_r − θ) [rad].

#include "controllers/controller_catalog.h"

namespace wmrlab {

// `heading` in the controller catalog (controllers/controller_catalog.cc).
ControllerCatalog::Entry HeadingEntry();

}  // namespace wmrlab
