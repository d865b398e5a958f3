"""Comparing hand designs by their manipulability ellipsoids (docs/theory/design.md): the planar gripper
with conveyor belts on its phalanges against the same gripper without them and with fewer
actuators (two synergies), so that the gain of the active surfaces is a number."""

from __future__ import annotations

import numpy as np

from .. import checks, figures, files
from ..analysis.manipulability import ellipsoids
from . import examples


def designs() -> dict:
    """The four gripper designs compared, by name."""
    return {
        "plain (4 joints)": examples.active_surface_gripper(None),
        "2 synergies": examples.active_surface_gripper(None, synergies=examples.TWO_SYNERGIES),
        "distal belts (+2)": examples.active_surface_gripper("distal"),
        "all belts (+4)": examples.active_surface_gripper("all"),
    }


def compare_designs(plot_path=None) -> tuple[str, dict]:
    """A table of ellipsoid dimensions, semi-axes and volumes, with gains over the plain
    gripper (volumes compare only between ellipsoids of the same dimension). ``plot_path``, if
    given, is checked as a file to write (not a link, a folder or a device) in a format
    matplotlib writes (its suffix, ``checks.figure_format``) before the work."""
    if plot_path is not None:
        checks.figure_format(plot_path, "plot_path")
        plot_path = files.target(plot_path, "plot_path", force=True)
    results = {name: ellipsoids(g.system(), g.parameters()) for name, g in designs().items()}
    base = results["plain (4 joints)"]
    lines = [f"{'design':20s} {'inputs':>6s}  {'kinematic: dim, semi-axes, volume, gain':52s}  force: dim, volume, gain"]
    for name, ells in results.items():
        k, f = ells["kinematic"], ells["force"]
        gain = lambda e, b: f"{e.volume / b.volume:6.2f}x" if e.dimension == b.dimension else "   n/a"  # noqa: E731
        lines.append(f"{name:20s} {k.map.shape[1]:6d}  {k.dimension} {np.array2string(k.semi_axes, precision=3):26s} "
                     f"{k.volume:9.4g} {gain(k, base['kinematic'])}   {f.dimension} {f.volume:9.4g} "
                     f"{gain(f, base['force'])}")
    if plot_path is not None:
        figures.ellipsoids(results, plot_path, planar=True)
        lines.append(f"wrote {plot_path}")
    return "\n".join(lines), results
