// Plant- and controller-specific additions to the run view, registered by the modules in
// web/js/scenes/ (imported once by web/js/scenes/index.js). The run view stays generic: it asks
// every hook that applies to the open run for
//   charts(channels, scenario) -> [{key, title, series: [{channel, label?, scale?: 'left'|'right',
//                                   color?, dash?}], left: {label}, right?: {label}}]
//                                 declared charts, drawn before the generic channel groups (their
//                                 channels are then left out of those groups);
//   scene(data, n, scenario)   -> {paths: [...], robots: [...]} added to the top view, where
//                                 data is {channel: values[]} and n the number of samples shown
//                                 (TopView's path and robot shapes, see canvas_view.js);
//   panel                      -> {create(container, scenario), update(data, n), destroy()}
//                                 an extra view of its own beside the top view (e.g. a side view).
//   inputLabels(scenario, inputs) -> ['τ_R', ...] names of the inputs u0, u1, ... for the
//                                 "Control inputs" chart (their units come from the channel table).
// A hook: {name, applies(scenario, channels) -> bool, charts?, scene?, panel?}.

const hooks = [];

export function registerScene(hook) {
  if (!hook || typeof hook.name !== 'string' || typeof hook.applies !== 'function') throw new Error('registerScene: a hook needs a name and applies()');
  if (hooks.some((h) => h.name === hook.name)) throw new Error(`registerScene: ${hook.name} is registered twice`);
  hooks.push(hook);
}

export function scenesFor(scenario, channels) {
  return hooks.filter((hook) => {
    try {
      return hook.applies(scenario || {}, channels || []);
    } catch {
      return false;
    }
  });
}

// True when every named channel is recorded.
export function recordsAll(channels, names) {
  return names.every((name) => channels.includes(name));
}
