// Every scene module registers itself on import (see ../scene_hooks.js); add new ones here.
import './estimated_pose.js';
import './look_ahead.js';
import './group.js';
import './fuzzy_slip.js';
import './wmm.js';
