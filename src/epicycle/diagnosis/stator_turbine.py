"""The turbine itself as the diagnosis model of a stator-current record (issue 13).

A configuration with a ``[rotor]`` and the PMSG (``nrel-5mw-turbine`` with ``generator.kind =
"pmsg"``, the preset ``nrel-5mw-turbine-pmsg``) is the machine a turbine's stator record was taken
on: the rotor on its compliant low-speed shaft, the stage, the generator behind its converter. Its
healthy run (the null's lines) and the severity fit's runs (the fitted spall, the model-form runs,
the crack) are runs of that turbine at **the record's operating point**, in steady wind:

* **speed and load from the record**: the mean carrier speed ``ω_c`` (the electrical angle's
  mean rate over ``p·G·r_out``) and the mean generator torque ``T = 1.5·p·ψ_m·|i|``
  (:func:`epicycle.diagnosis.stator_profile.stator_torque`);
* **the steady wind that holds them**: below rated speed (region 2, zero pitch) the wind ``v``
  at which the aerodynamic torque at ``ω_c`` balances ``T`` through the gears (``brentq`` on the
  turbine's own operating point, :func:`epicycle.dynamics.turbine.turbine_operating_point`, its
  start speed set to ``ω_c``: Cq(λ, β) of the turbine's table); at rated speed (region 3, within
  :data:`RATED_SHARE` of ``VS_RefSpd``) speed and torque are the controller's rated ones whatever
  the wind, and the wind is the configuration's ``wind.mean_speed`` when that lies above rated,
  else :data:`REGION3_WIND` (the pitch that balances it follows; the sizes hardly depend on it,
  docs/generator.md);
* **the controller held at that point**: ``turbine_controller.kind = "fixed"`` with the generator
  torque and pitch of that steady state. ROSCO at a steady wind holds the same demands (a 20 µm
  sun spall under ROSCO in a steady 8 m/s wind is sized 20.6 µm by the held model,
  docs/generator.md), and its compiled library keeps its state in module variables, so two of its
  runs cannot go side by side in one process as the severity fit's model-form runs do;
* **the fit on the lines the record can measure** (:func:`measurable_family`): the family's lines
  that the wind's excitation of the drivetrain mode (or the noise) buries in the record, while the
  steady model carries them, are left out of the fit.

The record's own swing (turbulence: ±4 % at 16 m/s, −6…+8 % at 8 m/s) is not rebuilt: the model
runs at its mean, as a DC record's severity fit does (docs/generator.md measures what that costs).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.optimize import brentq

RATED_SHARE = 0.01  # a record's mean speed within 1 % of the controller's rated speed: region 3
REGION3_WIND = 16.0  # m/s: the wind of a region-3 record when the configuration's is below rated
FIXED_STEP = 0.01  # s: the held controller's period (the turbine's own, ROSCO's)
WIND_RANGE = (3.0, 25.0)  # m/s: where the region-2 wind is looked for (cut-in to cut-out)


def is_turbine_model(config) -> bool:
    """Whether ``config`` is a turbine with a PMSG: the model this module runs."""
    gen = config.generator
    return config.rotor is not None and gen.enabled and gen.kind == "pmsg"


def turbine_at_record(config, carrier_speed: float, torque: float):
    """``config`` (a turbine with a PMSG) in the steady wind whose operating point has the mean
    carrier speed ``carrier_speed`` (rad/s) and generator torque ``torque`` (N·m) of a record,
    its controller held at that point (see the module text); the overrides say what was inferred
    (``wind.mean_speed``, ``turbine_controller.generator_torque``, ``pitch_deg``).

    Examples
    --------
    A record at the steady 8 m/s operating point gives 8 m/s back:

    >>> from epicycle.config import load_preset
    >>> from epicycle.dynamics.turbine import turbine_operating_point
    >>> from epicycle.io import read_model_inputs
    >>> cfg = load_preset("nrel-5mw-turbine-pmsg", {"wind.mean_speed": 8.0})
    >>> op = turbine_operating_point(cfg, read_model_inputs(cfg).turbine, 8.0)
    >>> at = turbine_at_record(cfg, op.rotor_speed, op.generator_torque)
    >>> round(at.wind.mean_speed, 6), at.turbine_controller.kind
    (8.0, 'fixed')
    """
    from epicycle.dynamics.turbine import turbine_operating_point
    from epicycle.io import read_model_inputs

    data = read_model_inputs(config).turbine
    rated = rated_carrier_speed(config, data)
    steady = {"wind.turbulence_intensity": 0.0, "wind.file": None}
    if carrier_speed < rated * (1 - RATED_SHARE):  # region 2: the wind that balances T at ω_c
        held = config.with_overrides({**steady, "turbine_controller.initial_rotor_speed": carrier_speed})

        def excess(v: float) -> float:
            return turbine_operating_point(held, data, v).generator_torque - torque

        low, high = WIND_RANGE
        if excess(low) > 0 or excess(high) < 0:
            wind = low if excess(low) > 0 else high
        else:
            wind = brentq(excess, low, high, xtol=1e-9)
        op = turbine_operating_point(held, data, wind)
    else:  # region 3: rated speed and torque at any wind above rated
        own = config.wind.mean_speed
        held = config.with_overrides({**steady, "turbine_controller.initial_rotor_speed": None})
        above = own is not None and turbine_operating_point(held, data, own).pitch > 0
        wind = own if above else REGION3_WIND
        op = turbine_operating_point(held, data, wind)
    return config.with_overrides(
        {
            **steady,
            "wind.mean_speed": float(wind),
            "turbine_controller.kind": "fixed",
            "turbine_controller.file": None,
            "turbine_controller.time_step": FIXED_STEP,
            "turbine_controller.generator_torque": float(op.generator_torque),
            "turbine_controller.pitch_deg": math.degrees(op.pitch),
            "turbine_controller.initial_rotor_speed": float(op.rotor_speed),
            # the same point for the stage's own steady state (the severity fit's mesh force)
            "generator.torque_demand": float(op.generator_torque),
            "model.nominal_input_speed": float(op.rotor_speed),
        }
    )


def rated_carrier_speed(config, data) -> float:
    """The controller's rated rotor (carrier) speed, rad/s: ``VS_RefSpd`` over the gear ratio."""
    from epicycle.diagnosis.stator import generator_turns_per_carrier_turn

    return float(data.discon["VS_RefSpd"]) / generator_turns_per_carrier_turn(config)


def turbine_model_rate(config, fs: float) -> float:
    """The model runs' sample rate ``fs`` (Hz), for a turbine raised to a whole number of samples
    per controller period (``turbine_controller.time_step``); other configurations' unchanged.

    Examples
    --------
    >>> from epicycle.config import load_preset
    >>> turbine_model_rate(load_preset("nrel-5mw-turbine"), 731.2)
    800.0
    >>> turbine_model_rate(load_preset("nrel-5mw"), 731.2)
    731.2
    """
    if config.rotor is None:
        return fs
    step = config.turbine_controller.time_step if config.turbine_controller is not None else 0.01
    return math.ceil(fs * step - 1e-9) / step


def mean_carrier_speed(recording) -> float | None:
    """The mean carrier speed of a record with a carrier angle (rad/s), else None.

    Examples
    --------
    >>> import numpy as np
    >>> from epicycle.io import Recording
    >>> t = np.arange(1001) / 100.0
    >>> rec = Recording("r", 100.0, {"i": np.ones(t.size)}, 1.2 * t + 0.1 * np.sin(t))
    >>> bool(round(mean_carrier_speed(rec), 6) == round(1.2 + 0.1 * np.sin(10.0) / 10.0, 6))
    True
    """
    angle = recording.carrier_angle
    if angle is None or len(angle) < 2:
        return None
    return float((angle[-1] - angle[0]) * recording.fs / (len(angle) - 1))


def measurable_family(analysis, at_speed, location: str, settings, sim, frame):
    """The record's analysis with ``location``'s family cut to the lines the record can measure,
    for the severity fit of a turbine stator record; the fit's first run (an
    :class:`~epicycle.diagnosis.model.EarlyFit`, its model-form runs left to the fit) to pass
    on as :func:`epicycle.diagnosis.severity.severity`'s ``early``; and a note ('' when no line is
    left out, the operating point all the same).

    In turbulent wind the drivetrain mode (2.19 Hz on ``nrel-5mw-turbine``), which the wind
    itself excites, raises the record's floor around it by orders of magnitude: a family line
    there (the sun's 2nd harmonic at 8 m/s, 2.7 Hz) is buried (its lobe under the noise expected
    in it), its excess ≈ 0 in the record, while the steady model at the mean operating point
    carries its full power there — the fit would match the record's other lines' power with the
    model's buried one, and come out low (a 20 µm sun spall 8–10 µm). A line enters the fit when
    the *model's* power on it at the fitted depth (the first run's per-line excess as the fit reads
    it, :func:`epicycle.diagnosis.uncertainty.sized_excess`, ∝ depth² in a linear mesh) stands
    above the record's floor in its lobe (:func:`epicycle.diagnosis.lines.lobe_noise` with the
    sizing's guard, which keeps the left-out lines out of the floors), the fitted depth the one
    those lines give (:func:`kept_lines`): a choice made on the model's lines and the record's
    floors, not on the record's noisy line powers. (In a mesh with tooth separation or backlash
    the power is not ∝ depth²: the choice is then approximate; the fit itself still iterates.)
    """
    from epicycle.diagnosis.lines import lobe_noise, noise_floors
    from epicycle.diagnosis.model import fit_analysis, start_fit
    from epicycle.diagnosis.uncertainty import sized_excess, sizing_guard

    duration, fs, chans = sim
    early = start_fit(at_speed, location, duration, fs, chans, model_form=False)
    lines = analysis.families[location]
    model = fit_analysis(frame.record(early.first.result()), at_speed, analysis, settings)
    per_line = sized_excess(model, location).sum(axis=0)  # what the severity fit matches, per line
    measured = sized_excess(analysis, location).sum(axis=0)
    guard, detection = sizing_guard(analysis, location), analysis.guard()
    floor = sum(
        lobe_noise(f, p, lines, guard, noise_floors(f, p, lines, detection))
        for f, p in analysis.spectra.values()
    )
    keep = kept_lines(per_line, measured, floor)
    ctrl = at_speed.turbine_controller
    point = (
        f"the turbine at the record's operating point (steady {at_speed.wind.mean_speed:.3g} m/s wind, "
        f"generator torque {ctrl.generator_torque:.4g} N·m, pitch {ctrl.pitch_deg:.2g}°, held)"
    )
    if keep.all() or not keep.any():
        return analysis, early, f"severity model: {point}"
    families = {**analysis.families, location: lines[keep]}
    hz = ", ".join(f"{x * frame.carrier_hz:.3g}" for x in lines[keep])
    note = (
        f"severity model: {point}; fitted on {keep.sum()} of the {lines.size} {location}-family lines "
        f"({hz} Hz): "
        "on the others the model's line at the fitted size lies under the record's floor (its noise, "
        "or the wind's own excitation of the drivetrain)"
    )
    return replace(analysis, families=families), early, note


def kept_lines(model: np.ndarray, measured: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """The lines a size is fitted on (a mask): those on which the model's line at the fitted size
    stands above the record's floor, the fitted size being the one those lines give.

    ``model`` is the model's excess power per line at some depth d₁, ``measured`` the record's,
    ``floor`` the noise the record's analysis expects in each line's lobe. In a linear mesh line k
    rises above its floor from the depth ``d_k = d₁·√(floor_k/model_k)``. Taking the lines in that
    order, a set of the first j is *consistent* when its fit ``d = d₁·√(Σ measured/Σ model)`` has
    its last line above the floor and the next one not (``d_j ≤ d < d_{j+1}``); the largest
    consistent set is kept (the most lines, the least noise). With none, the set whose fit lies
    nearest its bracket (in log; the largest of equals); with no excess on any line, every line.
    (On the 60 s turbulent records of benchmarks/bench_stator.py the first consistent set was, for
    two planet records at 16 m/s, a single line whose noise put the fit at 9–12 µm for 20 µm, the
    largest 3–4 lines; a third, with no consistent set, had 10.4 µm from its first line where the
    nearest set, 3 lines, gives 17.9 µm.)

    Examples
    --------
    Two lines the record measures as the model predicts (depth 2·d₁: 4× the power), one the model
    puts under a floor the record's own turbulence raises (the record shows nothing there):

    >>> model = np.array([1.0, 0.5, 4.0])
    >>> measured = np.array([4.0, 2.0, 0.0])
    >>> floor = np.array([0.1, 0.1, 100.0])
    >>> kept_lines(model, measured, floor).tolist()
    [True, True, False]
    """
    order = [k for k in np.argsort(-model / np.maximum(floor, 1e-300), kind="stable") if model[k] > 0]
    onset = np.sqrt(np.maximum(floor, 0.0) / np.where(model > 0, model, np.inf))  # d_k / d₁
    keep = np.zeros(model.size, dtype=bool)
    best, chosen = math.inf, None
    for j, k in enumerate(order):
        keep[k] = True
        if not measured[keep].sum() > 0:
            continue
        fit = math.sqrt(measured[keep].sum() / model[keep].sum())
        following = onset[order[j + 1]] if j + 1 < len(order) else math.inf
        # how far the fit lies outside [onset of the last line, onset of the next), in log
        above = math.log(fit / following) if math.isfinite(following) else 0.0
        miss = max(math.log(max(onset[k], 1e-300) / fit), above, 0.0)
        if miss <= best:  # the consistent (0) set with the most lines, else the nearest
            best, chosen = miss, keep.copy()
    return chosen if chosen is not None else np.ones(model.size, dtype=bool)
