"""Step 6 of the diagnosis: the size of an equivalent spall (and root crack) that explains the
measured excess family power, by simulating the configured model at the record's speed."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

from epicycle.diagnosis.analysis import LineAnalysis
from epicycle.diagnosis.model import (
    EarlyFit,
    equivalent_crack,
    equivalent_spall,
    first_crack_loss,
    first_depth,
    fit_analysis,
    fit_run,
    short_configs,
    short_record,
)
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.diagnosis.uncertainty import SeverityEstimate, assess, sized_excess
from epicycle.dynamics.machines import operating_point
from epicycle.dynamics.model import build_model
from epicycle.gears.geometry import derive_geometry
from epicycle.io import Recording

FIT_ITERATIONS = 6
CRACK_ITERATIONS = 2  # the secant step from two runs
MAX_CRACK_LOSS = 0.95  # an equivalent crack past this loses the tooth: reported as "≥"
SECOND_STEP_LOG = 0.3  # a second spall run when the one step moved the depth by more than e^±0.3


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


def fit_crack(
    run: Callable[[float], LineAnalysis], power: Callable[[LineAnalysis], float], target: float, first: float
) -> tuple[float | None, tuple[float, LineAnalysis] | None]:
    """The equivalent crack: the loss whose run (``run(loss)``, of the model-form runs' kind)
    carries the power ``target`` of the nominal one, from the loss ``first`` whose first-order TE
    area is the spall's (``CRACK_ITERATIONS`` runs; as the record's speed varies, crack and spall
    on one gear are taken to follow the profile alike), and its last run as (loss, analysis);
    (None, None) when the nominal run has no excess on the family (``target`` ≤ 0).

    Examples
    --------
    A "run" whose power grows as loss²: two runs, the second at the answer.

    >>> loss, (last, _) = fit_crack(lambda loss: loss, lambda a: 3.0 * a**2, 0.12, 0.1)
    >>> round(loss, 9), round(last, 9)
    (0.2, 0.2)
    """
    if target <= 0:
        return None, None
    last: list[tuple[float, LineAnalysis]] = []

    def excess(loss: float) -> float:
        last[:] = [(loss, run(loss))]
        return power(last[0][1])

    return fit_size(excess, target, first, MAX_CRACK_LOSS, CRACK_ITERATIONS), last[0]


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
    early: EarlyFit | None = None,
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
    (:func:`secant_depth`) beside the model-form runs; otherwise :func:`fit_size` iterates.
    The model-form runs (:func:`epicycle.diagnosis.model.short_configs`: the nominal model, the
    crack fit's first, the nominal model with each of
    :func:`epicycle.diagnosis.uncertainty.perturbations`) are shorter
    (:func:`epicycle.diagnosis.model.short_record`) and sit at one depth: the first run's when
    ``early`` started them and the fitted depth stayed within ``e^±SECOND_STEP_LOG`` of it, else
    the one step's (the fitted one in a mesh that is not linear). The equivalent crack is the loss
    whose run of that kind carries the nominal run's power; its power is not quadratic in its loss:
    ``CRACK_ITERATIONS`` runs, from the loss whose first-order TE area is the spall's, then moved
    by the fitted depth over theirs (first order). With ``along`` (a
    :class:`~epicycle.diagnosis.profile.ProfileDrive`: the record's speed varies) the spall fit's
    runs follow the record's own operating profile for its whole length, as the null's healthy
    model does (a swing sweeps the mesh load and the modes the family's lines sit on); the
    model-form and crack runs stay at the mean speed, compared with the nominal run of their kind.
    ``early``: the fit's runs started before for a guessed location
    (:class:`epicycle.diagnosis.model.EarlyFit`); used when the guess is ``location``.
    """
    measured = float(sized_excess(analysis, location).sum())
    if measured <= 0:
        return None
    runs: dict[str, tuple[float, LineAnalysis]] = {}

    def power(a: LineAnalysis) -> float:  # what the fit matches (the sizing's floors)
        return float(sized_excess(a, location).sum())

    right = early is not None and early.location == location
    start = early.depth.result() if right else first_depth(at_speed)

    def spall(depth: float) -> float:  # along the record's profile when it varies
        if right and depth == start:
            record = early.first.result()
        else:
            record = fit_run(equivalent_spall(at_speed, location, depth), duration, fs, chans, along)
        fitted = fit_analysis(frame.record(record), at_speed, analysis, settings)
        runs["spall"] = (depth, fitted)
        return power(fitted)

    linear = not (at_speed.mesh.tooth_separation or at_speed.mesh.backlash > 0)
    started = early.short if right else ()  # the model-form runs' records, at the first depth

    def analysed(record: Recording) -> LineAnalysis:  # a short run as the fit reads it
        return fit_analysis(record, at_speed, analysis, settings)

    def short(config) -> LineAnalysis:  # at the mean speed, after settling, in the record's domain
        return analysed(short_record(config, location, analysis.frequencies, frame, fs, chans, duration))

    def crack_fit(at: float, nominal: Future, first_run=None):  # fit_crack, from a spall at ``at``
        first = first_crack_loss(at_speed, location, at)

        def run(loss: float) -> LineAnalysis:  # the first one ``first_run`` when it was started
            if first_run is not None and loss == first:
                return analysed(first_run.result())
            return short(equivalent_crack(at_speed, location, loss))

        return fit_crack(run, power, power(nominal.result()), first)

    # the solver and the kernel release the GIL: on two cores the runs go side by side
    with ThreadPoolExecutor(max_workers=2) as pool:
        if started:  # analysed, and the crack fitted, while the first run ends
            early_varied = [pool.submit(lambda: analysed(started[0].result()))]
            early_crack = pool.submit(crack_fit, start, early_varied[0], started[1])
            early_varied += [pool.submit(lambda r=r: analysed(r.result())) for r in started[2:]]
        depth = fit_size(spall, measured, start, math.inf, 1 if linear else FIT_ITERATIONS)
        # the one step's depth (the fitted one in a mesh that is not linear), the first run's power
        step, at_start = depth, power(runs["spall"][1]) if depth is not None else 0.0
        # a step that went far: in a linear mesh a second run at its depth corrects it (one step's
        # error ≈ 1.1 % per unit of log(step/start) on the paper rig's ring: SECOND_STEP_LOG keeps
        # it under 0.35 %), and the model-form runs started at the first depth are not used (the
        # family's power is not ∝ depth² where the healthy model's lines touch it)
        far = depth is not None and abs(math.log(step / start)) >= SECOND_STEP_LOG
        if started and (depth is None or far):
            for run in (*early_varied, early_crack):
                run.cancel()
            early.close(wait=False)
        if depth is None:
            return None
        second = pool.submit(spall, step) if linear and far else None
        reuse = bool(started) and not far
        at = start if reuse else step
        if reuse:
            varied, (loss, crack_run) = early_varied, early_crack.result()
        else:  # the model-form runs in the pool, the crack fit in this thread
            nominal, _, *others = short_configs(at_speed, location, at)
            varied = [pool.submit(short, config) for config in (nominal, *others)]
            loss, crack_run = crack_fit(at, varied[0])
        if second is not None:
            depth = secant_depth((start, at_start), (step, second.result()), measured)
        if loss is not None and loss < MAX_CRACK_LOSS:  # moved to the fitted depth, to first
            loss = min(loss * depth / at, MAX_CRACK_LOSS)  # order; at the ceiling it stays "≥"
        varied = [run.result() for run in varied]
    if crack_run is not None:
        runs["crack"] = crack_run
    return assess(
        analysis, location, at_speed, depth, loss, runs, varied, settings.seed + 1, MAX_CRACK_LOSS, at
    )
