"""The founding paper's experiment: Table 2 cases run in the literal and consistent models."""

from __future__ import annotations

from dataclasses import dataclass

# Table 2 of the founding paper [P]: (case 1: no error, case 2: e1 = 0.0018 on planet 1)
PAPER_TABLE2 = {
    "motor_voltage": ("Motor applied voltage", "V", 137.81, 133.45),
    "motor_current": ("Motor current", "A", 313.70, 194.72),
    "motor_torque": ("Motor developed torque", "N·m", 257.24, 159.67),
    "sun_speed": ("Sun speed", "rad/s", 19.94, 19.94),
    "planet_speed": ("Planet speed (magnitude)", "rad/s", 7.62, 7.67),
    "carrier_speed": ("Carrier speed", "rad/s", 4.88, 4.80),
    "generator_voltage": ("Generated voltage G", "V", 877.59, 867.59),
    "generator_current": ("Generator current", "A", 29.25, 28.92),
}
PAPER_ERROR_AMPLITUDE = 0.0018  # e1, read as metres on both meshes of planet 1 (paper-notes §1 #7)

# Simulated time and averaging window per mode: the literal model settles within 1 s, the consistent
# one (generator torque on the carrier, slower PI loop) within 4 s.
WINDOWS = {"paper-literal": (2.0, 1.0), "paper": (6.0, 4.0)}


@dataclass(frozen=True)
class PaperRow:
    key: str
    name: str
    unit: str
    paper: tuple[float, float]
    literal: tuple[float, float]
    consistent: tuple[float, float]


def _case_config(preset: str, defect: bool):
    from .config import SinusoidalError, load_preset

    cfg = load_preset(preset)
    if defect:
        err = SinusoidalError(planet=1, mesh="both", amplitude=PAPER_ERROR_AMPLITUDE)
        cfg = cfg.model_copy(update={"defects": (err,)})
    return cfg


def _value(result, key: str, start: float) -> float:
    if key == "planet_speed":
        return abs(result.mean("planet_speed_1", start))
    return result.mean(key, start)


def run_paper_cases(fs: float = 10_000.0) -> tuple[list[PaperRow], dict]:
    """Run Table 2's two cases in the literal and the consistent model.

    Returns the table rows (means over each mode's steady window) and the results by
    ``(preset, case)``.
    """
    from .simulation import simulate

    results = {}
    for preset, (duration, _) in WINDOWS.items():
        for case, defect in ((1, False), (2, True)):
            results[preset, case] = simulate(_case_config(preset, defect), duration, fs)
    rows = []
    for key, (name, unit, p1, p2) in PAPER_TABLE2.items():
        vals = {}
        for preset, (_, start) in WINDOWS.items():
            vals[preset] = tuple(_value(results[preset, c], key, start) for c in (1, 2))
        rows.append(PaperRow(key, name, unit, (p1, p2), vals["paper-literal"], vals["paper"]))
    return rows, results
