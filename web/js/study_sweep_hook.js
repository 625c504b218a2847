// "Sweep this field": a small button beside every numeric input of the run form (the inputs
// param_form.js marks with data-number and data-pointer) that opens the Sweeps & tuning tab with that field
// prefilled. Added from outside the form by watching it, so the form itself needs no change:
// whenever the form is redrawn (another preset, another controller type) the buttons return.
// The button names its field in data-sweep-pointer, not data-pointer: the form's issue marking
// (and the tests) look up inputs by data-pointer.

import { element } from './param_form.js';

// Not offered: the seed has the sweep's own seeds control; pacing and recording are not physics.
const SKIPPED = new Set(['/seed', '/realtime_factor', '/record/rate']);

export function installSweepButtons(form, onSweep) {
  const decorate = () => {
    for (const input of form.querySelectorAll('input[data-number="true"][data-pointer]')) {
      const pointer = input.dataset.pointer;
      if (SKIPPED.has(pointer) || input.dataset.sweepButton) continue;
      input.dataset.sweepButton = 'true';
      const button = element('button', { type: 'button', class: 'sweep-field-button', 'data-sweep-pointer': pointer, title: `sweep ${pointer} (opens the Sweeps & tuning tab)`, 'aria-label': `sweep ${pointer}`, text: '⇶' });
      button.addEventListener('click', (event) => {
        event.preventDefault();
        const value = Number(input.value);
        onSweep(pointer, Number.isFinite(value) ? value : 0);
      });
      input.after(button);
    }
  };
  new MutationObserver(decorate).observe(form, { childList: true, subtree: true });
  decorate();
}
