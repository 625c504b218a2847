// A time chart of many compared runs: charts.js's TimeChart without uPlot's own legend (100
// rows would swallow the plot; the compare view's legend list replaces it), with one run
// highlighted on request (the others faded), and optional filled bands between two series
// (the tolerance band of the difference-to-baseline plot).

import { TimeChart } from './charts.js';

const FADED_ALPHA = 0.12;

export class CompareChart extends TimeChart {
  // spec: TimeChart's, plus bands?: [{series: [upperIndex, lowerIndex], fill}] (0-based series
  // indices of spec.series).
  options() {
    const options = super.options();
    options.legend = { show: false };
    options.focus = { alpha: FADED_ALPHA };
    if (this.spec.bands) options.bands = this.spec.bands.map((b) => ({ series: b.series.map((i) => i + 1), fill: b.fill }));
    return options;
  }

  // Highlights spec.series[index] (null: none); the others are drawn faint.
  highlight(index) {
    this.plot.setSeries(index === null || index === undefined || index < 0 ? null : index + 1, { focus: true });
    this.container.dataset.highlighted = index === null || index === undefined ? '' : String(index);
  }
}
