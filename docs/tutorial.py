# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # From a jammed packing to a kicked oscillatory instability
#
# A frictional packing under quasi-static shear loses stability when two
# real eigenvalues of its stability matrix D = M^-1 K collide and become a
# complex pair lambda, lambda*. Kicked along that pair, the packing spirals
# away from equilibrium with the growth rate omega_i = Im sqrt(lambda).
# This notebook goes through it on 24 disks: prepare a packing, shear it
# until the first pair is born, take the census of D, kick, follow the
# motion, fit the growth, plot, and write GSD files for OVITO and freud.
#
# It is a Jupyter notebook in jupytext's percent format (open it with
# `jupytext --to notebook docs/tutorial.py`, or run it as a script:
# `python docs/tutorial.py`); it writes its files into the current
# directory and runs in well under a minute. The physics and conventions
# are in docs/physics.md, the census in docs/census.md.

# %%
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import granstab as gs
from granstab.dynamics import dominant_pair, follow, kick, kick_direction, linear_horizon
from granstab.growth import fit_growth
from granstab.io import read_gsd
from granstab.io.export import export_run
from granstab.overview import plot_run
from granstab.storage import RunFile

# %% [markdown]
# ## 1. Prepare, and shear to the first birth
#
# The scene: 24 binary disks at packing fraction 0.86, Hertz normal and
# smoothed Mindlin tangential forces with friction coefficient mu = 10.
# `AQSRun` prepares a jammed packing (random positions, frictionless FIRE,
# friction on), then shears it in steps of `dgamma`, relaxing each step and
# taking the census of complex pairs of D; a birth inside a step is
# bracketed to 1e-9 in strain. `stop_after_births=1` ends the run at the
# step where the first pair is born. The same call again resumes the file.

# %%
scene = gs.Scene(n=24, phi=0.86, seed=2, model=gs.Model(mu=10.0))
protocol = gs.Protocol(dgamma=2e-4, gamma_max=1e-2, stop_after_births=1)
run = gs.AQSRun("tutorial_run.h5", scene, protocol, progress=False).run()
births = run.events["kind"] == 0
gamma_c = float(run.events["gamma_c"][births][0])
print(f"{len(run.records['step']) - 1} AQS steps; first pair born at gamma_c = {gamma_c:.9f}")
print("the run at a glance:", plot_run("tutorial_run.h5", "tutorial_run.png"))

# %% [markdown]
# ## 2. The census at the first state past the birth
#
# The run's last checkpoint is the state right after the step in which the
# first pair was born (one step can see several births). `Packing.from_state` rebuilds it bit for bit, contact
# histories included; `gs.census` lists every eigenvalue of D and the
# complex pairs among them.

# %%
_, state = RunFile("tutorial_run.h5").checkpoint_state()
p = gs.Packing.from_state(state, scene.model)
c = gs.census(p)
print(f"gamma = {p.gamma:.6f}, max|f| = {p.max_force():.1e}, {c.eigenvalues.size} eigenvalues, {len(c.pairs)} pair(s)")
lam, u = dominant_pair(p)
omega = np.sqrt(lam)
print(f"dominant pair: lambda = {lam.real:.6f} + {lam.imag:.3e} i, omega_i = Im sqrt(lambda) = {omega.imag:.4e}")

# %% [markdown]
# ## 3. Kick along the pair, and follow
#
# The kick sets the generalized velocities along the pair's plane
# (docs/physics.md §6), with amplitude 1e-8 (the largest velocity
# component). `linear_horizon` says how long the motion stays linear: until
# a contact's overlap or slip margin has changed by 10 %. We follow
# Newtonian dynamics over the first part of that horizon, recording M(t),
# the mean squared displacement, every half time unit, and write every
# 20th record as a GSD frame.

# %%
amplitude = 1e-8
horizon = linear_horizon(p, lam, u, amplitude)
t_end = float(min(horizon.t, 8.0 / omega.imag))
print(f"linear until t = {horizon.t:.0f} ({horizon.kind} of contact {horizon.contact}); following to t = {t_end:.0f}")
kick(p, kick_direction(p, lam, u), amplitude)
trajectory = follow(p, t_end, record_every=0.5, trajectory="tutorial_kick.gsd", trajectory_every=20)

# %% [markdown]
# ## 4. Fit the growth
#
# M(t) grows as exp(2 omega_i t) times an oscillation of period
# pi / omega_r; `fit_growth` fits that linear-theory form by least squares
# in the window where it holds, with error bars and a verdict
# (`fit.supported`); the envelope of the local maxima is its cross-check.

# %%
fit = fit_growth(trajectory.t, trajectory.msd)
print(
    f"measured omega_i = {fit.omega_i:.4e} +- {fit.omega_i_err:.1e}  (Im sqrt(lambda) = {omega.imag:.4e}, "
    f"{fit.omega_i / omega.imag - 1:+.2%});  omega_r = {fit.omega_r:.4f} (Re sqrt(lambda) = {omega.real:.4f})"
)

# %% [markdown]
# ## 5. Plot

# %%
fig = Figure(figsize=(7.0, 4.0), layout="constrained")
FigureCanvasAgg(fig)
ax = fig.subplots()
ax.semilogy(trajectory.t[1:], trajectory.msd[1:], lw=0.8, color="k", label="M(t)")
t0, t1 = fit.window
inside = (trajectory.t >= t0) & (trajectory.t <= t1)
ax.semilogy(
    trajectory.t[inside],
    np.exp(fit.intercept + 2 * fit.omega_i * trajectory.t[inside]),
    color="tab:red",
    label=rf"fit: $\omega_i$ = {fit.omega_i:.3e}",
)
ax.set_xlabel("t")
ax.set_ylabel("M(t)")
ax.set_title(rf"kicked pair, Im $\sqrt{{\lambda}}$ = {omega.imag:.3e}")
ax.legend()
fig.savefig("tutorial_growth.png", dpi=110)

# %% [markdown]
# ## 6. Files for OVITO, freud and HOOMD-blue
#
# `tutorial_kick.gsd` holds the kicked motion (written by `follow`);
# `granstab export` (here `export_run`) writes every stored state of the
# AQS run, in strain order. Each GSD frame carries the Lees-Edwards box as
# HOOMD's tilt, the disks' types, diameters and orientations, the
# observables under log/ and the exact state, which `read_gsd` gives back
# bit for bit.

# %%
frames = export_run("tutorial_run.h5", "tutorial_run.gsd")
kicked = read_gsd("tutorial_kick.gsd")
print(f"tutorial_run.gsd: {frames} states; tutorial_kick.gsd: {len(kicked)} frames to t = {kicked[-1].log['t']:.0f}")
assert read_gsd("tutorial_run.gsd")[-1].state == state  # the last stored state, bit for bit
