# %% [markdown]
# # Paper 000, Fig. 2: the tracking error enters the tube
#
# The robust tube MPC of paper 000 (preset `rmpc-kinematic`, docs/papers.md) drives a kinematic
# unicycle onto a reference unicycle. The paper reports that the error enters the tube
# Ω_tube = {|x_e| + |y_e| < 0.0542} and stays there; wmrlab measures the entry at t = 2.1 s
# (the preset's real-time iteration; 2.0 s with solver nlopt, SLSQP).
# This script runs the preset on a wmrlab server, fetches the error channels as numpy arrays
# and finds the entry time. With matplotlib it saves the figure (tube_entry.png); without it
# (or with WMRLAB_NO_PLOT=1) it prints the figures instead.
#
# Run it as a script, or cell by cell (`# %%`) in VS Code / Jupyter:
#     wmrlab serve &                       # the server, on http://127.0.0.1:8080
#     PYTHONPATH=clients/python python3 clients/python/examples/paper000_fig2_tube_entry.py
# WMRLAB_URL points it at another server.

# %%
import os

import numpy as np

import wmrlab

TUBE = 0.0542  # m: the tube radius in |x_e| + |y_e| the paper reports
client = wmrlab.Client(os.environ.get("WMRLAB_URL", "http://127.0.0.1:8080"))

# %% Run the preset (30 s simulated; a second or so of wall time) and fetch the errors.
run = client.run("rmpc-kinematic", name="paper 000 fig. 2")
print(f"run {run.id}: {run.status}, {run.sample_count} samples")
series = run.series(["t", "x_e", "y_e", "theta_e"])
t, x_e, y_e = series["t"], series["x_e"], series["y_e"]
units = run.channel_units

# %% The tube entry: the first time after which |x_e| + |y_e| stays below the tube radius.
error = np.abs(x_e) + np.abs(y_e)
outside = np.nonzero(error >= TUBE)[0]
entry_index = 0 if outside.size == 0 else outside[-1] + 1
if entry_index >= len(t):
    raise SystemExit(f"the error never stays inside the tube (final |x_e| + |y_e| = {error[-1]:.4g} m)")
entry = t[entry_index]
print(f"|x_e| + |y_e| enters the tube ({TUBE} m) at t = {entry:.1f} s and stays inside "
      f"(max afterwards {error[entry_index:].max():.4g} m; final {error[-1]:.2e} m)")
print(f"initial error: x_e = {x_e[0]:.3f} {units.get('x_e', 'm')}, y_e = {y_e[0]:.3f} {units.get('y_e', 'm')}")
for second in (0, 1, 2, 3, 5, 10, 30):
    i = min(int(np.searchsorted(t, second)), len(t) - 1)
    print(f"  t = {t[i]:5.1f} s   |x_e| + |y_e| = {error[i]:.3g} m")

# %% The figure: the error against the tube, with units on both axes.
try:
    if os.environ.get("WMRLAB_NO_PLOT"):
        raise ImportError("plotting switched off by WMRLAB_NO_PLOT")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError as why:
    print(f"no figure ({why}); the numbers above are the figure's content")
else:
    figure, axes = plt.subplots(figsize=(7, 4))
    axes.plot(t, error, label="|x_e| + |y_e|")
    axes.axhline(TUBE, color="k", linestyle="--", label=f"tube {TUBE} m")
    axes.axvline(entry, color="r", linestyle=":", label=f"entry t = {entry:.1f} s")
    axes.set_yscale("log")
    axes.set_xlabel("t [s]")
    axes.set_ylabel("|x_e| + |y_e| [m]")
    axes.set_title("Paper 000 Fig. 2: rmpc-kinematic, tube entry")
    axes.legend()
    figure.tight_layout()
    figure.savefig("tube_entry.png", dpi=150)
    print("saved tube_entry.png")
