// Look-ahead output feedback linearization (paper 000's ARFL family records look_ahead_x/y):
// the controlled point ahead of the axle, its trail and where it is now.
import { registerScene, recordsAll } from '../scene_hooks.js';

const NAMES = ['look_ahead_x', 'look_ahead_y'];

registerScene({
  name: 'look-ahead-point',
  applies: (scenario, channels) => recordsAll(channels, NAMES),
  scene(data, n) {
    const i = n - 1;
    const paths = [{ label: 'look-ahead point', color: '#ff7f0e', width: 1, dash: [1, 3], x: data.look_ahead_x, y: data.look_ahead_y, count: n }];
    const robots = [];
    if (i >= 0 && Number.isFinite(data.look_ahead_x[i]))
      robots.push({ x: data.look_ahead_x[i], y: data.look_ahead_y[i], point: true, color: '#ff7f0e', label: 'look-ahead point' });
    return { paths, robots };
  },
});
