"""The diagnosis's model runs: how it integrates its model (method, tolerance), the equivalent
defects it puts in, the severity fit's runs (a full run along the record, short runs of the
model-form kind) and those started before the location is decided (:class:`EarlyFit`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

from epicycle.config import Crack, Spall
from epicycle.diagnosis.analysis import LineAnalysis, analyse
from epicycle.diagnosis.lines import DEFECT_FREQUENCY
from epicycle.diagnosis.uncertainty import (
    crack_width_periods,
    perturbations,
    sized_excess,
    static_mesh_deflection,
    static_mesh_force,
)
from epicycle.dynamics.nominal import report
from epicycle.dynamics.simulation import simulate
from epicycle.errors import EpicycleError
from epicycle.io import Recording

# the runs behind the model-form spread and the crack fit: this many periods of the located
# defect's frequency, after SETTLING_PERIODS left out (ratios between runs of one length; the
# spall fit runs the full length)
SENSITIVITY_PERIODS = 16
SETTLING_PERIODS = 4

# the absolute tolerance the diagnosis's model runs integrate with, at least (× each state's scale,
# dynamics.simulation.absolute_tolerances; the presets' 1e-8 is the record's). On nrel-5mw (whose
# steps the rectangular wave's tooth-pair changes set) 11 % of the solver steps of 1e-9 and 65 %
# of 1e-5's; the defect's signal in the generator current (spall run − healthy run, 20 s at
# 500 Hz, RK45) then carries a power within 1.2e-4 (30 µm ring spall), 7.9e-4 (1.1 µm planet) and
# 2.9e-3 (0.4 µm sun) of 1e-9's. The paper rig's steps are set by its stability limit, not the
# tolerance: there RK23 (model_method) is within 2.3e-5 (1 µm sun spall)
MODEL_ATOL = 1e-4
# model_method: RK23 when its right-hand-side evaluations on the probe are below this share of
# RK45's. RK23 takes more, shorter steps for its evaluations, and each step costs an error norm, a
# step-size update and its dense output besides: on nrel-5mw, 0.93 of RK45's evaluations took the
# same CPU; on the paper rig (stability-limited) 0.66 took 0.67 of it (60 s runs)
RK23_SHARE = 0.75
PROBE_MESH_PERIODS = 10  # the probe's length, from the operating point


def equivalent_defect(location: str, kind: str, size: float, planet: int = 1, flank: str = "sun"):
    """The equivalent defect on tooth 1 of the located gear: a spall of depth ``size`` (m; a
    planet's on its ``flank``, by default the sun flank) or a root crack of stiffness loss ``size``
    (a planet's on both flanks). The one definition behind the severity fit, the detectability
    study and the planet templates."""

    on = {"gear": "planet", "planet": planet} if location == "planet" else {"gear": location}
    if kind == "spall":
        return Spall(**on, tooth=1, depth=size, **({"flank": flank} if location == "planet" else {}))
    return Crack(**on, tooth=1, stiffness_loss=size)


def equivalent_crack(config, location: str, loss: float, planet: int = 1):
    """The configuration with an equivalent root crack of stiffness loss ``loss`` as its only defect."""
    return config.with_defects(equivalent_defect(location, "crack", loss, planet))


def equivalent_spall(config, location: str, depth: float, planet: int = 1):
    """The configuration with an equivalent spall of ``depth`` as its only defect."""
    return config.with_defects(equivalent_defect(location, "spall", depth, planet))


def model_method(config) -> str:
    """The explicit Runge–Kutta method the diagnosis's model runs of ``config`` integrate with:
    RK23 or RK45, whichever needs fewer right-hand-side evaluations (RK23 under
    :data:`RK23_SHARE` of RK45's) on a probe of :data:`PROBE_MESH_PERIODS` mesh periods from the
    operating point at :func:`model_config`'s tolerance; the configured method when it is neither,
    for a turbine (its controller keeps state per process) or without an operating point.

    Where the model's fastest decay sets the step (a stability limit: the paper rig's), RK23's
    three evaluations a step cost less than RK45's six for a step 1/1.3 as long; where the
    tolerance sets it (nrel-5mw's tooth-pair changes), RK45's higher order wins. A count, not a
    clock: the same configuration always gets the same method.
    """
    if config.solver.method not in ("RK45", "RK23") or config.rotor is not None:
        return config.solver.method
    f_mesh = report(config).frequencies_hz.get("mesh", 0.0)
    if not f_mesh > 0:
        return config.solver.method
    base = model_config(config.with_defects())
    evals = {}
    for method, stages in (("RK45", 6), ("RK23", 3)):
        probe = base.with_overrides({"solver.method": method, "solver.initial_state": "operating_point"})
        try:
            evals[method] = stages * simulate(probe, PROBE_MESH_PERIODS / f_mesh, 4 * f_mesh).solver["steps"]
        except EpicycleError:
            return config.solver.method
    return "RK23" if evals["RK23"] < RK23_SHARE * evals["RK45"] else "RK45"


def model_config(config, atol: float = MODEL_ATOL):
    """``config`` as the diagnosis runs its model: the solver's absolute tolerance raised to
    ``atol`` (never lowered); its method is the diagnosis's choice (:func:`model_method`, set once
    on the configuration every run derives from)."""
    if config.solver.atol >= atol:
        return config
    return config.with_overrides({"solver.atol": atol})


def simulated_recording(config, duration: float, fs: float, channels: Sequence[str], settle: float = 0.0):
    """A noise-free record of ``channels`` (with the carrier angle) simulated from ``config``
    (:func:`model_config`), the first ``settle`` seconds of model time left out."""

    from epicycle.diagnosis.stator import model_channels

    res = simulate(model_config(config), duration + settle, fs)
    first = round(settle * res.fs)
    chans = {k: v[first:] for k, v in model_channels(res, channels).items()}
    return Recording("model", res.fs, chans, res["carrier_angle"][first:])


def static_deflection(config) -> float:
    """Mesh deflection under the operating point's mesh force, m (the stiffer of sun and ring
    meshes; at least 0.1 µm): the scale of the first spall depth tried."""
    return max(static_mesh_force(config) / min(config.mesh.sun_stiffness, config.mesh.ring_stiffness), 1e-7)


def first_depth(config) -> float:
    """The first spall depth the severity fit tries, m: 5 % of :func:`static_deflection`."""
    return 0.05 * static_deflection(config)


def fit_run(config, duration: float, fs: float, chans: Sequence[str], along=None) -> Recording:
    """One model run of the severity fit: ``config`` (its equivalent defect included) along the
    record's profile (``along``, a :class:`~epicycle.diagnosis.profile.ProfileDrive`) or, without
    it, ``duration`` s at the mean speed; a noise-free record of ``chans`` at ``fs``."""
    return simulated_recording(config, duration, fs, chans) if along is None else along.run(config)


def short_record(
    config, location: str, frequencies, frame, fs: float, chans: Sequence[str], duration: float
) -> Recording:
    """A model run of the model-form runs' kind: ``config`` at the mean speed for
    ``SENSITIVITY_PERIODS`` of ``location``'s defect period (at least 5.5 periods of the lowest
    defect frequency, at most ``duration``) after ``SETTLING_PERIODS``, brought to the record's
    angle domain (``frame``); ``frequencies`` are the analysis's, in carrier orders."""
    period = 1 / (frequencies[DEFECT_FREQUENCY[location]] * frame.carrier_hz)
    lowest = min(frequencies[v] for v in DEFECT_FREQUENCY.values()) * frame.carrier_hz
    span = min(max(SENSITIVITY_PERIODS * period, 5.5 / lowest), duration)
    return frame.record(simulated_recording(config, span, fs, chans, SETTLING_PERIODS * period))


def short_run(
    config, location: str, analysis: LineAnalysis, frame, settings, fs: float, chans, duration: float, base
) -> LineAnalysis:
    """A :func:`short_record` of ``config`` analysed as ``base`` with ``analysis``'s families
    (:func:`fit_analysis`)."""
    record = short_record(config, location, analysis.frequencies, frame, fs, chans, duration)
    return fit_analysis(record, base, analysis, settings)


def first_crack_loss(config, location: str, depth: float) -> float:
    """The root crack's stiffness loss whose first-order TE area is that of the equivalent spall of
    ``depth`` (clipped to [0.01, 0.5]): where the crack fit starts."""
    mesh = "ring" if location == "ring" else "sun"
    gs = config.gear_set
    teeth = {"sun": gs.sun_teeth, "planet": gs.planet_teeth, "ring": gs.ring_teeth}[location]
    loss = (
        depth
        * (10.0 / 360 * teeth)
        / (static_mesh_deflection(config, mesh) * crack_width_periods(config, location, mesh))
    )
    return min(max(loss, 0.01), 0.5)


def short_configs(config, location: str, depth: float) -> list:
    """The model-form runs' configurations for a spall of ``depth`` on ``location``: the nominal
    one, the crack fit's first (:func:`first_crack_loss`), then the nominal one with each of
    :func:`~epicycle.diagnosis.uncertainty.perturbations` applied."""
    nominal = equivalent_spall(config, location, depth)
    crack = equivalent_crack(config, location, first_crack_loss(config, location, depth))
    return [nominal, crack, *(nominal.with_overrides(o) for _, o, _ in perturbations(config))]


def scout_depth(config, location: str, fs: float, chans: Sequence[str], duration: float, scout=None) -> float:
    """The depth the severity fit's first run takes: :func:`first_depth`, or with ``scout`` = (the
    record's analysis before the null, its angle frame, the settings) the depth a :func:`short_run`
    there says the record's power needs (power ∝ depth²), so that the fit's one step starts near
    its answer (the model is not linear in the depth:
    :func:`epicycle.diagnosis.severity.secant_depth`)."""
    depth = first_depth(config)
    if scout is not None:
        record, frame, settings = scout
        measured = float(sized_excess(record, location).sum())
        spall = equivalent_spall(config, location, depth)
        run = short_run(spall, location, record, frame, settings, fs, chans, duration, config)
        model = float(sized_excess(run, location).sum())
        if measured > 0 and model > 0:
            depth *= min(max(math.sqrt(measured / model), 1 / 30), 30.0)
    return depth


@dataclass(frozen=True)
class EarlyFit:
    """The severity fit's model runs for a ``location`` guessed from the record, started before the
    location is decided (beside the null's healthy run: :func:`start_fit`).

    Attributes
    ----------
    location : str
        The guessed location.
    depth : Future of float
        The depth of the first run (:func:`scout_depth`).
    first : Future of Recording
        The first run (:func:`fit_run` at ``depth``), in time.
    short : tuple of Future of Recording
        The model-form runs at ``depth`` (:func:`short_configs`, in that order), in the record's
        angle domain; empty when they were not started.
    """

    location: str
    depth: Future
    first: Future
    short: tuple[Future, ...] = ()
    pool: ThreadPoolExecutor | None = None

    def close(self, wait: bool = True) -> None:
        """Cancel the runs not started, and wait for the others (with ``wait``: nothing runs on
        after the diagnosis; without, as soon as the guess is known wrong)."""
        if self.pool is not None:
            self.pool.shutdown(wait=wait, cancel_futures=True)


def start_fit(
    config,
    location: str,
    duration: float,
    fs: float,
    chans: Sequence[str],
    along=None,
    scout=None,
    model_form: bool = True,
) -> EarlyFit:
    """Start the severity fit's runs for a defect on ``location`` (:class:`EarlyFit`), two at a
    time (the solver and the kernel release the GIL): the first run's depth (:func:`scout_depth`
    with ``scout``), the first run along ``along`` (a
    :class:`~epicycle.diagnosis.profile.ProfileDrive`, or ``duration`` s at the mean speed), then,
    with ``model_form`` and ``scout``, the model-form runs at that depth."""
    pool = ThreadPoolExecutor(max_workers=2)
    depth = pool.submit(scout_depth, config, location, fs, chans, duration, scout)

    def first() -> Recording:  # waits for the depth, submitted before it: no deadlock
        return fit_run(equivalent_spall(config, location, depth.result()), duration, fs, chans, along)

    first_run = pool.submit(first)
    if not (model_form and scout is not None):
        return EarlyFit(location, depth, first_run, (), pool)
    configs = pool.submit(lambda: short_configs(config, location, depth.result()))

    def short(i: int) -> Recording:
        run = configs.result()[i]
        return short_record(run, location, scout[0].frequencies, scout[1], fs, chans, duration)

    n = len(perturbations(config)) + 2  # short_configs's
    return EarlyFit(location, depth, first_run, tuple(pool.submit(short, i) for i in range(n)), pool)


def fit_analysis(record: Recording, base, analysis: LineAnalysis, settings) -> LineAnalysis:
    """A model run (in the record's angle domain) analysed as the severity fit reads it: as
    ``base``, with the record ``analysis``'s families and carrier frequency, no thresholds, no
    indicators."""
    given = {"thresholds": dict.fromkeys(analysis.families, 1.0), "families": analysis.families}
    return analyse(record, base, settings, analysis.carrier_hz, indicators=False, **given)
