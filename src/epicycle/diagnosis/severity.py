"""Step 6 of the diagnosis: the size of an equivalent spall (and root crack) that explains the
measured excess family power, by simulating the configured model at the record's speed."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from epicycle.config import Crack, Spall
from epicycle.diagnosis.analysis import analyse
from epicycle.diagnosis.lines import noise_level
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.dynamics.machines import operating_point
from epicycle.dynamics.model import build_model
from epicycle.dynamics.simulation import simulate
from epicycle.gears.geometry import derive_geometry
from epicycle.io import Recording

FIT_ITERATIONS = 6
MAX_CRACK_LOSS = 0.95  # an equivalent crack past this loses the tooth: reported as "≥"
INTERVAL_DRAWS = 20  # noisy copies of the fitted model behind the 95 % interval


def config_at_speed(config, carrier_hz: float):
    """The configuration adjusted so its steady carrier frequency is ``carrier_hz`` (the speed
    controller's set point, or the motor's torque or voltage scaled from the operating point)."""

    g = derive_geometry(config.gear_set, literal=config.model.paper_literal)
    w_c = 2 * math.pi * carrier_hz
    w_in = w_c if config.model.drive == "carrier" else w_c * g.ratio
    sets: dict[str, Any] = {"model.nominal_input_speed": w_in, "solver.initial_state": "operating_point"}
    if config.controller.enabled:
        sets["controller.set_point"] = w_in
        sets["controller.set_point_file"] = None  # constant speed: no set-point profile
    else:
        op = operating_point(config, build_model(config))
        scale = w_in / op.input_speed
        if config.motor.kind == "torque":
            sets["motor.torque"] = config.motor.torque * scale
        else:
            sets["motor.voltage"] = config.motor.voltage * scale
    return config.with_overrides(sets)


def equivalent_defect(location: str, kind: str, size: float, planet: int = 1):
    """The equivalent defect on tooth 1 of the located gear: a spall of depth ``size`` (m; a
    planet's on its sun flank) or a root crack of stiffness loss ``size`` (a planet's on both
    flanks)."""

    on = {"gear": "planet", "planet": planet} if location == "planet" else {"gear": location}
    if kind == "spall":
        return Spall(**on, tooth=1, depth=size, **({"flank": "sun"} if location == "planet" else {}))
    return Crack(**on, tooth=1, stiffness_loss=size)


def equivalent_crack(config, location: str, loss: float, planet: int = 1):
    """The configuration with an equivalent root crack of stiffness loss ``loss`` as its only defect."""
    return config.with_defects(equivalent_defect(location, "crack", loss, planet))


def equivalent_spall(config, location: str, depth: float, planet: int = 1):
    """The configuration with an equivalent spall of ``depth`` as its only defect."""
    return config.with_defects(equivalent_defect(location, "spall", depth, planet))


def simulated_recording(config, duration: float, fs: float, channels: Sequence[str]):
    """A noise-free record of ``channels`` (with the carrier angle) simulated from ``config``."""

    res = simulate(config, duration, fs)
    return Recording("model", res.fs, {k: res[k] for k in channels}, res["carrier_angle"])


def static_deflection(config) -> float:
    """Mesh deflection under the operating point's mesh force, m (the stiffer of sun and ring
    meshes; at least 0.1 µm): the scale of the first spall depth tried."""

    op = operating_point(config, build_model(config))
    return max(abs(op.mesh_force) / min(config.mesh.sun_stiffness, config.mesh.ring_stiffness), 1e-7)


def fit_size(
    model_excess: Callable[[float], float], measured: float, size: float, ceiling: float
) -> float | None:
    """The size whose simulated excess power ``model_excess(size)`` matches ``measured``.

    Power ∝ size^p with p = 2 to start (small defects), then the secant slope in log-log (clipped
    to [0.5, 8]; a deep crack grows faster); at most ``FIT_ITERATIONS`` simulations, stopping on a
    step below 2 % or at ``ceiling``. None when the model shows no excess power.

    Examples
    --------
    >>> round(fit_size(lambda d: 3.0 * d**2, 12.0, 1.0, math.inf), 4)
    2.0
    """
    slope, last = 2.0, None
    for _ in range(FIT_ITERATIONS):
        model = model_excess(size)
        if model <= 0:
            return None
        if last is not None and last[0] != size and last[1] != model:
            slope = min(max(math.log(model / last[1]) / math.log(size / last[0]), 0.5), 8.0)
        last = (size, model)
        new = min(size * (measured / model) ** (1 / slope), ceiling)
        converged = abs(new / size - 1) < 0.02
        size = new
        if converged or size == ceiling:
            break
    return size


def severity(
    recording,
    at_speed,
    location: str,
    analysis: dict[str, Any],
    settings: DiagnosisSettings,
    duration: float,
    fs: float,
    chans: Sequence[str],
    frame,
) -> tuple[float | None, tuple[float, float] | None, tuple[float, float, float] | None]:
    """Equivalent spall depth (m) matching the measured excess family power of ``location``, its
    95 % interval, and the equivalent root crack (stiffness loss, low, high; same relative
    interval), or Nones when nothing is to fit.

    ``recording`` is in the carrier-angle domain of ``frame``
    (:class:`epicycle.diagnosis.angle.AngleFrame`); the model runs (``duration`` s at ``fs``,
    channels ``chans``, at the record's mean speed) are brought to the same domain and analysed
    with the record's families from ``analysis``. The interval: ``INTERVAL_DRAWS`` copies of the fitted
    model's record (the record's length and rate), each channel with fresh white noise of the
    record channel's :func:`epicycle.diagnosis.lines.noise_level` (a white noise's σ).
    The estimate scaling as √(excess power), the 2.5 % and 97.5 % quantiles of
    √(excess / mean excess) over the copies, widened to include 1, scale the estimate (the
    crack's loss alike, capped at ``MAX_CRACK_LOSS``).
    """

    measured = analysis["excess"][location]
    if measured <= 0:
        return None, None, None

    def excess(rec) -> float:  # the same families and thresholds as the measurement
        given = {"thresholds": analysis["thresholds"], "families": analysis["families"]}
        return analyse(rec, at_speed, settings, analysis["carrier_hz"], **given, indicators=False)["excess"][
            location
        ]

    def model_excess(defective: Callable[[float], Any]) -> Callable[[float], float]:
        return lambda size: excess(frame.record(simulated_recording(defective(size), duration, fs, chans)))

    spall = model_excess(lambda d: equivalent_spall(at_speed, location, d))
    depth = fit_size(spall, measured, 0.05 * static_deflection(at_speed), math.inf)
    if depth is None:
        return None, None, None
    crack = model_excess(lambda x: equivalent_crack(at_speed, location, x))
    loss = fit_size(crack, measured, 0.1, MAX_CRACK_LOSS)
    rng = np.random.default_rng(settings.seed + 1)
    noise = {
        k: noise_level(v, recording.fs, frame.max_order) for k, v in recording.channels.items() if k in chans
    }
    clean = frame.record(
        simulated_recording(
            equivalent_spall(at_speed, location, depth), recording.duration / frame.carrier_hz, fs, chans
        )
    )
    spread = [
        max(
            excess(
                Recording(
                    "resample",
                    clean.fs,
                    {k: v + rng.normal(scale=noise[k], size=v.size) for k, v in clean.channels.items()},
                )
            ),
            0.0,
        )
        for _ in range(INTERVAL_DRAWS)
    ]
    rel = np.sqrt(np.asarray(spread) / max(np.mean(spread), 1e-300))
    lo, hi = np.quantile(rel, [0.025, 0.975])
    lo, hi = min(lo, 1.0), max(hi, 1.0)
    cracked = None if loss is None else (float(loss), float(loss * lo), float(min(loss * hi, MAX_CRACK_LOSS)))
    return float(depth), (float(depth * lo), float(depth * hi)), cracked
