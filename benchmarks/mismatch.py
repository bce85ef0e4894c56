"""Records from a machine that differs from its configuration (issue 11 item 3).

:func:`perturbed_config` draws a machine around a nominal configuration: mesh stiffness ±20 % (each
mesh on its own), stiffness variation ±30 % (relative), damping ratio ×0.5–2 (log-uniform), contact
ratios ±0.1 about the configured or standard ones, and, with probability ½, the other stiffness
wave (sinusoidal ↔ rectangular). :func:`mismatched_defect` draws a defect of a shape the diagnosis
does not assume (it assumes a 10° raised-cosine spall): a raised-cosine spall of another width, a
half-sine pit or a flat-bottomed spall (``profile`` defects written to ``folder``), or a root
crack. :func:`te_area` is the truth of the diagnosis's shape-independent size: the area of the
loaded transmission-error depression per engagement, m² along the line of action
(:mod:`epicycle.diagnosis.uncertainty`).

The record is simulated from the perturbed configuration with the defect; the diagnosis is given
the nominal one. Used by ``bench_diagnosis.py --mismatch`` and by the tests.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from epicycle.config import Crack, Profile, Spall
from epicycle.diagnosis.uncertainty import te_area_of
from epicycle.gears.geometry import contact_ratios

SHAPES = ("spall", "pit", "flat", "crack")
REFERENCE_WIDTH_DEG = 10.0  # the diagnosis's equivalent spall


def perturbed_config(base, rng: np.random.Generator, shape_switch: bool = True):
    """A machine drawn around ``base`` and the draw (factor or value per parameter)."""
    mesh = base.mesh
    eps = contact_ratios(base.gear_set)
    eps_s = (mesh.sun_contact_ratio or eps[0]) + rng.uniform(-0.1, 0.1)
    eps_r = (mesh.ring_contact_ratio or eps[1]) + rng.uniform(-0.1, 0.1)
    draw = {
        "mesh.sun_stiffness": mesh.sun_stiffness * rng.uniform(0.8, 1.2),
        "mesh.ring_stiffness": mesh.ring_stiffness * rng.uniform(0.8, 1.2),
        "mesh.stiffness_variation": min(mesh.stiffness_variation * rng.uniform(0.7, 1.3), 0.95),
        "mesh.damping_ratio": mesh.damping_ratio * math.exp(rng.uniform(-math.log(2), math.log(2))),
        "mesh.sun_contact_ratio": float(np.clip(eps_s, 1.01, 1.99)),
        "mesh.ring_contact_ratio": float(np.clip(eps_r, 1.01, 1.99)),
    }
    if shape_switch and rng.uniform() < 0.5:
        other = {"sinusoidal": "rectangular", "rectangular": "sinusoidal"}.get(mesh.stiffness_model)
        if other is not None:
            draw["mesh.stiffness_model"] = other
    return base.with_overrides(draw), draw


def _profile_file(folder: Path, name: str, values: np.ndarray, x: np.ndarray) -> str:
    path = Path(folder) / f"{name}.csv"
    path.write_text(
        "angle_deg,error\n"
        + "\n".join(f"{a!r},{v!r}" for a, v in zip(x.tolist(), values.tolist(), strict=True)),
        "utf-8",
    )
    return str(path)


def pit_profile(kind: str, width_deg: float, points: int = 7200) -> tuple[np.ndarray, np.ndarray]:
    """Angles (deg, one revolution) and a unit-depth pit centred at 0°: ``"pit"`` a half sine
    ``sin(π(d + w/2)/w)``, ``"flat"`` a flat bottom over the middle 60 % with raised-cosine edges.

    Examples
    --------
    >>> x, v = pit_profile("flat", 10.0)
    >>> float(v.max()), round(float(v.sum() * (x[1] - x[0])), 3)   # area 0.8·w
    (1.0, 8.0)
    """
    x = np.linspace(0.0, 360.0, points, endpoint=False)
    d = (x + 180.0) % 360.0 - 180.0
    inside = np.abs(d) < width_deg / 2
    if kind == "pit":
        v = np.where(inside, np.sin(np.pi * (d + width_deg / 2) / width_deg), 0.0)
    else:
        edge = 0.2 * width_deg
        u = np.clip((width_deg / 2 - np.abs(d)) / edge, 0.0, 1.0)  # 0 at the rim, 1 inside the flat
        v = np.where(inside, 0.5 * (1 - np.cos(np.pi * u)), 0.0)
    return x, v


def mismatched_defect(location: str, size: float, shape: str, rng: np.random.Generator, folder, planet=1):
    """A defect of ``shape`` on ``location`` (tooth at a random angle): ``size`` is the depth (m)
    of a spall or pit, the stiffness loss of a crack. Spall and pit widths are drawn in 6–16°."""
    gear = {"gear": location} | ({"planet": planet} if location == "planet" else {})
    flank = {"flank": "sun"} if location == "planet" else {}
    if shape == "crack":
        return Crack(**gear, **flank, tooth=1, stiffness_loss=size)
    width = float(rng.uniform(6.0, 16.0))
    if shape == "spall":
        return Spall(**gear, **flank, tooth=1, depth=size, width_deg=width)
    x, v = pit_profile(shape, width)
    name = f"{shape}-{location}-{rng.integers(1 << 30)}"
    return Profile(file=_profile_file(folder, name, v * size, x), **gear, **flank, scale=1.0)


def te_area(defect, config) -> float:
    """The defect's loaded transmission-error depression per engagement, m² along the line of
    action, in the machine ``config`` (the truth of the diagnosis's ``te_area``)."""
    return te_area_of(defect, config)
