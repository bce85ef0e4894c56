"""One mode of a modal analysis and the resonance map built from modes.

:class:`Mode` (a natural frequency, its shape, type, strain energies and damping) is shared by the
torsional (:mod:`epicycle.dynamics.modal`) and planar (:mod:`epicycle.dynamics.planar_modal`) modal
analyses; :class:`CampbellResult` is their resonance map (mesh-harmonic lines against input speed
and their crossings with the modes), its inputs checked by :func:`check_campbell`. Both are
importable from :mod:`epicycle.dynamics.modal` as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from epicycle.config.limits import MAX_HARMONICS
from epicycle.errors import ConfigError, ResourceError
from epicycle.plotting import new_figure
from epicycle.results import ReadOnly, Result, to_float


def check_campbell(speed_range_rpm: tuple[float, float], harmonics: int) -> tuple[float, float]:
    """Check a resonance map's input speed range (rpm, ``0 ≤ A < B``) and its number of mesh
    harmonics (1 … :data:`~epicycle.config.limits.MAX_HARMONICS`, else a ResourceError);
    returns the range. Raises ConfigError naming ``speed_range`` or ``harmonics``."""
    lo, hi = speed_range_rpm
    if not (0 <= lo < hi) or not math.isfinite(hi):
        raise ConfigError(f"speed range must satisfy 0 ≤ A < B (got {lo}:{hi})", parameter="speed_range")
    if isinstance(harmonics, bool) or not isinstance(harmonics, int | np.integer) or harmonics < 1:
        raise ConfigError(f"harmonics must be a whole number ≥ 1 (got {harmonics!r})", parameter="harmonics")
    if harmonics > MAX_HARMONICS:
        raise ResourceError(
            f"{harmonics} mesh harmonics: a resonance map lists at most {MAX_HARMONICS} "
            "(epicycle.config.limits; each adds a line per mode to the table and the figure)",
            parameter="harmonics",
        )
    return float(lo), float(hi)


@dataclass(frozen=True)
class Mode(ReadOnly):
    """One mode. ``shape`` is mass-normalised in translational coordinates (m·√kg⁻¹ units)."""

    index: int
    frequency_hz: float
    type: str
    multiplicity: int
    group: int
    shape: np.ndarray
    strain_energy: dict[str, float]
    damped_frequency_hz: float
    damping_ratio: float


    def as_dict(self) -> dict:
        return {
            "frequency_hz": self.frequency_hz,
            "type": self.type,
            "multiplicity": self.multiplicity,
            "strain_energy": self.strain_energy,
            "damped_frequency_hz": self.damped_frequency_hz,
            "damping_ratio": self.damping_ratio,
            "shape": self.shape.tolist(),
            "index": self.index,
            "group": self.group,
        }

    @classmethod
    def from_dict(cls, d: dict) -> Mode:
        return cls(
            index=int(d["index"]),
            frequency_hz=float(d["frequency_hz"]),
            type=str(d["type"]),
            multiplicity=int(d["multiplicity"]),
            group=int(d["group"]),
            shape=np.asarray(d["shape"], dtype=float),
            strain_energy={k: float(v) for k, v in d["strain_energy"].items()},
            damped_frequency_hz=to_float(d["damped_frequency_hz"]),
            damping_ratio=to_float(d["damping_ratio"]),
        )


@dataclass(frozen=True, eq=False)
class CampbellResult(Result):
    """Resonance map: mesh-harmonic lines ``h·f_m(speed)`` and where they cross natural frequencies.

    ``excited`` marks crossings the phasing rule lets through: a harmonic h drives rotational modes
    when ``h·Z_s ≡ 0 (mod N)`` and planet modes otherwise (Parker 2000; all harmonics drive
    rotational modes when the meshes are in phase).
    """

    kind = "campbell"

    speeds_rpm: np.ndarray
    mesh_hz_per_rpm: float
    harmonics: int
    rotational_harmonics: list[int]
    modes: list[Mode]
    crossings: list[dict]
    name: str

    def as_dict(self) -> dict:
        return {
            "speed_range_rpm": [float(self.speeds_rpm[0]), float(self.speeds_rpm[-1])],
            "mesh_hz_per_rpm": self.mesh_hz_per_rpm,
            "harmonics": self.harmonics,
            "rotational_harmonics": self.rotational_harmonics,
            "crossings": self.crossings,
            "points": int(self.speeds_rpm.size),
            "modes": [m.as_dict() for m in self.modes],
            "name": self.name,
        }

    @classmethod
    def from_dict(cls, data: dict) -> CampbellResult:
        lo, hi = data["speed_range_rpm"]
        return cls(
            np.linspace(lo, hi, int(data["points"])),
            float(data["mesh_hz_per_rpm"]),
            int(data["harmonics"]),
            list(data["rotational_harmonics"]),
            [Mode.from_dict(m) for m in data["modes"]],
            list(data["crossings"]),
            str(data["name"]),
        )

    def plot(self):
        """Campbell diagram as a :class:`matplotlib.figure.Figure` (save it with
        :func:`epicycle.plotting.save_figure`)."""
        fig = new_figure(9, 6)
        ax = fig.subplots()
        s = self.speeds_rpm
        top = 0.0
        for h in range(1, self.harmonics + 1):
            f = h * self.mesh_hz_per_rpm * s
            rot = h in self.rotational_harmonics
            ax.plot(s, f, color="C0" if rot else "C1", lw=1.2 if rot else 0.8, ls="-" if rot else "--")
            ax.annotate(f"{h}×", (s[-1], f[-1]), fontsize=7, xytext=(2, 0), textcoords="offset points")
            top = max(top, f[-1])
        last = -math.inf
        for m in self.modes:
            if m.type == "rigid body":
                continue
            crowded = m.frequency_hz - last < 0.03 * max(m.frequency_hz, 1e-9)
            last = m.frequency_hz
            style = {"rotational": ("k", "-"), "planet": ("C3", ":")}.get(m.type, ("0.5", "-."))
            ax.axhline(m.frequency_hz, color=style[0], ls=style[1], lw=0.8)
            ax.annotate(
                f"{m.type} {m.frequency_hz:.4g} Hz" + (f" (×{m.multiplicity})" if m.multiplicity > 1 else ""),
                (s[0], m.frequency_hz),
                fontsize=7,
                xytext=(2 + (140 if crowded else 0), 2),
                textcoords="offset points",
            )
        for c in self.crossings:
            ax.plot(
                c["speed_rpm"],
                c["frequency_hz"],
                "o",
                ms=7 if c["excited"] else 4,
                mfc="C3" if c["excited"] else "none",
                mec="C3",
            )
        ax.set_xlabel("input speed (rpm)")
        ax.set_ylabel("frequency (Hz)")
        ax.set_ylim(0, max(top, max((m.frequency_hz for m in self.modes), default=1.0)) * 1.05)
        ax.set_title(
            f"{self.name}: mesh harmonics (solid: reach the rotational modes, dashed: the other "
            "modes); filled: excited crossings",
            fontsize=9,
        )
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        return fig
