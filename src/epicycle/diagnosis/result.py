"""The outcome of a diagnosis, with everything that led to it (a :class:`epicycle.results.Result`)."""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from epicycle.diagnosis.lines import LOCATIONS
from epicycle.diagnosis.planets import SAMPLES_PER_TOOTH
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.diagnosis.severity import MAX_CRACK_LOSS
from epicycle.plotting import new_figure
from epicycle.results import Result, to_float

DIAGNOSED = "diagnosed"
NOT_APPLICABLE = "not applicable"


def _optional_float(value: Any) -> float | None:
    return None if value is None else float(value)


def _floats(values: Any) -> tuple[float, ...] | None:
    return None if values is None else tuple(to_float(v) for v in values)


def _listed(values: Any) -> list[float] | None:
    return None if values is None else [float(v) for v in values]


@dataclass(frozen=True, eq=False)
class DiagnosisResult(Result):
    """Outcome of :func:`epicycle.diagnosis.diagnose`, with everything that led to it.

    ``spectrum`` holds each analysed current's band-limited (frequency Hz, PSD) arrays and
    ``planet_averages`` each planet's windowed vibration average over one turn (with a ring
    transducer). ``status`` is ``"diagnosed"``, or ``"not applicable"`` when the record does not
    fit the configuration (``not_applicable_reason`` says why; nothing is detected, located or
    sized then, and the statistics are empty). Results compare by their data:
    ``a.to_json() == b.to_json()`` (``==`` is identity, as the fields hold arrays).
    """

    kind: ClassVar[str] = "diagnosis"

    detected: bool
    location: str | None
    planet: int | None
    planet_reason: str
    severity: float | None
    severity_interval: tuple[float, float] | None
    severity_kind: str
    statistics: dict[str, float]
    thresholds: dict[str, float]
    carrier_hz: float
    speed_source: str
    location_ratios: dict[str, float] = field(default_factory=dict)
    # lowest and highest carrier frequency within the record (smoothed over a carrier turn), Hz
    speed_range_hz: tuple[float, float] | None = None
    # (stiffness loss, 95 % low, high) of the root crack giving the same excess power; a loss at
    # MAX_CRACK_LOSS means no crack explains it
    crack_equivalent: tuple[float, float, float] | None = None
    # the severity's 95 % interval from the record's noise alone (severity_interval adds the
    # model-form uncertainty: epicycle.diagnosis.uncertainty)
    severity_noise_interval: tuple[float, float] | None = None
    # transmission-error area per engagement, m² along the line of action, and its 95 % interval
    # (shape-independent: epicycle.diagnosis.uncertainty)
    te_area: float | None = None
    te_area_interval: tuple[float, float] | None = None
    indicators: dict[str, dict[str, float]] = field(default_factory=dict)
    settings: DiagnosisSettings = field(default_factory=DiagnosisSettings)
    source: str = ""
    families: dict[str, list[float]] = field(default_factory=dict)
    spectrum: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict, repr=False)
    planet_averages: dict[int, np.ndarray] = field(default_factory=dict, repr=False)
    status: str = DIAGNOSED
    not_applicable_reason: str = ""
    # what the thresholds rest on: the model's null (which healthy model, which noise) or the
    # healthy baselines of the record's operating cell (epicycle.diagnosis.baselines)
    null_source: str = ""
    # why a detected defect has no size (empty when it has one or none was asked for): a stator
    # record whose drivetrain the model is not (epicycle.diagnosis.stator_profile.severity_withheld)
    severity_note: str = ""

    @classmethod
    def not_applicable(
        cls,
        source: str,
        reasons: list[str],
        carrier_hz: float,
        speed_source: str,
        settings: DiagnosisSettings,
    ) -> DiagnosisResult:
        """The result for a record that does not fit its configuration (``reasons``)."""
        reason = "; ".join(reasons)
        return cls(
            detected=False,
            location=None,
            planet=None,
            planet_reason=f"not applicable: {reason}",
            severity=None,
            severity_interval=None,
            severity_kind="",
            statistics={},
            thresholds={},
            carrier_hz=carrier_hz,
            speed_source=speed_source,
            settings=settings,
            source=source,
            status=NOT_APPLICABLE,
            not_applicable_reason=reason,
        )

    # ------------------------------------------------------------------ the Result protocol
    def as_dict(self) -> dict[str, Any]:
        """Every field as plain data (arrays as lists; NaN stays NaN until :meth:`to_json`)."""
        return {
            "status": self.status,
            "not_applicable_reason": self.not_applicable_reason,
            "detected": self.detected,
            "location": self.location,
            "planet": self.planet,
            "planet_reason": self.planet_reason,
            "severity": self.severity,
            "severity_interval": list(self.severity_interval) if self.severity_interval else None,
            "severity_kind": self.severity_kind,
            "severity_note": self.severity_note,
            "crack_equivalent": list(self.crack_equivalent) if self.crack_equivalent else None,
            "severity_noise_interval": _listed(self.severity_noise_interval),
            "te_area": self.te_area,
            "te_area_interval": _listed(self.te_area_interval),
            "false_alarm_rate": self.settings.false_alarm_rate,
            "statistics": dict(self.statistics),
            "thresholds": dict(self.thresholds),
            "location_ratios": dict(self.location_ratios),
            "carrier_hz": self.carrier_hz,
            "speed_source": self.speed_source,
            "null_source": self.null_source,
            "speed_range_hz": list(self.speed_range_hz) if self.speed_range_hz else None,
            "indicators": {ch: dict(table) for ch, table in self.indicators.items()},
            "source": self.source,
            "settings": self.settings.as_dict(),
            "families": {loc: [float(x) for x in lines] for loc, lines in self.families.items()},
            "spectrum": {
                name: {"frequency_hz": np.asarray(f).tolist(), "psd": np.asarray(p).tolist()}
                for name, (f, p) in self.spectrum.items()
            },
            "planet_averages": {str(n): np.asarray(a).tolist() for n, a in self.planet_averages.items()},
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DiagnosisResult:
        """The result from :meth:`as_dict` data, or from its JSON (``null`` read back as NaN)."""

        def numbers(table: dict[str, Any]) -> dict[str, float]:
            return {k: to_float(v) for k, v in table.items()}

        interval = _floats(data["severity_interval"])
        crack = _floats(data.get("crack_equivalent"))
        return cls(
            detected=bool(data["detected"]),
            location=data["location"],
            planet=None if data["planet"] is None else int(data["planet"]),
            planet_reason=data["planet_reason"],
            severity=_optional_float(data["severity"]),
            severity_interval=interval,  # type: ignore[arg-type]
            severity_kind=data["severity_kind"],
            severity_note=data.get("severity_note", ""),
            statistics=numbers(data["statistics"]),
            thresholds=numbers(data["thresholds"]),
            carrier_hz=to_float(data["carrier_hz"]),
            speed_source=data["speed_source"],
            null_source=data.get("null_source", ""),
            speed_range_hz=_floats(data.get("speed_range_hz")),
            location_ratios=numbers(data.get("location_ratios", {})),
            crack_equivalent=crack,  # type: ignore[arg-type]
            severity_noise_interval=_floats(data.get("severity_noise_interval")),  # type: ignore[arg-type]
            te_area=_optional_float(data.get("te_area")),
            te_area_interval=_floats(data.get("te_area_interval")),  # type: ignore[arg-type]
            indicators={ch: numbers(t) for ch, t in data.get("indicators", {}).items()},
            settings=DiagnosisSettings.from_dict(data.get("settings", {})),
            source=data.get("source", ""),
            families={loc: [to_float(x) for x in v] for loc, v in data.get("families", {}).items()},
            spectrum={
                name: (np.asarray(s["frequency_hz"], dtype=float), np.asarray(s["psd"], dtype=float))
                for name, s in data.get("spectrum", {}).items()
            },
            planet_averages={
                int(n): np.asarray(a, dtype=float) for n, a in data.get("planet_averages", {}).items()
            },
            status=data.get("status", DIAGNOSED),
            not_applicable_reason=data.get("not_applicable_reason", ""),
        )

    def plot(self):
        """Spectra of the analysed currents with each location's family lines marked, and with a
        ring transducer each planet's windowed vibration average over one turn."""
        rows = max(len(self.spectrum) + bool(self.planet_averages), 1)
        fig = new_figure(10, 3.2 * rows)
        axes = fig.subplots(rows, 1, squeeze=False)
        if self.planet_averages:
            ax = axes[-1, 0]
            for n, avg in self.planet_averages.items():
                ax.plot(np.arange(avg.size) / SAMPLES_PER_TOOTH, avg, lw=0.8, label=f"planet {n}")
            ax.set_xlabel("planet rotation relative to the carrier (teeth)")
            ax.set_ylabel("windowed average (N)")
            ax.legend(fontsize=7)
        for ax, (name, (f, p)) in zip(axes[: len(self.spectrum), 0], self.spectrum.items(), strict=True):
            ax.semilogy(f, np.maximum(p, 1e-300), color="0.3", lw=0.6)
            for i, loc in enumerate(LOCATIONS):
                for j, x in enumerate(self.families.get(loc, [])):
                    ax.axvline(x, color=f"C{i}", lw=0.6, alpha=0.6, label=loc if j == 0 else None)
            ax.set_ylabel(f"{name} PSD")
            ax.legend(fontsize=7)
        if self.spectrum:
            axes[len(self.spectrum) - 1, 0].set_xlabel("frequency (Hz)")
        verdict = f"defect on the {self.location}" if self.detected else "no defect detected"
        if self.status == NOT_APPLICABLE:
            verdict = "not applicable"
            text = textwrap.fill(f"not diagnosed: {self.not_applicable_reason}", 90)
            axes[0, 0].text(0.5, 0.5, text, ha="center", va="center", transform=axes[0, 0].transAxes)
            axes[0, 0].set_axis_off()
        fig.suptitle(f"{self.source}: {verdict}", fontsize=10)
        fig.tight_layout()
        return fig

    # ------------------------------------------------------------------ reading the result
    @property
    def speed_text(self) -> str:
        """``", varying 0.52–0.57 Hz (±4.5 %)"`` when the speed varied by more than 0.5 % within
        the record, else empty."""
        if not self.speed_range_hz:
            return ""
        lo, hi = self.speed_range_hz
        half = 0.5 * (hi - lo) / self.carrier_hz
        return f", varying {lo:.4g}–{hi:.4g} Hz (±{100 * half:.1f} %)" if half > 0.005 else ""

    @property
    def crack_text(self) -> str | None:
        """The equivalent root crack in words (None when there is none)."""
        if self.crack_equivalent is None:
            return None
        loss, lo, hi = self.crack_equivalent
        if loss >= MAX_CRACK_LOSS:
            return f"a stiffness loss ≥ {MAX_CRACK_LOSS:g} (no crack of that gear's tooth explains it)"
        return f"stiffness loss {loss:.3g} of the tooth's mesh (95 % interval {lo:.3g} – {hi:.3g})"

    @property
    def te_area_text(self) -> str | None:
        """The transmission-error area per engagement in words (None when there is none)."""
        if self.te_area is None or self.te_area_interval is None:
            return None
        lo, hi = self.te_area_interval
        return (
            f"{self.te_area * 1e9:.3g} µm·mm along the line of action (95 % interval "
            f"{lo * 1e9:.3g} – {hi * 1e9:.3g})"
        )

    def to_markdown(self) -> str:
        """A short report: the decision, the statistics per location, planet, severity, indicators."""
        lines = [f"# Diagnosis of {self.source}", ""]
        if self.status == NOT_APPLICABLE:
            lines += [f"**not applicable**: {self.not_applicable_reason}.", ""]
            lines.append("The record does not fit the configuration, so nothing was diagnosed.")
            return "\n".join(lines) + "\n"
        verdict = f"**defect detected on the {self.location}**" if self.detected else "**no defect detected**"
        lines += [f"{verdict} at a false-alarm rate of {100 * self.settings.false_alarm_rate:g} %.", ""]
        lines += [f"Carrier {self.carrier_hz:.5g} Hz ({self.speed_source}){self.speed_text}.", ""]
        if self.null_source:
            lines += [f"Thresholds from the null of {self.null_source}.", ""]
        lines += [
            "| location | statistic T | threshold | T/threshold | own lines: T/threshold |",
            "|---|---|---|---|---|",
        ]
        for loc in LOCATIONS:
            t, thr = self.statistics[loc], self.thresholds[loc]
            own = self.location_ratios.get(loc, math.nan)
            lines.append(f"| {loc} | {t:.4g} | {thr:.4g} | {t / thr:.3g} | {own:.3g} |")
        lines += [
            "",
            "Detection uses each location's whole family; the location is the largest ratio over the "
            "lines no other location's impacts can reach (own lines).",
            "",
        ]
        if self.detected:
            lines.append(f"Planet: {self.planet if self.planet else 'not identified'} — {self.planet_reason}")
            if self.severity is not None and self.severity_interval is not None:
                lo, hi = self.severity_interval
                lines.append(
                    f"Severity ({self.severity_kind}): {self.severity:.3g} (95 % interval "
                    f"{lo:.3g} – {hi:.3g})."
                )
            if self.severity_note:
                lines.append(f"Severity: {self.severity_note}.")
            if self.severity_noise_interval is not None:
                lo, hi = self.severity_noise_interval
                lines.append(f"From the record's noise alone the interval would be {lo:.3g} – {hi:.3g}.")
            if self.te_area_text:
                what = "Transmission-error area per engagement (shape-independent size)"
                lines.append(f"{what}: {self.te_area_text}.")
            if self.crack_text:
                lines.append(f"If it is a root crack: {self.crack_text}.")
        lines += ["", "Indicators:", ""]
        for ch, table in self.indicators.items():
            lines.append(
                f"- {ch}: " + ", ".join(f"{k} {v:.4g}" for k, v in table.items() if isinstance(v, float))
            )
        return "\n".join(lines) + "\n"
