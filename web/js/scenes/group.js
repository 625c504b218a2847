// Robot groups (plant `group`, paper 001's formations): every follower's trail and body in its
// own colour (the lead robot is the run view's own "robot"), each follower's slot as a ghost of
// the same colour (its leader's pose moved by L at ψ + θ_leader, from the scenario's robots), and
// two charts: every follower's formation error and the smallest distance between robots.
import { registerScene } from '../scene_hooks.js';

const COLORS = ['#d62728', '#2ca02c', '#9467bd', '#8c564b', '#e377c2', '#17becf', '#bcbd22', '#ff7f0e', '#7f7f7f'];

const color = (k) => COLORS[(k - 1) % COLORS.length];

// Followers 1..N−1 that the run records, from the r<k>_x channels.
function followers(channels) {
  const found = [];
  for (let k = 1; channels.includes(`r${k}_x`) && channels.includes(`r${k}_y`); k += 1) found.push(k);
  return found;
}

// The scenario's formation links by robot index ({leader, distance, bearing}), where given.
function links(scenario) {
  const robots = scenario && scenario.plant && scenario.plant.params && scenario.plant.params.robots;
  if (!Array.isArray(robots)) return [];
  return robots.map((robot, k) => {
    if (k === 0 || !robot || typeof robot !== 'object') return null;
    const leader = Number.isInteger(robot.leader) ? robot.leader : k - 1;
    const distance = Number(robot.distance ?? 0.5);
    const bearing = Number(robot.bearing ?? (3 * Math.PI) / 2);
    return Number.isFinite(distance) && Number.isFinite(bearing) ? { leader, distance, bearing } : null;
  });
}

const channel = (k, name) => (k === 0 ? name : `r${k}_${name}`);

registerScene({
  name: 'robot-group',
  applies: (scenario, channels) => (scenario && scenario.plant && scenario.plant.type === 'group') || followers(channels).length > 0,

  charts(channels) {
    const errors = channels.filter((c) => /^formation_error_r\d+$/.test(c));
    const specs = [];
    if (errors.length)
      specs.push({
        key: 'formation_error',
        title: 'Formation error of each follower (distance to its slot)',
        series: errors.map((c) => ({ channel: c, label: `${c} [m]`, scale: 'left', color: color(Number(c.slice('formation_error_r'.length))) })),
        left: { label: 'distance to slot [m]' },
      });
    if (channels.includes('min_distance'))
      specs.push({
        key: 'min_distance',
        title: 'Smallest distance between two robots',
        series: [{ channel: 'min_distance', label: 'min_distance [m]', scale: 'left', color: '#0b2942' }],
        left: { label: 'distance [m]' },
      });
    return specs;
  },

  scene(data, n, scenario) {
    const paths = [];
    const robots = [];
    const i = n - 1;
    const formation = links(scenario);
    for (const k of followers(Object.keys(data))) {
      const x = data[channel(k, 'x')], y = data[channel(k, 'y')], theta = data[channel(k, 'theta')] || [];
      paths.push({ label: `robot ${k} trail`, color: color(k), width: 1.5, x, y, count: n });
      if (i < 0 || !Number.isFinite(x[i]) || !Number.isFinite(y[i])) continue;
      robots.push({ x: x[i], y: y[i], theta: theta[i] ?? 0, color: color(k), label: `robot ${k}` });
      const link = formation[k];
      if (!link) continue;
      const lx = data[channel(link.leader, 'x')], ly = data[channel(link.leader, 'y')], lt = data[channel(link.leader, 'theta')];
      if (!lx || !Number.isFinite(lx[i]) || !Number.isFinite(ly[i]) || !Number.isFinite(lt[i])) continue;
      const angle = link.bearing + lt[i];
      robots.push({ x: lx[i] + link.distance * Math.cos(angle), y: ly[i] + link.distance * Math.sin(angle), theta: lt[i], color: color(k), ghost: true, label: `slot of robot ${k}` });
    }
    return { paths, robots };
  },
});
