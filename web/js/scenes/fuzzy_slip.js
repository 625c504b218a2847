// Paper 004's adaptive fuzzy controllers (fuzzy-t1, fuzzy-it2): the wheel slip that acts on the
// robot (the truth the controller records from its true_disturbances, never reads), the inner
// loop's wheel-speed tracking, the position error with the singular-band switch, and the fuzzy
// weights' evolution per loop (norm of each output's weight vector, and the weight of the
// zero-error rule).
import { registerScene, recordsAll } from '../scene_hooks.js';

const WEIGHTS = ['weight_norm_position_right', 'weight_norm_velocity_right'];
const RIGHT = '#1f77b4';
const LEFT = '#d62728';
const LATERAL = '#2ca02c';

function weightChart(loop, title) {
  return {
    key: `fuzzy_weights_${loop}`,
    title,
    series: [
      { channel: `weight_norm_${loop}_right`, label: `|φ| right`, scale: 'left', color: RIGHT },
      { channel: `weight_norm_${loop}_left`, label: `|φ| left`, scale: 'left', color: LEFT },
      { channel: `weight_centre_${loop}_right`, label: 'φ centre rule, right', scale: 'right', color: RIGHT, dash: [4, 3] },
      { channel: `weight_centre_${loop}_left`, label: 'φ centre rule, left', scale: 'right', color: LEFT, dash: [4, 3] },
    ],
    left: { label: '|φ|' },
    right: { label: 'φ (zero-error rule)' },
  };
}

registerScene({
  name: 'fuzzy-slip',
  applies: (scenario, channels) => recordsAll(channels, WEIGHTS),
  charts: () => [
    {
      key: 'fuzzy_slip',
      title: 'wheel slip acting on the robot (unknown to the controller) [m/s]',
      series: [
        { channel: 'slip_right', label: 'ċ_R (right)', scale: 'left', color: RIGHT },
        { channel: 'slip_left', label: 'ċ_L (left)', scale: 'left', color: LEFT },
        { channel: 'slip_lateral', label: 'η̇ (lateral)', scale: 'left', color: LATERAL },
      ],
      left: { label: 'm/s' },
    },
    {
      key: 'fuzzy_wheel_speed',
      title: 'velocity loop: wheel speeds and their references [rad/s]',
      series: [
        { channel: 'wheel_speed_ref_right', label: 'reference right', scale: 'left', color: RIGHT, dash: [5, 4] },
        { channel: 'wheel_speed_right', label: 'φ̇_R', scale: 'left', color: RIGHT },
        { channel: 'wheel_speed_ref_left', label: 'reference left', scale: 'left', color: LEFT, dash: [5, 4] },
        { channel: 'wheel_speed_left', label: 'φ̇_L', scale: 'left', color: LEFT },
      ],
      left: { label: 'rad/s' },
    },
    {
      key: 'fuzzy_position_error',
      title: 'position loop: e_p in the robot frame, and the singular-band switch (eq. 11)',
      series: [
        { channel: 'e_p1', label: 'e_p1', scale: 'left', color: RIGHT },
        { channel: 'e_p2', label: 'e_p2', scale: 'left', color: LEFT },
        { channel: 'singular_band', label: 'in band', scale: 'right', color: '#7f7f7f', dash: [2, 2] },
      ],
      left: { label: 'm' },
      right: { label: 'band (0/1)' },
    },
    weightChart('position', 'fuzzy weights, position loop'),
    weightChart('velocity', 'fuzzy weights, velocity loop'),
  ],
});
