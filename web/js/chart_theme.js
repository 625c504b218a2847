// The page's colour theme: light or dark, from the system (prefers-color-scheme) until the user
// picks one with the toggle in the top bar (kept in localStorage). The theme is the
// data-theme attribute of <html>, which web/style.css reads; charts ask chartColors() for the
// colours uPlot draws with and are rebuilt when the theme changes (onThemeChange).

const KEY = 'wmrlab-theme';
const listeners = new Set();
const systemDark = typeof window.matchMedia === 'function' ? window.matchMedia('(prefers-color-scheme: dark)') : null;

function stored() {
  try {
    const value = window.localStorage.getItem(KEY);
    return value === 'dark' || value === 'light' ? value : null;
  } catch {
    return null;
  }
}

export function currentTheme() {
  return stored() || (systemDark && systemDark.matches ? 'dark' : 'light');
}

function apply() {
  const theme = currentTheme();
  document.documentElement.dataset.theme = theme;
  for (const listener of listeners) listener(theme);
}

export function setTheme(theme) {
  try {
    window.localStorage.setItem(KEY, theme);
  } catch {
    // private mode: the choice lasts for this page only
  }
  document.documentElement.dataset.theme = theme;
  for (const listener of listeners) listener(theme);
}

// Calls `listener(theme)` on every change; returns the function that stops it.
export function onThemeChange(listener) {
  listeners.add(listener);
  return () => listeners.delete(listener);
}

export function chartColors() {
  return currentTheme() === 'dark'
    ? { text: '#c9d1dc', grid: '#2b3340', ticks: '#46505f', cursor: '#f0c040', background: '#161b22' }
    : { text: '#1d2430', grid: '#eef1f5', ticks: '#d0d6df', cursor: '#6a3d9a', background: '#ffffff' };
}

// The toggle (a button in the top bar, before the server status).
export function installThemeToggle(bar) {
  if (!bar || document.getElementById('theme-toggle')) return;
  const button = document.createElement('button');
  button.type = 'button';
  button.id = 'theme-toggle';
  button.className = 'theme-toggle';
  const label = () => {
    const dark = currentTheme() === 'dark';
    button.textContent = dark ? '☀ light' : '☾ dark';
    button.title = dark ? 'switch to the light theme' : 'switch to the dark theme';
  };
  button.addEventListener('click', () => {
    setTheme(currentTheme() === 'dark' ? 'light' : 'dark');
    label();
  });
  onThemeChange(label);
  label();
  const status = bar.querySelector('.server-status');
  bar.insertBefore(button, status || null);
}

if (systemDark && typeof systemDark.addEventListener === 'function') systemDark.addEventListener('change', () => { if (!stored()) apply(); });
document.documentElement.dataset.theme = currentTheme();
