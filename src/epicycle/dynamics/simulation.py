"""Time integration of the model and the :class:`SimulationResult` it returns.

The integrator is CyRK's compiled C++ solver suite (RK45 by default, chosen by measurement: see
benchmarks/bench_solver.py and the README) driving the numba-compiled right-hand side through a C
callback: no Python runs inside the time loop. The run is split into
segments of ``solver.chunk`` seconds of model time (fixed by the configuration, so the same inputs
always give the same outputs); between segments the state is checked and progress is reported
(:mod:`epicycle.dynamics.integration`). Before anything runs, the run's samples and memory are
checked against the ceilings of :mod:`epicycle.config.limits`; a run too long to hold in memory
streams to a file instead (:func:`epicycle.dynamics.stream.simulate_to_file`).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from epicycle.config import Config, Crack
from epicycle.config.limits import MAX_SAMPLES, STREAM_ROW_GROUP_BYTES, check_memory
from epicycle.dynamics.coordinates import coordinates
from epicycle.dynamics.integration import MemorySink, Run, integrate
from epicycle.dynamics.kernel import n_outputs, rhs_address
from epicycle.dynamics.layout import (
    KERNEL_SCALARS,
    LEDGER,
    N_PER_PLANET,
    PER_PLANET,
    output_index,
    state_size,
)
from epicycle.dynamics.ledger import EnergyLedger
from epicycle.dynamics.machines import operating_point
from epicycle.dynamics.model import Model, build_model
from epicycle.dynamics.pmsg import pmsg_channels, steady_state
from epicycle.dynamics.result import BlockSum, SimulationResult
from epicycle.dynamics.sensors import ring_sensor_signal
from epicycle.dynamics.turbine import check_controller_step, start_turbine, turbine_channels, with_wind
from epicycle.errors import ConfigError, ResourceError, SolverError
from epicycle.io import TABLE_SUFFIXES, ModelInputs, read_model_inputs
from epicycle.version import __version__

logger = logging.getLogger(__name__)

#: Channels a PMSG adds besides the kernel outputs: phase currents and voltages, the electrical
#: angle and the generator speed.
PMSG_EXTRA_CHANNELS = 8
#: Channels a compliant high-speed shaft adds besides its states: the generator's angle and the
#: shaft's spring energy.
HSS_EXTRA_CHANNELS = 2


@dataclass(frozen=True)
class _Scales:
    deflection: float
    velocity: float
    current_a: float
    voltage: float
    current_g: float
    energy: float
    stator_current: float
    stator_voltage: float


def _initial_state(config: Config, model: Model, op) -> np.ndarray:
    s = model.state
    y0 = np.zeros(model.n_state)
    if config.solver.initial_state == "rest":
        return y0
    g = model.geometry
    f = op.mesh_force
    k_s, k_r = model.mesh_stiffness
    x_r = 0.0
    if model.ring_free:
        theta_r = -model.n_planets * f * g.r_br / model.ring_support[0]
        x_r = g.r_br * theta_r
    x_n = x_r - f / k_r
    y0[s.carrier_speed] = op.carrier_speed
    y0[s.sun_deflection] = f / k_s - x_n
    y0[s.planet_deflections] = x_n
    y0[s.ring_deflection] = x_r
    y0[s.armature_current] = op.motor_current
    y0[s.controller_integral] = op.motor_voltage
    y0[s.generator_current] = op.generator_current
    r_s = config.generator.stator_resistance
    y0[s.stator_current_d], y0[s.stator_current_q] = op.stator_current_d, op.stator_current_q
    y0[s.current_integral_d] = r_s * op.stator_current_d  # the PI integrators' fixed point
    y0[s.current_integral_q] = r_s * op.stator_current_q
    return y0


def _tolerance_scales(config: Config, model, op) -> _Scales:
    k_min = min(config.mesh.sun_stiffness, config.mesh.ring_stiffness)
    # the defects' composite errors, m (a root crack's size is a stiffness loss, not a length)
    te = max((d.size for d in config.defects if not isinstance(d, Crack)), default=0.0)
    defl = max(abs(op.mesh_force) / k_min, te, 1e-9) if op is not None else max(te, 1e-6)
    omega_n = math.sqrt(config.mesh.sun_stiffness / model.masses[2])
    power = abs(op.input_torque * op.input_speed) if op is not None else 0.0
    i_s = math.hypot(op.stator_current_d, op.stator_current_q) if op is not None else 0.0
    return _Scales(
        deflection=defl,
        velocity=defl * omega_n,
        current_a=max(abs(op.motor_current), 1.0) if op else 1.0,
        voltage=max(abs(op.motor_voltage), 1.0) if op else 1.0,
        current_g=max(abs(op.generator_current), 1.0) if op else 1.0,
        energy=max(power, 1.0),
        stator_current=max(i_s, 1.0),
        stator_voltage=max(config.generator.stator_resistance * i_s, 1e-3),
    )


def absolute_tolerances(config: Config, model: Model, op) -> np.ndarray:
    """The solver's absolute tolerance of every state: ``solver.atol`` times each state's
    characteristic scale (static mesh deflection, its rate at the mesh's natural frequency, the
    operating currents and voltage, the input power for the ledger). ``op`` may be None."""
    scales = _tolerance_scales(config, model, op)
    atol = config.solver.atol
    s = model.state
    a = np.ones(model.n_state)
    a[s.sun_deflection], a[s.sun_velocity] = scales.deflection, scales.velocity
    a[s.planet_deflections] = scales.deflection
    a[s.planet_velocities] = scales.velocity
    a[s.ring_deflection], a[s.ring_velocity] = scales.deflection, scales.velocity
    a[s.armature_current] = scales.current_a
    a[s.controller_integral] = scales.voltage
    a[s.generator_current] = scales.current_g
    a[s.stator_current_d], a[s.stator_current_q] = scales.stator_current, scales.stator_current
    a[s.current_integral_d], a[s.current_integral_q] = scales.stator_voltage, scales.stator_voltage
    a[s.ledger] = scales.energy
    return atol * a


def memory_estimate(config: Config, n_samples: int, fs: float, output: str | None = None) -> int:
    """Bytes a run of ``n_samples`` at ``fs`` holds at its peak.

    Held in memory (``output`` None), 8 B × (2·states + kernel outputs + 5·planets + 6) per
    sample: the states (as integrated, then channel by channel), the kernel outputs, the channels
    computed from them and the ring transducer's temporaries; saved as ``.json``, 180 B more per
    value of every channel (Python floats in lists, then the text; measured).
    Streamed to ``.parquet`` or ``.csv`` (:func:`epicycle.dynamics.stream.simulate_to_file`), two
    segments of states and outputs and seven times a row group of channels
    (:data:`~epicycle.config.limits.STREAM_ROW_GROUP_BYTES`), whatever the duration.
    """
    n = config.gear_set.n_planets
    n_state = state_size(n, _hss(config))
    n_out = N_PER_PLANET * n + len(KERNEL_SCALARS)
    if output in TABLE_SUFFIXES:
        per_segment = max(1, round(config.solver.chunk * fs))
        return 8 * 2 * min(per_segment, n_samples) * (n_state + n_out) + 7 * STREAM_ROW_GROUP_BYTES
    held = 8 * n_samples * (2 * n_state + n_out + 5 * n + 6)
    return held + (180 * n_samples * column_count(config) if output == ".json" else 0)


def column_count(config: Config) -> int:
    """An upper bound on the columns of a saved run (``time`` and every channel)."""
    n = config.gear_set.n_planets
    hss = HSS_EXTRA_CHANNELS if _hss(config) else 0
    return 1 + state_size(n) + N_PER_PLANET * n + len(KERNEL_SCALARS) + 2 * n + PMSG_EXTRA_CHANNELS + hss


def _hss(config: Config) -> bool:
    """A turbine with a compliant high-speed shaft (its states and channels added)."""
    return config.drivetrain is not None and config.drivetrain.hss_stiffness is not None


def check_run(config: Config, duration: float, fs: float, output: str | None = None) -> int:
    """Check a run's duration, sample rate and resources before anything is read or built;
    returns its number of samples. ``output``: None (held in memory), or the suffix of the file it
    goes to (``.parquet`` and ``.csv`` stream, ``.json`` is written from memory).

    Raises
    ------
    ConfigError
        ``duration`` or ``fs`` not positive and finite, fewer than 2 samples; ``model.dof =
        "planar"`` (:func:`epicycle.dynamics.planar_simulation.simulate_planar` runs it).
    ResourceError
        More samples than :data:`~epicycle.config.limits.MAX_SAMPLES`, or more memory than
        :func:`~epicycle.config.limits.memory_limit` (:func:`memory_estimate`).
    """
    if config.model.dof != "torsional":
        raise ConfigError(
            f"model.dof = {config.model.dof!r}: this simulate runs the torsional model only (a planar "
            "configuration: epicycle.dynamics.planar_simulation.simulate_planar, which `epicycle "
            "simulate` routes it to)",
            parameter="model.dof",
        )
    if not (math.isfinite(duration) and duration > 0):
        message = f"duration must be a positive number of seconds (got {duration})"
        raise ConfigError(message, parameter="duration")
    if not (math.isfinite(fs) and fs > 0):
        raise ConfigError(f"fs must be a positive sample rate in Hz (got {fs})", parameter="fs")
    if config.rotor is not None:
        check_controller_step(config, fs)
    n_samples = round(duration * fs)
    if n_samples < 2:
        message = f"duration·fs = {duration * fs:.3g}: at least 2 samples are needed"
        raise ConfigError(message, parameter="duration")
    if n_samples > MAX_SAMPLES:
        raise ResourceError(
            f"duration·fs = {n_samples:,} samples, more than the {MAX_SAMPLES:,} of one run "
            "(epicycle.config.limits): shorten the run, lower fs, or split it into runs continued "
            "from each other's final_state",
            parameter="duration",
        )
    what = f"a run of {n_samples:,} samples (duration·fs)"
    if output in TABLE_SUFFIXES:
        what, way_out = what + " streamed", "use a shorter solver.chunk"
    elif output == ".json":
        what += " saved as JSON"
        way_out = "write .parquet or .csv instead (streamed in bounded memory), shorten it, or lower fs"
    else:
        what += " held in memory"
        way_out = (
            "stream it to a file (simulate_to_file, .parquet or .csv; on the command line "
            "simulate --out FILE.parquet), shorten it, or lower fs"
        )
    check_memory(memory_estimate(config, n_samples, fs, output), what, way_out, parameter="duration")
    return n_samples


def prepare(
    config: Config,
    duration: float,
    fs: float,
    initial_state: np.ndarray | None = None,
    inputs: ModelInputs | None = None,
    *,
    output: str | None = None,
) -> Run:
    """Check the run (:func:`check_run`, before anything is read or built), then build its model
    and initial state (see :func:`simulate` for the arguments).

    Raises
    ------
    ConfigError
        As :func:`check_run`; a bad ``initial_state``.
    ResourceError
        As :func:`check_run`.
    """
    n_samples = check_run(config, duration, fs, output)
    wall0 = time.perf_counter()
    inputs = read_model_inputs(config) if inputs is None else inputs
    if config.rotor is not None:
        inputs = with_wind(config, inputs, duration)
    model = build_model(config, inputs)
    rhs_address()  # loads the compiled kernel: part of the load time
    load_time = time.perf_counter() - wall0
    if model.turbine is not None:
        return _prepare_turbine(config, model, inputs, fs, n_samples, initial_state, wall0, load_time)
    try:
        op = operating_point(config, model)
    except ConfigError as err:
        if config.solver.initial_state == "operating_point":
            raise
        logger.debug("no operating point (%s): tolerances scaled without it", err)
        op = None
    if initial_state is not None:
        y = np.array(initial_state, dtype=float)
        if y.shape != (model.n_state,) or not np.all(np.isfinite(y)):
            raise ConfigError(f"initial_state must be {model.n_state} finite numbers (got shape {y.shape})")
    elif op is not None:
        y = _initial_state(config, model, op)
    else:
        y = np.zeros(model.n_state)
    max_step = config.solver.max_step
    if max_step is None:
        f_mesh = model.mesh_frequency_nominal
        max_step = 1.0 / (8.0 * f_mesh) if f_mesh > 0 else np.inf
    atols = absolute_tolerances(config, model, op)
    return Run(config, model, y, atols, float(max_step), fs, n_samples, wall0, load_time)


def _prepare_turbine(config, model, inputs, fs, n_samples, initial_state, wall0, load_time) -> Run:
    """A turbine's run: the initial state at the controller's steady state (the gear stage as at
    any operating point, the shaft twisted by ``Q/k``) and its discrete controller."""
    op, control = start_turbine(config, model, inputs, fs)
    if initial_state is not None:
        y = np.array(initial_state, dtype=float)
        if y.shape != (model.n_state,) or not np.all(np.isfinite(y)):
            raise ConfigError(f"initial_state must be {model.n_state} finite numbers (got shape {y.shape})")
    else:
        y = _initial_state(config, model, op)
        s = model.state
        y[s.shaft_twist] = op.input_torque / model.turbine.shaft_stiffness
        y[s.rotor_speed] = op.input_speed
        gen = config.generator
        if gen.enabled and gen.kind == "pmsg":  # the current controller at its fixed point
            demand = model.parameter("generator_torque_demand")
            ss = steady_state(gen, gen.gear_ratio * op.output_speed, demand)
            y[s.stator_current_d], y[s.stator_current_q] = ss.i_d, ss.i_q
            y[s.current_integral_d] = gen.stator_resistance * ss.i_d
            y[s.current_integral_q] = gen.stator_resistance * ss.i_q
        if model.hss_on:  # the high-speed shaft carries the generator's torque, turning with it
            y[s.hss_twist] = model.parameter("generator_torque_demand") / model.turbine.hss_stiffness
            y[s.generator_speed] = model.turbine.gear_ratio * op.output_speed
    max_step = config.solver.max_step
    if max_step is None:
        f_mesh = model.mesh_frequency_nominal
        max_step = 1.0 / (8.0 * f_mesh) if f_mesh > 0 else np.inf
    atols = absolute_tolerances(config, model, op)
    s = model.state
    twist = abs(op.input_torque) / model.turbine.shaft_stiffness
    atols[s.shaft_twist] = config.solver.atol * max(twist, 1e-9)
    atols[s.rotor_speed] = config.solver.atol * max(abs(op.input_speed), 1e-3)
    if model.hss_on:
        twist_h = abs(model.parameter("generator_torque_demand")) / model.turbine.hss_stiffness
        atols[s.hss_twist] = config.solver.atol * max(twist_h, 1e-9)
        w_gen = abs(model.turbine.gear_ratio * op.output_speed)
        atols[s.generator_speed] = config.solver.atol * max(w_gen, 1e-3)
        atols[s.hss_damping_energy] = atols[s.ledger][0]
    return Run(config, model, y, atols, float(max_step), fs, n_samples, wall0, load_time, control)


def simulate(
    config: Config,
    duration: float,
    fs: float,
    *,
    progress: Callable[[float, float], None] | None = None,
    initial_state: np.ndarray | None = None,
    inputs: ModelInputs | None = None,
) -> SimulationResult:
    """Simulate the configured gear set for ``duration`` seconds, sampled at ``fs``.

    Parameters
    ----------
    config : Config
        Validated configuration (see :mod:`epicycle.config`).
    duration : float
        Model time, s. Samples are at ``k/fs`` for ``k = 0 … round(duration·fs) − 1``.
    fs : float
        Output sample rate, Hz.
    progress : callable, optional
        Called as ``progress(fraction_done, wall_seconds)`` after every integration segment.
    initial_state : ndarray, optional
        Full state vector to start from instead of ``solver.initial_state`` (for example
        ``previous.final_state``, the state one sample period after its last sample, to continue a
        run: its first sample
        is then the one after the previous run's last; time, and what is prescribed in time (a
        torque or set-point series, a time-based mesh phase), restart from 0); layout in
        :mod:`epicycle.dynamics.layout`.
    inputs : ModelInputs, optional
        The data files the configuration names, already read (default: read them now with
        :func:`epicycle.io.read_model_inputs`, before the model is built), or an input series given
        in memory, e.g. ``ModelInputs(set_point_series=(t, w))``: a measured speed profile the
        controller follows instead of ``controller.set_point``.

    Returns
    -------
    SimulationResult
        Named channels, energy ledger, configuration, version and solver statistics.

    Raises
    ------
    SolverError
        When the integration fails or the state diverges (never NaNs in the output).
    ResourceError
        Before anything runs, when the run would hold more memory than the ceiling of
        :mod:`epicycle.config.limits` (a long run streams to a file with
        :func:`epicycle.simulate_to_file` instead).

    Examples
    --------
    >>> from epicycle import load_preset, simulate
    >>> res = simulate(load_preset("paper"), duration=0.05, fs=2000)
    >>> res["sun_speed"].shape
    (100,)
    """
    run = prepare(config, duration, fs, initial_state, inputs)
    model = run.model
    sink = MemorySink(run.n_samples, model.n_state, n_outputs(model.params))
    final, steps, chunks = integrate(run, sink, progress)
    stats = run.stats(steps, chunks)
    logger.debug(
        "simulated %.6g s of %r: %d steps in %d segments, %.3g s",
        duration,
        config.name,
        steps,
        chunks,
        stats["wall_time_s"],
    )
    t = run.time(0, run.n_samples)
    del sink.states  # by_state holds them, one row per state
    return _assemble(config, model, t, sink.by_state.T, sink.outputs, stats, final)


def ring_force_rows(model: Model) -> list[int]:
    """The rows of the kernel outputs that hold each planet's ring-mesh force."""
    return [output_index("ring_mesh_force", model.n_planets, j) for j in range(model.n_planets)]


def stored_energy_row(model: Model) -> int:
    """The row of the kernel outputs that holds the stored energy."""
    return output_index("stored_energy", model.n_planets)


def assemble_channels(
    config: Config, model: Model, y: np.ndarray, k: np.ndarray, ring_means: np.ndarray, stored0: float
) -> dict[str, np.ndarray]:
    """The named channels of samples whose states are the rows of ``y`` and kernel outputs the
    columns of ``k``. Each sample's channels depend on that sample alone and on two numbers of the
    whole run: each planet's mean ring-mesh force ``ring_means`` (the transducer sees no static
    load) and the stored energy at the first sample ``stored0``; so a stretch of a run assembled
    alone gives that stretch of the whole run's channels, bit for bit."""
    n, s = model.n_planets, model.state
    y = np.ascontiguousarray(y.T).T  # the same states, stored state by state: channels contiguous
    ch = coordinates(model, y)
    for name in PER_PLANET:
        for j in range(n):
            ch[f"{name}_{j + 1}"] = k[output_index(name, n, j)]
    ch["transmission_error"] = y[:, s.sun_deflection]
    vib = config.vibration
    ch["vibration"] = ring_sensor_signal(
        ch["carrier_angle"],
        np.array([ch[f"ring_mesh_force_{j + 1}"] for j in range(n)]),
        model.geometry.psi,
        math.radians(vib.sensor_angle_deg),
        math.radians(vib.window_span_deg),
        ch.get("ring_angle"),
        ring_means,
    )
    scal = {name: k[output_index(name, n)] for name in KERNEL_SCALARS}
    ch["motor_voltage"] = scal["motor_voltage"]
    ch["motor_current"] = y[:, s.armature_current]
    ch["motor_torque"] = scal["motor_torque"]
    ch["generator_voltage"] = scal["generator_voltage"]
    ch["generator_current"] = y[:, s.generator_current]
    ch["generator_torque"] = scal["generator_torque"]
    ch["controller_output"] = scal["controller_output"]
    for name, column in zip(LEDGER, y[:, s.ledger].T, strict=True):
        ch[f"energy_{name}"] = column
    ch["energy_stored"] = scal["stored_energy"] - stored0
    if model.turbine is not None:
        ch |= turbine_channels(model, y, ch, scal)
    if config.generator.enabled and config.generator.kind == "pmsg":
        ch.update(
            pmsg_channels(
                model,
                ch,
                y[:, s.stator_current_d],
                y[:, s.stator_current_q],
                scal["stator_voltage_d"],
                scal["stator_voltage_q"],
                scal["generator_torque_demand"],
            )
        )
    return {name: np.ascontiguousarray(v, dtype=float) for name, v in ch.items()}


def _assemble(
    config: Config, model: Model, t: np.ndarray, y: np.ndarray, k: np.ndarray, stats: dict, final: np.ndarray
) -> SimulationResult:
    if not np.all(np.isfinite(k)):
        raise SolverError("the solution diverged: non-finite mesh forces")
    sums = [BlockSum() for _ in range(model.n_planets)]
    for total, row in zip(sums, ring_force_rows(model), strict=True):
        total.add(k[row])
    ring_means = np.array([total.total() / total.count for total in sums])
    ch = assemble_channels(config, model, y, k, ring_means, float(k[stored_energy_row(model), 0]))
    return SimulationResult(
        time=t,
        channels=ch,
        config=config,
        version=__version__,
        solver=stats,
        energy=EnergyLedger.from_channels(ch),
        seed=None,
        final_state=final.copy(),
    )
