"""Settings of the diagnosis (the defaults are the documented conventions)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from epicycle.errors import ConfigError


@dataclass(frozen=True)
class DiagnosisSettings:
    """Analysis settings (the defaults are the documented conventions).

    Attributes
    ----------
    false_alarm_rate : float
        Designed probability that a healthy record is flagged (α, shared by the three locations).
    harmonics, mesh_harmonics, sidebands : int
        The family of a location: ``k·f_d`` (k = 1…harmonics) and ``l·f_m + k·f_d``
        (l = 1…mesh_harmonics, k = ±1…±sidebands).
    realizations : int
        Noise records of the Monte Carlo threshold.
    seed : int
        Seed of the Monte Carlo threshold (and, + 1, of the severity interval's noise).
    severity_duration : float or None
        Model time per severity run, s; default ``max(40 / f_d lowest, 2)`` (40 periods of the
        lowest defect frequency).
    planet1_angle_deg : float or None
        The recorded carrier angle (deg) at which planet 1 stands at the reference (ψ = 0) from
        which the planet positions and the transducer are measured: the tacho's zero offset.
        None (not stated): 0 for an angle with the carrier's own zero (an angle channel, a
        once-per-revolution tacho); an angle with an arbitrary zero (a speed channel, a tacho of
        several pulses per revolution, the tacholess estimate) then names no planet. Stated, it
        fixes the zero of any recorded angle (of a speed channel: the first sample's; of a
        multi-pulse tacho: the first pulse's).

    Examples
    --------
    >>> s = DiagnosisSettings(false_alarm_rate=0.05)
    >>> DiagnosisSettings.from_dict(s.as_dict()) == s
    True
    """

    false_alarm_rate: float = 0.01
    harmonics: int = 4
    mesh_harmonics: int = 2
    sidebands: int = 3
    realizations: int = 200
    seed: int = 0
    severity_duration: float | None = None
    planet1_angle_deg: float | None = None

    def __post_init__(self) -> None:
        if not 0 < self.false_alarm_rate < 0.5:
            message = f"false_alarm_rate must lie in (0, 0.5) (got {self.false_alarm_rate})"
            raise ConfigError(message, parameter="false_alarm_rate")
        if self.planet1_angle_deg is not None and not math.isfinite(self.planet1_angle_deg):
            message = f"planet1_angle_deg must be a finite angle in degrees (got {self.planet1_angle_deg})"
            raise ConfigError(message, parameter="planet1_angle_deg")

    def as_dict(self) -> dict[str, Any]:
        """The settings as plain data."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DiagnosisSettings:
        """Settings from :meth:`as_dict` data (missing keys take their defaults)."""
        return cls(**data)
