// The controller catalog: one line per controller. A new controller adds its entry here (and
// the #include of its header); everything else lives in its own file pair.
#include "controllers/controller_catalog.h"

#include "controllers/backstepping_observer_controller.h"
#include "controllers/cascade_controller.h"
#include "controllers/computed_torque_controller.h"
#include "controllers/external/external_controller.h"
#include "controllers/feedback_linearization_controller.h"
#include "controllers/formation_dmpc_controller.h"
#include "controllers/fuzzy_slip_controller.h"
#include "controllers/heading_controller.h"
#include "controllers/kanayama_controller.h"
#include "controllers/open_loop_controller.h"
#include "controllers/rmpc_controller.h"
#include "controllers/two_time_scale_controller.h"
#include "controllers/wmm_impedance_controller.h"
#include "controllers/wmm_pid_controller.h"
#include "controllers/wmm_sliding_mode_controller.h"

namespace wmrlab {

const ControllerCatalog& Controllers() {
  static const ControllerCatalog catalog({
      KanayamaEntry(),
      RmpcEntry(),
      ComputedTorqueEntry(),
      OpenLoopEntry(),
      CascadeEntry(),
      FlEntry(),
      AdaptiveFlEntry(),
      ArflPidEntry(),
      TwoTimeScaleEntry(),
      BacksteppingObserverEntry(),
      FormationDmpcEntry(),
      FuzzyT1Entry(),
      FuzzyIt2Entry(),
      WmmPidEntry(),
      WmmSlidingModeEntry(),
      WmmImpedanceEntry(),
      HeadingEntry(),
      ExternalEntry(),
  });
  return catalog;
}

}  // namespace wmrlab
