"""The wind turbine around the stage: its values, its wind, its steady state and its controller.

* :func:`turbine_values` — every turbine number of a configuration, or of its files where unset;
* :func:`with_wind` — the rotor-effective wind of a run (steady, pyconturb turbulence, or a file);
* :func:`turbine_operating_point` — the controller's steady state at a wind speed (the initial
  state): region 2 at the optimal tip-speed ratio ``VS_TSRopt`` with zero pitch (ROSCO's
  ``VS_ControlMode = 2`` tracks it), clipped to ``[VS_MinOMSpd, VS_RefSpd]``; above rated,
  rated speed with the constant-power torque ``VS_RtPwr/(η·ω_g)`` (``VS_ConstPower = 1``) or
  ``VS_RtTq`` and the pitch that balances it;
* :class:`RoscoController` — ROSCO's compiled controller (``libdiscon``) through
  :class:`rosco.toolbox.control_interface.ControllerInterface`, called every
  ``turbine_controller.time_step`` s between integration chunks
  (:func:`epicycle.dynamics.integration.integrate`), as ``rosco.toolbox.sim`` calls it: it reads
  the generator speed (``G·ω_out``), the rotor speed, the wind, the held pitch and torque, and
  returns the generator torque demand and the pitch, applied as commanded at the next chunk (no
  actuator dynamics, as ``rosco.toolbox.sim``; ROSCO limits its rate, ``PC_MaxRat``).
  :class:`FixedController` holds constant demands.

ROSCO's library keeps its state in module variables: one turbine runs at a time per process.
"""

from __future__ import annotations

import contextlib
import io
import math
import tempfile
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq

from epicycle.errors import ConfigError, SolverError
from epicycle.gears.kinematics import speed_ratio
from epicycle.io import ModelInputs
from epicycle.rotor.wind import steady_wind, turbulent_wind


@dataclass(frozen=True)
class TurbineValues:
    """The turbine numbers a model uses (SI, rad)."""

    radius: float
    hub_height: float
    air_density: float
    rotor_inertia: float
    shaft_stiffness: float
    shaft_damping: float
    generator_inertia: float  # on the generator shaft
    gear_ratio: float  # generator / stage output member
    modulation_3p: float
    hss_stiffness: float | None = None  # a compliant high-speed shaft, N·m/rad on the generator shaft
    hss_damping: float = 0.0  # N·m·s/rad
    gearbox_inertia: float = 0.0  # stages 2–3, on the generator shaft


def turbine_values(config, data) -> TurbineValues:
    """The configuration's turbine values, the unset ones (None) read in ``data``
    (:class:`epicycle.io.TurbineData`)."""
    rotor, dt = config.rotor, config.drivetrain

    def pick(section, name, default):
        value = None if section is None else getattr(section, name)
        return float(default if value is None else value)

    return TurbineValues(
        radius=pick(rotor, "radius", data.tip_radius),
        hub_height=pick(rotor, "hub_height", data.hub_height),
        air_density=pick(rotor, "air_density", data.air_density),
        rotor_inertia=pick(dt, "rotor_inertia", data.rotor_inertia),
        shaft_stiffness=pick(dt, "shaft_stiffness", data.shaft_stiffness),
        shaft_damping=pick(dt, "shaft_damping", data.shaft_damping),
        generator_inertia=pick(dt, "generator_inertia", data.generator_inertia),
        gear_ratio=float(config.generator.gear_ratio),
        modulation_3p=float(rotor.modulation_3p),
        hss_stiffness=None if dt is None or dt.hss_stiffness is None else float(dt.hss_stiffness),
        hss_damping=0.0 if dt is None else float(dt.hss_damping),
        gearbox_inertia=0.0 if dt is None else float(dt.gearbox_inertia),
    )


def with_wind(config, inputs: ModelInputs, duration: float) -> ModelInputs:
    """``inputs`` with the run's rotor-effective wind: as given (a file, or in memory), steady at
    ``wind.mean_speed``, or pyconturb turbulence over ``duration`` (+ one step) when
    ``wind.turbulence_intensity > 0``."""
    if config.rotor is None or inputs.wind_series is not None:
        return inputs
    wind = config.wind
    span = max(duration, 0.0) + 2 * wind.time_step
    if wind.turbulence_intensity > 0:
        v = turbine_values(config, inputs.turbine)
        series = turbulent_wind(
            wind.mean_speed,
            wind.turbulence_intensity,
            span,
            wind.time_step,
            v.radius,
            v.hub_height,
            wind.grid_points,
            wind.seed,
        )
    else:
        series = steady_wind(wind.mean_speed, span, max(span, wind.time_step))
    return replace(inputs, wind_series=series)


@dataclass(frozen=True)
class TurbineOperatingPoint:
    """A steady state of the turbine: rotor speed (rad/s), pitch (rad), generator torque (N·m on
    the generator shaft), aerodynamic torque (N·m) at wind speed ``wind`` (m/s)."""

    wind: float
    rotor_speed: float
    pitch: float
    generator_torque: float
    aero_torque: float


def _cq(data, tsr: float, pitch: float) -> float:
    from scipy.interpolate import RegularGridInterpolator

    f = RegularGridInterpolator((data.tsr, data.pitch), data.cq, bounds_error=False, fill_value=None)
    return float(
        f([[min(max(tsr, data.tsr[0]), data.tsr[-1]), min(max(pitch, data.pitch[0]), data.pitch[-1])]])[0]
    )


def turbine_operating_point(config, data, wind: float) -> TurbineOperatingPoint:
    """The steady state the controller settles to at a steady ``wind`` (see the module's text)."""
    v = turbine_values(config, data)
    d = data.discon
    g = v.gear_ratio * _stage_ratio(config)  # generator speed / rotor speed

    def q_aero(w: float, beta: float) -> float:
        return 0.5 * v.air_density * math.pi * v.radius**3 * _cq(data, w * v.radius / wind, beta) * wind**2

    w_rated = float(d["VS_RefSpd"]) / g
    w_min = float(d["VS_MinOMSpd"]) / g
    w = min(max(float(d["VS_TSRopt"]) * wind / v.radius, w_min), w_rated)
    eff = float(d["VS_GenEff"]) / 100.0
    ctrl = config.turbine_controller
    if ctrl is not None and ctrl.initial_rotor_speed is not None:
        w = ctrl.initial_rotor_speed
    rated_torque = (
        float(d["VS_RtPwr"]) / (eff * w_rated * g) if d.get("VS_ConstPower", 0) else float(d["VS_RtTq"])
    )
    if w < w_rated or q_aero(w_rated, 0.0) <= g * rated_torque:
        return TurbineOperatingPoint(wind, w, 0.0, min(q_aero(w, 0.0) / g, rated_torque), q_aero(w, 0.0))
    hi = float(data.pitch[-1])
    if q_aero(w_rated, hi) > g * rated_torque:
        raise ConfigError(f"wind.mean_speed = {wind} m/s: no pitch in the table holds rated speed")
    beta = brentq(lambda b: q_aero(w_rated, b) - g * rated_torque, 0.0, hi, xtol=1e-10)
    return TurbineOperatingPoint(wind, w_rated, float(beta), rated_torque, g * rated_torque)


def _stage_ratio(config) -> float:
    gs = config.gear_set
    return speed_ratio(gs.sun_teeth, gs.ring_teeth)


class FixedController:
    """Constant demands: ``turbine_controller.generator_torque`` and ``pitch_deg``."""

    def __init__(self, time_step: float, torque: float, pitch: float) -> None:
        self.time_step, self.torque, self.pitch = time_step, torque, pitch

    def update(self, t: float, measured: dict) -> tuple[float, float]:
        return self.torque, self.pitch

    def close(self) -> None:
        return None


@contextlib.contextmanager
def quiet_controller():
    """Silence the compiled controller while it runs: it writes to the process's standard output
    (file descriptor 1) through its Fortran runtime. When standard output is not a terminal that
    runtime buffers, and what it still holds is written at the process's exit (ROSCO's banner);
    ``GFORTRAN_UNBUFFERED_PRECONNECTED=y`` in the environment at start-up prevents it (setting it
    later does not, nor does flushing the runtime's unit 6: measured), and so does
    :func:`silence_at_exit`, registered when a controller is loaded."""
    import os
    import sys

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(_devnull(), 1)
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class _StandardOutputOff:
    """File descriptor 1 on the null device while a controller call runs: the lean form of
    :func:`quiet_controller` for the call every controller period (no Python-level redirection:
    no Python code runs inside the compiled call; 4 system calls)."""

    def __enter__(self) -> None:
        import os
        import sys

        sys.stdout.flush()
        self._saved = os.dup(1)
        os.dup2(_devnull(), 1)

    def __exit__(self, *exc) -> None:
        import os

        os.dup2(self._saved, 1)
        os.close(self._saved)


@lru_cache(maxsize=1)
def silence_at_exit() -> None:
    """At the interpreter's exit, after Python's own output is flushed, point file descriptor 1
    at the null device, so that what the controller's Fortran runtime still buffers is not
    appended to the command's output (a ``--json`` document followed by ROSCO's banner is no
    longer JSON). Registered once per process."""
    import atexit
    import os
    import sys

    def quiet() -> None:
        sys.stdout.flush()
        os.dup2(_devnull(), 1)

    atexit.register(quiet)


@lru_cache(maxsize=1)
def _devnull() -> int:
    """A descriptor open on the null device, kept for the process (the controller runs often)."""
    import os

    return os.open(os.devnull, os.O_WRONLY)


def started_interface(start: dict):
    """:class:`rosco.toolbox.control_interface.ControllerInterface` whose initialisation call
    (``iStatus = 0``) sees the run's first state: the interface's own starts ROSCO's filters at
    1 rad/s and 10 m/s (hard-coded), a start-up transient of some 40 s that a run starting at its
    steady state does not have (ROSCO refuses a second initialisation)."""
    from rosco.toolbox.control_interface import ControllerInterface

    class StartedInterface(ControllerInterface):
        def call_discon(self) -> None:
            swap = self.avrSWAP
            if swap[0] == 0:
                swap[3] = swap[32] = swap[33] = start["pitch"]
                swap[19], swap[20] = start["generator_speed"], start["rotor_speed"]
                swap[22], swap[26] = start["torque"], start["wind"]
            super().call_discon()

    return StartedInterface


class RoscoController:
    """ROSCO's compiled controller, reading its parameter file's copy with logging off
    (:func:`epicycle.io.turbine.quiet_discon`); its own files in a temporary folder."""

    def __init__(self, discon_file: str, time_step: float, start: dict, efficiency: float) -> None:
        from epicycle.io.turbine import discon_library, quiet_discon

        self.time_step, self.efficiency = time_step, efficiency
        self._folder = tempfile.TemporaryDirectory(prefix="epicycle-rosco-")
        name = str(self._folder.name) + "/rosco"
        params = quiet_discon(discon_file)
        silence_at_exit()
        with quiet_controller():
            self._ci = started_interface(start)(
                discon_library(),
                param_filename=params,
                DT=time_step,
                sim_name=name,
                pitch=math.degrees(start["pitch"]),
            )
        if self._ci.aviFAIL.value < 0:
            raise SolverError(
                f"ROSCO refused {discon_file}: {self._ci.avcMSG.value.decode(errors='replace')}"
            )
        self._state = {
            "iStatus": 1,
            "t": 0.0,
            "dt": time_step,
            "ws": 0.0,
            "bld_pitch": 0.0,
            "gen_torque": 0.0,
            "gen_speed": 0.0,
            "gen_eff": efficiency,
            "rot_speed": 0.0,
            "Yaw_fromNorth": 0.0,
            "Y_MeasErr": 0.0,
        }
        self._quiet = _StandardOutputOff()

    def update(self, t: float, measured: dict) -> tuple[float, float]:
        state = self._state
        state["t"] = t
        state["ws"] = measured["wind"]
        state["bld_pitch"] = measured["pitch"]
        state["gen_torque"] = measured["torque"]
        state["gen_speed"] = measured["generator_speed"]
        state["rot_speed"] = measured["rotor_speed"]
        with self._quiet:
            torque, pitch, _ = self._ci.call_controller(state)
        if self._ci.aviFAIL.value < 0:
            raise SolverError(
                f"ROSCO failed at t = {t:.6g} s: {self._ci.avcMSG.value.decode(errors='replace')}"
            )
        return float(torque), float(pitch)

    def close(self) -> None:
        with quiet_controller():
            self._ci.kill_discon()
        self._folder.cleanup()


def make_controller(config, data, op: TurbineOperatingPoint, replay: dict | None = None):
    """The discrete controller of a turbine configuration (``turbine_controller.kind``; ``replay``
    the series of a replayed one, :func:`epicycle.io.read_controller_series`)."""
    ctrl = config.turbine_controller
    kind = "rosco" if ctrl is None else ctrl.kind
    step = 0.01 if ctrl is None else ctrl.time_step
    if kind == "fixed":
        return FixedController(step, ctrl.generator_torque, math.radians(ctrl.pitch_deg))
    if kind == "file":
        from epicycle.dynamics.replay import ReplayController

        return ReplayController(step, replay)
    ratio = config.generator.gear_ratio * _stage_ratio(config)
    start = {
        "pitch": op.pitch,
        "rotor_speed": op.rotor_speed,
        "generator_speed": op.rotor_speed * ratio,
        "torque": op.generator_torque,
        "wind": op.wind,
    }
    return RoscoController(data.discon_file, step, start, float(data.discon["VS_GenEff"]) / 100.0)


def wind_at(series: tuple[np.ndarray, np.ndarray], t: float) -> float:
    """The wind of a series at ``t`` (linear, held outside), as the kernel reads it."""
    return float(np.interp(t, series[0], series[1]))


class DiscreteControl:
    """The hook :func:`epicycle.dynamics.integration.integrate` calls between controller periods:
    measures the turbine in the state, calls the controller, writes ``generator_torque_demand``
    and ``pitch_angle`` into the parameter vector (by their names in the layout; ``rows`` are
    their indices, the parameters a controller period holds)."""

    def __init__(self, make, time_step: float, model, wind_series) -> None:
        from epicycle.dynamics.layout import PARAMETERS

        self._make, self.controller = make, None  # made at the first call: nothing loaded before the run
        self.time_step = time_step
        self._wind = tuple(np.ascontiguousarray(a, dtype=float) for a in wind_series)
        g = model.geometry
        s = model.state
        self._sun = (g.r_c * (math.cos(g.alpha_sun) + math.cos(g.alpha_ring)), g.r_bs)
        self._at = (s.sun_velocity, s.carrier_speed, s.rotor_speed)
        self._generator = s.generator_speed  # behind a compliant high-speed shaft (else None)
        self._ratio = model.turbine.gear_ratio
        self._demand = PARAMETERS.index("generator_torque_demand")
        self._pitch = PARAMETERS.index("pitch_angle")
        self.rows = np.array([self._demand, self._pitch], dtype=np.int64)

    def apply(self, t: float, y: np.ndarray, params: np.ndarray) -> None:
        sun, carrier, rotor = self._at
        w_sun = (float(y[sun]) + self._sun[0] * float(y[carrier])) / self._sun[1]
        w_gen = self._ratio * w_sun if self._generator is None else float(y[self._generator])
        measured = {
            "wind": wind_at(self._wind, t),
            "pitch": float(params[self._pitch]),
            "torque": float(params[self._demand]),
            "generator_speed": w_gen,
            "rotor_speed": float(y[rotor]),
        }
        if self.controller is None:
            self.controller = self._make()
        torque, pitch = self.controller.update(t, measured)
        if not (math.isfinite(torque) and math.isfinite(pitch)):
            raise SolverError(
                f"the turbine controller returned torque {torque}, pitch {pitch} at t = {t:.6g} s"
            )
        params[self._demand] = torque
        params[self._pitch] = pitch

    def close(self) -> None:
        if self.controller is not None:
            self.controller.close()
            self.controller = None


def check_controller_step(config, fs: float) -> float:
    """The turbine controller's period (s), checked against the sample rate ``fs``.

    Raises
    ------
    ConfigError
        ``turbine_controller.time_step·fs`` is not a whole number of samples (≥ 1).
    """
    ctrl = config.turbine_controller
    step = 0.01 if ctrl is None else ctrl.time_step
    per = step * fs
    if round(per) < 1 or abs(per - round(per)) > 1e-6 * per:
        raise ConfigError(
            f"turbine_controller.time_step·fs = {per:.6g}: the controller runs every whole number "
            "(≥ 1) of samples; change fs or turbine_controller.time_step",
            parameter="fs",
        )
    return step


def start_turbine(config, model, inputs: ModelInputs, fs: float):
    """The gear stage's operating point at the turbine's steady state at the first wind speed
    (:func:`turbine_operating_point`), with the generator torque demand and the pitch written
    into ``model.params``; and the run's :class:`DiscreteControl`.

    Raises
    ------
    ConfigError
        ``turbine_controller.time_step·fs`` is not a whole number of samples (≥ 1).
    """
    from epicycle.dynamics.layout import PARAMETERS
    from epicycle.dynamics.machines import OperatingPoint

    ctrl = config.turbine_controller
    step = check_controller_step(config, fs)
    wind = model.wind_series
    top = turbine_operating_point(config, inputs.turbine, wind_at(wind, 0.0))
    if ctrl is not None and ctrl.kind == "fixed":
        top = TurbineOperatingPoint(
            top.wind, top.rotor_speed, math.radians(ctrl.pitch_deg), ctrl.generator_torque, top.aero_torque
        )
    if ctrl is not None and ctrl.kind == "file":
        from epicycle.dynamics.replay import replay_start

        top = replay_start(top, inputs.controller_series, ctrl.initial_rotor_speed)
    model.params[PARAMETERS.index("generator_torque_demand")] = top.generator_torque
    model.params[PARAMETERS.index("pitch_angle")] = top.pitch
    ratio = model.geometry.ratio
    t_out = top.generator_torque * model.turbine.gear_ratio
    t_in = t_out * ratio  # the stage at rest in the rotating frame: loss-free, balanced
    op = OperatingPoint(
        input_speed=top.rotor_speed,
        output_speed=top.rotor_speed * ratio,
        carrier_speed=top.rotor_speed,
        sun_speed=top.rotor_speed * ratio,
        input_torque=t_in,
        output_torque=t_out,
        sun_torque=-t_out,
        mesh_force=-t_out / (model.n_planets * model.geometry.r_bs),
        motor_voltage=0.0,
        motor_current=0.0,
        generator_current=0.0,
        generator_emf=0.0,
    )
    def make():
        return make_controller(config, inputs.turbine, top, inputs.controller_series)

    control = DiscreteControl(make, step, model, wind)
    return op, control


def turbine_channels(model, y: np.ndarray, ch: dict, scal: dict) -> dict[str, np.ndarray]:
    """The turbine's channels of samples with states ``y`` (rows), the gear channels ``ch`` and
    the kernel scalars ``scal``."""
    s = model.state
    g = model.turbine.gear_ratio
    twist = y[:, s.shaft_twist]
    generator_speed = g * ch["sun_speed"]
    extra = {}
    if s.hss_twist is not None:  # the generator's own angle and speed, the shaft's twist and torque
        generator_speed = y[:, s.generator_speed]
        hss_twist = y[:, s.hss_twist]
        extra = {
            "generator_angle": g * ch["sun_angle"] - hss_twist,
            "hss_twist": hss_twist,
            "hss_torque": scal["hss_torque"],
            "energy_hss_damping_loss": y[:, s.hss_damping_energy],
            "hss_spring_energy": 0.5 * model.turbine.hss_stiffness * hss_twist**2,
        }
    return extra | {
        "rotor_speed": y[:, s.rotor_speed],
        "rotor_angle": ch["carrier_angle"] + twist,
        "shaft_twist": twist,
        "lss_torque": scal["lss_torque"],
        "aero_torque": scal["aero_torque"],
        "wind_speed": scal["wind_speed"],
        "pitch_angle": scal["pitch_angle"],
        "generator_torque_demand": scal["generator_torque_demand"],
        "generator_speed": generator_speed,
        "generator_power": scal["generator_torque_demand"] * generator_speed,
    }
