// Observers that estimate the pose (paper 002's output-feedback backstepping records x_hat,
// y_hat, theta_hat): the estimate's trail and a ghost robot at the estimated pose, so the
// observer's error is visible against the true trail.
import { registerScene, recordsAll } from '../scene_hooks.js';

const NAMES = ['x_hat', 'y_hat', 'theta_hat'];

registerScene({
  name: 'estimated-pose',
  applies: (scenario, channels) => recordsAll(channels, NAMES),
  scene(data, n) {
    const i = n - 1;
    const paths = [{ label: 'estimated pose', color: '#e377c2', width: 1.5, dash: [2, 3], x: data.x_hat, y: data.y_hat, count: n }];
    const robots = [];
    if (i >= 0 && Number.isFinite(data.x_hat[i]) && Number.isFinite(data.y_hat[i]))
      robots.push({ x: data.x_hat[i], y: data.y_hat[i], theta: data.theta_hat[i] ?? 0, color: '#e377c2', ghost: true, label: 'estimated pose' });
    return { paths, robots };
  },
});
