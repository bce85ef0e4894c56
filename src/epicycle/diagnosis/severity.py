"""Step 6 of the diagnosis: the size of an equivalent spall (and root crack) that explains the
measured excess family power, by simulating the configured model at the record's speed."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from epicycle.config import Crack, Spall
from epicycle.diagnosis.analysis import LineAnalysis, analyse
from epicycle.diagnosis.lines import DEFECT_FREQUENCY
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.diagnosis.uncertainty import (
    SeverityEstimate,
    assess,
    crack_width_periods,
    perturbations,
    sized_excess,
    static_mesh_deflection,
    static_mesh_force,
)
from epicycle.dynamics.machines import operating_point
from epicycle.dynamics.model import build_model
from epicycle.dynamics.nominal import report
from epicycle.dynamics.simulation import simulate
from epicycle.errors import EpicycleError
from epicycle.gears.geometry import derive_geometry
from epicycle.io import Recording

FIT_ITERATIONS = 6
CRACK_ITERATIONS = 2  # the secant step from two runs
# the runs behind the model-form spread and the crack fit: this many periods of the located
# defect's frequency, after SETTLING_PERIODS left out (ratios between runs of one length; the
# spall fit runs the full length)
SENSITIVITY_PERIODS = 16
SETTLING_PERIODS = 4
MAX_CRACK_LOSS = 0.95  # an equivalent crack past this loses the tooth: reported as "≥"
SECOND_STEP_LOG = 0.3  # a second spall run when the one step moved the depth by more than e^±0.3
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
# same CPU; on the paper rig (stability-limited) 0.66 took 0.6 of it
RK23_SHARE = 0.75
PROBE_MESH_PERIODS = 10  # the probe's length, from the operating point


def config_at_speed(config, carrier_hz: float):
    """The configuration adjusted so its steady carrier frequency is ``carrier_hz`` (the speed
    controller's set point, or the motor's torque or voltage scaled from the operating point)."""

    g = derive_geometry(config.gear_set, literal=config.model.paper_literal)
    w_c = 2 * math.pi * carrier_hz
    w_in = w_c if config.model.drive == "carrier" else w_c * g.ratio
    sets: dict[str, Any] = {"model.nominal_input_speed": w_in, "solver.initial_state": "operating_point"}
    gen = config.generator
    if config.controller.enabled:
        sets["controller.set_point"] = w_in
        sets["controller.set_point_file"] = None  # constant speed: no set-point profile
    elif gen.enabled and gen.kind == "pmsg" and config.motor.kind == "torque":
        pass  # the generator brakes with its torque demand at any speed: the speed is the start's
    else:
        op = operating_point(config, build_model(config))
        scale = w_in / op.input_speed
        if config.motor.kind == "torque":
            sets["motor.torque"] = config.motor.torque * scale
        else:
            sets["motor.voltage"] = config.motor.voltage * scale
    return config.with_overrides(sets)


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


def model_config(config):
    """``config`` as the diagnosis runs its model: the solver's absolute tolerance raised to
    :data:`MODEL_ATOL` (never lowered); its method is the diagnosis's choice
    (:func:`model_method`, set once on the configuration every run derives from)."""
    if config.solver.atol >= MODEL_ATOL:
        return config
    return config.with_overrides({"solver.atol": MODEL_ATOL})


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


def short_run(
    config, location: str, analysis: LineAnalysis, frame, settings, fs: float, chans, duration: float, base
) -> LineAnalysis:
    """A model run of the model-form runs' kind (:func:`severity`): ``config`` at the mean speed for
    ``SENSITIVITY_PERIODS`` of ``location``'s defect period (at least 5.5 periods of the lowest
    defect frequency, at most ``duration``) after ``SETTLING_PERIODS``, in the record's angle
    domain (``frame``), analysed as ``base`` with ``analysis``'s families."""
    period = 1 / (analysis.frequencies[DEFECT_FREQUENCY[location]] * frame.carrier_hz)
    lowest = min(analysis.frequencies[v] for v in DEFECT_FREQUENCY.values()) * frame.carrier_hz
    span = min(max(SENSITIVITY_PERIODS * period, 5.5 / lowest), duration)
    run = simulated_recording(config, span, fs, chans, SETTLING_PERIODS * period)
    return fit_analysis(frame.record(run), base, analysis, settings)


def fit_analysis(record: Recording, base, analysis: LineAnalysis, settings) -> LineAnalysis:
    """A model run (in the record's angle domain) analysed as the severity fit reads it: as
    ``base``, with the record ``analysis``'s families and carrier frequency, no thresholds, no
    indicators."""
    given = {"thresholds": dict.fromkeys(analysis.families, 1.0), "families": analysis.families}
    return analyse(record, base, settings, analysis.carrier_hz, indicators=False, **given)


def first_fit_run(
    config, location: str, duration: float, fs: float, chans: Sequence[str], along=None, scout=None
) -> tuple[float, Recording]:
    """The severity fit's first run (:func:`fit_run`) for a defect on ``location``, and its depth:
    the equivalent spall of :func:`first_depth`, or with ``scout`` = (the record's analysis before
    the null, its angle frame, the settings) of the depth a :func:`short_run` there says the
    record's power needs (power ∝ depth²), so that the fit's one step starts near its answer (the
    model is not linear in the depth: :func:`secant_depth`). The diagnosis may start it before the
    location is decided."""
    depth = first_depth(config)
    if scout is not None:
        record, frame, settings = scout
        measured = float(sized_excess(record, location).sum())
        spall = equivalent_spall(config, location, depth)
        run = short_run(spall, location, record, frame, settings, fs, chans, duration, config)
        model = float(sized_excess(run, location).sum())
        if measured > 0 and model > 0:
            depth *= min(max(math.sqrt(measured / model), 1 / 30), 30.0)
    return depth, fit_run(equivalent_spall(config, location, depth), duration, fs, chans, along)


def fit_size(
    model_excess: Callable[[float], float],
    measured: float,
    size: float,
    ceiling: float,
    iterations: int = FIT_ITERATIONS,
) -> float | None:
    """The size whose simulated excess power ``model_excess(size)`` matches ``measured``.

    Power ∝ size^p with p = 2 to start (small defects), then the secant slope in log-log (clipped
    to [0.5, 8]; a deep crack grows faster); at most ``iterations`` simulations, stopping on a
    step below 2 % or at ``ceiling``. None when the model shows no excess power. With one
    iteration the answer is the first step: exact when the power is ∝ size² (an error in a linear
    mesh).

    Examples
    --------
    >>> round(fit_size(lambda d: 3.0 * d**2, 12.0, 1.0, math.inf), 4)
    2.0
    >>> round(fit_size(lambda d: 3.0 * d**2, 12.0, 0.1, math.inf, iterations=1), 12)
    2.0
    """
    slope, last = 2.0, None
    for _ in range(iterations):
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


def secant_depth(first: tuple[float, float], second: tuple[float, float], measured: float) -> float:
    """The depth whose power is ``measured`` on the power law through two runs, (depth, power)
    each: ``d₂·(measured/P₂)^(1/p)``, ``p = log(P₂/P₁)/log(d₂/d₁)`` clipped to [0.5, 8]
    (:func:`fit_size`'s step).

    The model is not linear in a spall's depth even without tooth separation: the defect moves the
    gears' angles, and the mesh stiffness follows the angles. On the paper rig the defect's
    motor-current signal of a 20 µm ring spall departs by 1.8 % RMS from 20/3.6 times that of a
    3.6 µm spall, at any solver tolerance and all along the run; its power is 3.4 % lower. One step
    from the fit's first depth (power ∝ depth² taken) put 20–30 µm ring spalls 1.4–2.4 % shallow
    and a 25 µm planet spall 1.0 % (noise-free paper records); fitted to convergence with full
    runs, 0.03 % and 0.2 %; with this second step (and the sizing floors), −0.03 to −0.05 % and
    −0.02 %.

    Examples
    --------
    >>> round(secant_depth((1.0, 1.0), (3.0, 9.0), 16.0), 9)      # power ∝ depth²
    4.0
    >>> round(secant_depth((1.0, 1.0), (4.0, 8.0), 8.0 * 1.5**1.5), 9)   # ∝ depth^1.5
    6.0
    """
    (d1, p1), (d2, p2) = first, second
    if not (p1 > 0 and p2 > 0) or d1 == d2:
        return d2
    slope = min(max(math.log(p2 / p1) / math.log(d2 / d1), 0.5), 8.0)
    return d2 * (measured / p2) ** (1 / slope)


def severity(
    recording,
    at_speed,
    location: str,
    analysis: LineAnalysis,
    settings: DiagnosisSettings,
    duration: float,
    fs: float,
    chans: Sequence[str],
    frame,
    along=None,
    early=None,
) -> SeverityEstimate | None:
    """The equivalent spall depth (m) matching the measured excess family power of ``location``,
    the equivalent root crack, the TE area and their 95 % intervals
    (:func:`epicycle.diagnosis.uncertainty.assess`), or None when nothing is to fit.

    ``recording`` is in the carrier-angle domain of ``frame``
    (:class:`epicycle.diagnosis.angle.AngleFrame`); the model runs (``duration`` s at ``fs``,
    channels ``chans``, at the record's mean speed) are brought to the same domain and analysed
    with the record's families from ``analysis``. In a linear mesh (no tooth separation, no
    backlash) the spall's power is nearly ∝ depth²: one run gives a step, and when the step moved
    the depth by more than ``e^±SECOND_STEP_LOG`` a second run there corrects it
    (:func:`secant_depth`) beside the model-form runs; otherwise :func:`fit_size` iterates. (The
    diagnosis's early run starts near the answer: :func:`first_fit_run`.)
    The model-form runs (:func:`epicycle.diagnosis.uncertainty.perturbations`, and the nominal
    model they are compared with) are shorter: ``SENSITIVITY_PERIODS`` of the located defect's
    period after ``SETTLING_PERIODS`` (at least 5.5 periods of the lowest defect frequency, at
    most ``duration``; they and the nominal run sit at the one step's depth). The equivalent crack
    is the loss whose run of that kind carries the nominal run's power; its power is not quadratic
    in its loss: ``CRACK_ITERATIONS`` runs, from the loss whose first-order TE area is the spall's,
    then moved with the second step (loss × depth/step, first order). With ``along`` (a
    :class:`~epicycle.diagnosis.profile.ProfileDrive`: the record's speed varies) the spall fit's
    runs follow the record's own operating profile for its whole length, as the null's healthy
    model does (a swing sweeps the mesh load and the modes the family's lines sit on); the
    model-form and crack runs stay at the mean speed, compared with the nominal run of their kind.
    ``early``: ``(location, future)``, the fit's first run (:func:`first_fit_run`) started before
    for a guessed location; used when the guess is ``location``.
    """
    measured = float(sized_excess(analysis, location).sum())
    if measured <= 0:
        return None
    runs: dict[str, tuple[float, LineAnalysis]] = {}

    def power(a: LineAnalysis) -> float:  # what the fit matches (the sizing's floors)
        return float(sized_excess(a, location).sum())

    guess, ahead = early or (None, None)
    start = ahead.result()[0] if guess == location else first_depth(at_speed)

    def spall(depth: float) -> float:  # along the record's profile when it varies
        if guess == location and depth == start:
            record = ahead.result()[1]
        else:
            record = fit_run(equivalent_spall(at_speed, location, depth), duration, fs, chans, along)
        fitted = fit_analysis(frame.record(record), at_speed, analysis, settings)
        runs["spall"] = (depth, fitted)
        return power(fitted)

    linear = not (at_speed.mesh.tooth_separation or at_speed.mesh.backlash > 0)

    def short(config) -> LineAnalysis:  # at the mean speed, after settling, in the record's domain
        return short_run(config, location, analysis, frame, settings, fs, chans, duration, at_speed)

    depth = fit_size(spall, measured, start, math.inf, 1 if linear else FIT_ITERATIONS)
    if depth is None:
        return None
    # the one step's depth, where the model-form runs go, and the first run's power
    step, at_start = depth, power(runs["spall"][1])
    mesh = "ring" if location == "ring" else "sun"
    gs = at_speed.gear_set
    teeth = {"sun": gs.sun_teeth, "planet": gs.planet_teeth, "ring": gs.ring_teeth}[location]
    first_loss = (
        depth
        * (10.0 / 360 * teeth)
        / (static_mesh_deflection(at_speed, mesh) * crack_width_periods(at_speed, location, mesh))
    )

    def crack(loss: float) -> float:
        runs["crack"] = (loss, short(equivalent_crack(at_speed, location, loss)))
        return power(runs["crack"][1])

    # the solver and the kernel release the GIL: on two cores the runs go side by side
    with ThreadPoolExecutor(max_workers=2) as pool:
        # a linear mesh's one step, corrected by a second run at its depth, first in the queue,
        # when the step went far (one step's error ≈ 1.1 % per unit of log(step/start) on the
        # paper rig's ring: SECOND_STEP_LOG keeps it under 0.35 %)
        far = abs(math.log(step / start)) >= SECOND_STEP_LOG
        second = pool.submit(spall, step) if linear and far else None
        nominal = equivalent_spall(at_speed, location, step)
        configs = [nominal] + [nominal.with_overrides(o) for _, o, _ in perturbations(at_speed)]
        varied_runs = [pool.submit(short, config) for config in configs]
        # the equivalent crack: the loss whose run of the model-form runs' kind carries the power
        # of the nominal one (the spall at the step's depth), from the loss whose first-order TE
        # area is the spall's (CRACK_ITERATIONS runs, in this thread beside the pool's; as the
        # record's speed varies, crack and spall on one gear are taken to follow the profile
        # alike); then moved with the second step's depth, to first order
        target = power(varied_runs[0].result())
        loss = None  # a nominal run with no excess on the family: no crack to match it
        if target > 0:
            loss = fit_size(crack, target, min(max(first_loss, 0.01), 0.5), MAX_CRACK_LOSS, CRACK_ITERATIONS)
        if second is not None:
            depth = secant_depth((start, at_start), (step, second.result()), measured)
            if loss is not None and loss < MAX_CRACK_LOSS:  # at the ceiling it stays "≥"
                loss = min(loss * depth / step, MAX_CRACK_LOSS)
        varied = [run.result() for run in varied_runs]
    return assess(
        analysis, location, at_speed, depth, loss, runs, varied, settings.seed + 1, MAX_CRACK_LOSS, step
    )
