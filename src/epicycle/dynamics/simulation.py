"""Time integration of the model and the :class:`SimulationResult` it returns.

The integrator is CyRK's compiled C++ solver suite (RK45 by default, chosen by measurement: see
benchmarks/bench_solver.py and the README) driving the numba-compiled right-hand side through a C
callback: no Python runs inside the time loop. The run is split into
segments of ``solver.chunk`` seconds of model time (fixed by the configuration, so the same inputs
always give the same outputs); between segments the state is checked and progress is reported.
"""

from __future__ import annotations

import ctypes
import logging
import math
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from epicycle.config import Config
from epicycle.dynamics.coordinates import coordinates
from epicycle.dynamics.kernel import evaluate_samples_into, n_outputs, rhs_address
from epicycle.dynamics.layout import KERNEL_SCALARS, LEDGER, PER_PLANET, output_index
from epicycle.dynamics.ledger import EnergyLedger
from epicycle.dynamics.machines import operating_point
from epicycle.dynamics.model import Model, build_model
from epicycle.dynamics.result import SimulationResult
from epicycle.dynamics.sensors import ring_sensor_signal
from epicycle.errors import ConfigError, SolverError
from epicycle.io import ModelInputs, read_model_inputs
from epicycle.version import __version__

logger = logging.getLogger(__name__)

_METHODS = {"RK23": 3, "RK45": 4, "DOP853": 5, "BDF": 6, "LSODA": 7, "Radau": 8}


@dataclass(frozen=True)
class _Scales:
    deflection: float
    velocity: float
    current_a: float
    voltage: float
    current_g: float
    energy: float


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
    return y0


def _tolerance_scales(config: Config, model, op) -> _Scales:
    k_min = min(config.mesh.sun_stiffness, config.mesh.ring_stiffness)
    te = max((d.size for d in config.defects), default=0.0)
    defl = max(abs(op.mesh_force) / k_min, te, 1e-9) if op is not None else max(te, 1e-6)
    omega_n = math.sqrt(config.mesh.sun_stiffness / model.masses[2])
    power = abs(op.input_torque * op.input_speed) if op is not None else 0.0
    return _Scales(
        deflection=defl,
        velocity=defl * omega_n,
        current_a=max(abs(op.motor_current), 1.0) if op else 1.0,
        voltage=max(abs(op.motor_voltage), 1.0) if op else 1.0,
        current_g=max(abs(op.generator_current), 1.0) if op else 1.0,
        energy=max(power, 1.0),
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
    a[s.ledger] = scales.energy
    return atol * a


class _Solver:
    """Thin ctypes binding to CyRK's C solver entry point (no numba compilation of the driver)."""

    def __init__(self) -> None:
        from CyRK.nb import numba_solver as ns

        self._ns = ns

    def solve(
        self,
        address: int,
        t0: float,
        t1: float,
        y0: np.ndarray,
        method: int,
        params: np.ndarray,
        t_eval: np.ndarray,
        rtol: float,
        atols: np.ndarray,
        max_step: float,
        max_steps: int,
        out: np.ndarray,
    ) -> tuple[int, int, bool, str]:
        """Integrate from ``y0`` at ``t0`` to ``t1``; the states at ``t_eval`` are written into
        ``out`` (one row each). Returns the number of states the solver produced, the steps,
        success and the solver's message."""
        ns = self._ns
        rt = np.array([rtol])
        ptr = ns.c_numba_cysolve_ivp(
            address,
            t0,
            t1,
            y0.ctypes.data,
            y0.size,
            method,
            t_eval.size,
            0,
            params.ctypes.data,
            params.size * 8,
            max_steps,
            4000,
            False,
            t_eval.ctypes.data,
            t_eval.size,
            None,
            None,
            0,
            rt.ctypes.data,
            1,
            atols.ctypes.data,
            atols.size,
            max_step,
            0.0,
            False,
        )
        if not ptr:
            raise SolverError("the ODE solver could not be created")
        try:
            ok = bool(ns.c_get_success(ptr))
            steps = int(ns.c_get_steps(ptr))
            size, ndy = int(ns.c_get_size(ptr)), int(ns.c_get_num_dy(ptr))
            message = ""
            if not ok:
                buf = ctypes.create_string_buffer(256)
                ns.c_get_msg_buf(ptr, ctypes.addressof(buf), 256)
                message = buf.value.decode(errors="replace")
            rows = min(size, out.shape[0])  # size is checked against t_eval by the caller
            if rows:  # straight from the solver's buffer into the run's array
                ys = np.ctypeslib.as_array(ns.c_get_y_ptr(ptr), (rows, ndy))
                out[:rows] = ys[:, : out.shape[1]]
        finally:
            ns.c_free(ptr)
        return size, steps, ok, message


def _integrate(
    model: Model, y: np.ndarray, t_all: np.ndarray, atols, max_step, solver, progress, wall0, outputs
):
    """Integrate segment by segment (``solver.chunk`` s of model time each), checking the state
    between segments; returns the states at ``t_all``, the steps and the segments.

    The kernel outputs of samples ``0 … n − 2`` are written into ``outputs`` by a second thread,
    one finished segment at a time, while the solver integrates the next (both release the GIL)."""
    n_samples = t_all.size
    fs = 1.0 / (t_all[1] - t_all[0])
    address = rhs_address()
    per_chunk = max(1, round(solver.chunk * fs))
    y_out = np.empty((n_samples, model.n_state))
    y_out[0] = y
    backend = _Solver()
    steps = 0
    chunks = 0
    i0 = 0
    params = model.params
    with ThreadPoolExecutor(max_workers=1) as pool:
        pending = []
        while i0 < n_samples - 1:
            i1 = min(i0 + per_chunk, n_samples - 1)
            t_eval = np.ascontiguousarray(t_all[i0 : i1 + 1])
            segment = y_out[i0 : i1 + 1]  # its first row is the segment's initial state, rewritten as is
            rows, st, ok, message = backend.solve(
                address,
                t_eval[0],
                t_eval[-1],
                np.ascontiguousarray(y),
                _METHODS[solver.method],
                params,
                t_eval,
                solver.rtol,
                atols,
                max_step,
                solver.max_steps_per_chunk,
                segment,
            )
            steps += st
            chunks += 1
            if not ok or rows != t_eval.size:
                raise SolverError(
                    f"integration failed between t = {t_eval[0]:.6g} s and {t_eval[-1]:.6g} s after "
                    f"{steps} steps: {message or 'incomplete output'} "
                    "(the model may be unstable; check stiffness, damping and tolerances)"
                )
            finite = np.isfinite(segment).all(axis=1)
            if not finite.all():
                bad = int(np.argmax(~finite))
                raise SolverError(f"the solution diverged (non-finite state) at t = {t_eval[bad]:.6g} s")
            pending.append(
                pool.submit(evaluate_samples_into, t_eval[:-1], segment[:-1], params, outputs[:, i0:i1])
            )
            y = segment[-1].copy()
            i0 = i1
            if progress is not None:
                progress(i1 / (n_samples - 1), time.perf_counter() - wall0)
        for job in pending:
            job.result()
    return y_out, steps, chunks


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

    Examples
    --------
    >>> from epicycle import load_preset, simulate
    >>> res = simulate(load_preset("paper"), duration=0.05, fs=2000)
    >>> res["sun_speed"].shape
    (100,)
    """
    if not (math.isfinite(duration) and duration > 0):
        message = f"duration must be a positive number of seconds (got {duration})"
        raise ConfigError(message, parameter="duration")
    if not (math.isfinite(fs) and fs > 0):
        raise ConfigError(f"fs must be a positive sample rate in Hz (got {fs})", parameter="fs")
    n_samples = round(duration * fs)
    if n_samples < 2:
        raise ConfigError(f"duration·fs = {duration * fs:.3g}: at least 2 samples are needed")
    if n_samples > 200_000_000:
        raise ConfigError(f"duration·fs = {n_samples} samples is too many for one run")

    wall0 = time.perf_counter()
    model = build_model(config, read_model_inputs(config) if inputs is None else inputs)
    rhs_address()  # loads the compiled kernel: part of the load time
    load_time = time.perf_counter() - wall0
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
    atols = absolute_tolerances(config, model, op)
    solver = config.solver
    max_step = solver.max_step
    if max_step is None:
        f_mesh = model.mesh_frequency_nominal
        max_step = 1.0 / (8.0 * f_mesh) if f_mesh > 0 else np.inf

    # one step past the last sample: the state at t = duration, where a continuation starts
    t_all = np.arange(n_samples + 1) / fs
    outputs = np.empty((n_outputs(model.params), n_samples))
    y_all, steps, chunks = _integrate(model, y, t_all, atols, max_step, solver, progress, wall0, outputs)
    wall = time.perf_counter() - wall0

    stats = {
        "backend": "CyRK",
        "method": solver.method,
        "rtol": solver.rtol,
        "atol": solver.atol,
        "max_step": float(max_step),
        "steps": steps,
        "segments": chunks,
        "samples": n_samples,
        "wall_time_s": wall,
        "load_time_s": load_time,
    }
    logger.debug(
        "simulated %.6g s of %r: %d steps in %d segments, %.3g s", duration, config.name, steps, chunks, wall
    )
    return _assemble(config, model, t_all[:-1], y_all[:-1], outputs, stats, y_all[-1])


def _assemble(
    config: Config, model: Model, t: np.ndarray, y: np.ndarray, k: np.ndarray, stats: dict, final: np.ndarray
) -> SimulationResult:
    n, s = model.n_planets, model.state
    if not np.all(np.isfinite(k)):
        raise SolverError("the solution diverged: non-finite mesh forces")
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
    ch["energy_stored"] = scal["stored_energy"] - scal["stored_energy"][0]
    ch = {name: np.ascontiguousarray(v, dtype=float) for name, v in ch.items()}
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
