"""Settings of the diagnosis (the defaults are the documented conventions)."""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass
from typing import Any

from epicycle.config.limits import MAX_REALIZATIONS
from epicycle.errors import ConfigError, ResourceError

NULL_NOISES = ("record", "white")  # the Monte Carlo null's noise: the record's own spectrum, or white


@dataclass(frozen=True)
class DiagnosisSettings:
    """Analysis settings (the defaults are the documented conventions).

    Attributes
    ----------
    false_alarm_rate : float
        Designed probability that a healthy record is flagged (α, shared by the three locations).
    harmonics, mesh_harmonics, sidebands : int
        The family of a location: ``k·f_d`` (k = 1…harmonics) and ``l·f_m + k·f_d``
        (l = 1…mesh_harmonics, k = ±1…±sidebands); for the sun and the ring, the lines of their
        comb nearest ``l·f_m`` that the planets' phasing lets reach the shafts
        (:func:`epicycle.diagnosis.lines.phased_orders`).
    realizations : int
        Noise records of the Monte Carlo threshold.
    seed : int
        Seed of the Monte Carlo threshold (and, + 1, of the severity interval's noise).
    severity_duration : float or None
        Model time per severity run, s; default ``max(40 / f_d lowest, 2)`` (40 periods of the
        lowest defect frequency).
    null_noise : str
        The noise of the Monte Carlo null (:func:`epicycle.diagnosis.thresholds.null_thresholds`):
        ``"record"``, Gaussian noise shaped like the record's own residual spectrum (each
        channel's PSD with its lines left out, smoothed over twice the noise floor's window:
        :func:`~epicycle.diagnosis.thresholds.residual_density`), or ``"white"`` (the default:
        both hold on pink, red, band-limited and resonant noise, and the record's adds nothing
        measurable for more CPU, docs/diagnosis.md).
    planet1_angle_deg : float or None
        The recorded carrier angle (deg) at which planet 1 stands at the reference (ψ = 0) from
        which the planet positions and the transducer are measured: the tacho's zero offset.
        None (not stated): 0 for an angle with the carrier's own zero (an angle channel, a
        once-per-revolution tacho); an angle with an arbitrary zero (a speed channel, a tacho of
        several pulses per revolution, the tacholess estimate) then names no planet. Stated, it
        fixes the zero of any recorded angle (of a speed channel: the first sample's; of a
        multi-pulse tacho: the first pulse's).

    Raises
    ------
    ConfigError
        A value of the wrong type or out of range (a NaN angle, a rate outside (0, 0.5), …),
        naming the field as ``parameter``.
    ResourceError
        More Monte Carlo ``realizations`` than :data:`~epicycle.config.limits.MAX_REALIZATIONS`.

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
    null_noise: str = "white"

    def __post_init__(self) -> None:
        def number(name: str) -> float:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
                raise ConfigError(f"{name} must be a finite number (got {value!r})", parameter=name)
            return float(value)

        far = number("false_alarm_rate")
        if not 0 < far < 0.5:
            message = f"false_alarm_rate must lie in (0, 0.5) (got {far})"
            raise ConfigError(message, parameter="false_alarm_rate")
        if self.planet1_angle_deg is not None:
            number("planet1_angle_deg")
        if self.null_noise not in NULL_NOISES:
            message = f"null_noise must be one of {', '.join(NULL_NOISES)} (got {self.null_noise!r})"
            raise ConfigError(message, parameter="null_noise")
        for name in ("harmonics", "mesh_harmonics", "sidebands", "realizations", "seed"):
            value = getattr(self, name)
            low = 0 if name == "seed" else 1
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
                raise ConfigError(f"{name} must be a whole number ≥ {low} (got {value!r})", parameter=name)
        if self.realizations > MAX_REALIZATIONS:
            raise ResourceError(
                f"realizations = {self.realizations}: a Monte Carlo threshold uses at most "
                f"{MAX_REALIZATIONS} noise records (epicycle.config.limits)",
                parameter="realizations",
            )
        if self.severity_duration is not None and not number("severity_duration") > 0:
            message = f"severity_duration must be > 0 s (got {self.severity_duration})"
            raise ConfigError(message, parameter="severity_duration")

    def as_dict(self) -> dict[str, Any]:
        """The settings as plain data."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DiagnosisSettings:
        """Settings from :meth:`as_dict` data (missing keys take their defaults)."""
        return cls(**data)
