"""The healthy model driven by the record's own operating profile (issue 11, item 2).

The lines a healthy machine carries depend on how it runs: a speed swing moves the mesh load
and sweeps the rotational modes. The healthy model behind the null (the lines it carries leave
the families: :func:`epicycle.diagnosis.analysis.drop_carried_lines`) is therefore driven by the
record's own speed when the speed varies, the record's carrier speed followed to the tracking
bandwidth of the angle domain (:class:`~epicycle.diagnosis.angle.AngleFrame`), for the record's
whole length, and the model run is brought to the angle domain with its own carrier angle:

- a speed-controlled drive: the speed becomes the controller's set-point series
  (``ModelInputs(set_point_series=...)``, what ``controller.set_point_file`` holds), corrected
  once by the speed the loop would miss, predicted from its step response in a short run
  (:func:`loop_step_response`; after the correction the paper rig follows a ±8 % swing to within
  0.5 % of its mean speed, against 0.8 % without);
- a torque drive (``motor.kind = "torque"``, what ``motor.torque_file`` drives): the input torque
  that makes the drive train follow the speed, rebuilt by inverting its rigid-body equation,
  ``T(t) = J·ω̇_in + T_ss(ω_in)`` (:func:`torque_series`): ``J`` the inertia of the whole train
  seen on the input shaft (the rigid-body mode of the model's mass and stiffness matrices,
  :func:`epicycle.dynamics.model.linear_matrices`, machines included) and ``T_ss`` the steady
  torque that holds a speed (:func:`epicycle.dynamics.machines.operating_point`, affine in the
  speed). The model runs a lead-in first (:data:`LEAD_S`), from the steady state of a speed that
  joins the record's first speed and acceleration smoothly, so that it enters the record on its
  profile (the train's rigid-body time constant, about 14 s on ``nrel-5mw``, would otherwise carry
  a start error through the record).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from epicycle.io import ModelInputs, Recording

PROFILE_MIN_VARIATION = 0.005  # below ±0.5 % the record's speed is constant for the model
PROFILE_RATE_HZ = 20.0  # points per second of the set-point and torque series
# the speed loop's lag (profile_drive) from a step run: the step, the response kept before the step
# and after it (the paper rig's loop within 1e-4 of its end 4.6 s after it). The zero-phase
# smoothing to the tracking bandwidth answers early, on the paper rig (0.42 Hz) 5 % of the step
# 1 s before it; keeping 3.1 s, all of it, predicted the full run's speed worse (within 9 % of the
# loop's lag on a ±8 % swing, against 6 % with 1 s: test_set_point.py), the runs' own smoothing
# edges weighing more than the truncation
STEP_SIZE = 0.01
STEP_LEAD_S = 1.0
STEP_SETTLE_S = 6.0
STEP_TAIL_S = 2.0  # settled: the response's last seconds flat to 1 %
LEAD_S = 2.0  # lead-in of a torque-driven model run before the record's first sample, s


def set_point_series(
    config, angle: np.ndarray, fs: float, tracking_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """The input-member speed (rad/s) the record ran at, as a set-point series (times s, values
    rad/s): the carrier speed from ``angle`` (sampled at ``fs``) smoothed to ``tracking_hz``,
    times the kinematic ratio when the sun is driven, at ``PROFILE_RATE_HZ`` points a second.

    Examples
    --------
    >>> from epicycle.config import load_preset
    >>> cfg = load_preset("paper")
    >>> t = np.arange(20000) / 1000.0
    >>> ts, w = set_point_series(cfg, 2 * np.pi * 0.5 * t, 1000.0, 2.0)
    >>> from epicycle.gears.geometry import derive_geometry
    >>> bool(np.allclose(w, 2 * np.pi * 0.5 * derive_geometry(cfg.gear_set).ratio))
    True
    """
    from epicycle.gears.geometry import derive_geometry
    from epicycle.signal.orders import smooth_angle, speed_profile

    rev_s = speed_profile(smooth_angle(angle, fs, tracking_hz), fs)
    t = np.arange(angle.size) / fs
    step = max(1, round(fs / PROFILE_RATE_HZ))
    ts = np.r_[t[::step], t[-1] + 1.0]
    ws = np.r_[rev_s[::step], rev_s[-1]] * 2 * math.pi
    if config.model.drive != "carrier":
        ws = ws * derive_geometry(config.gear_set, literal=config.model.paper_literal).ratio
    return ts, ws


def drive_train(config) -> tuple[float, float, float]:
    """The rigid-body drive train of a torque-driven ``config`` seen on its input shaft:
    ``(J, a, s)`` with ``J`` its inertia (kg·m², machines included) and the steady torque that
    holds an input speed ω, ``T_ss(ω) = a + s·ω`` (N·m; friction, generator and load).

    Examples
    --------
    >>> from epicycle.config import load_preset
    >>> J, a, s = drive_train(load_preset("nrel-5mw"))
    >>> round(J / 1e7, 2), round(a), round(s / 1e6, 3)  # rotor 3.88e7 + generator 318 230 × 3.947²
    (4.37, 0, 3.116)
    """
    from epicycle.dynamics.machines import operating_point
    from epicycle.dynamics.model import build_model, linear_matrices

    mass, stiffness, _ = linear_matrices(config)
    geo = build_model(config).geometry
    _, vectors = np.linalg.eigh(stiffness)
    rigid = vectors[:, 0] * geo.r_c / vectors[0, 0]  # u = r·θ with θ_c = 1 (q[0] = u_c)
    inertia = float(rigid @ mass @ rigid)  # about the carrier
    if config.model.drive != "carrier":
        inertia /= geo.ratio**2
    level = abs(config.motor.torque) or 1.0
    points = []
    for factor in (1.0, 1.1):
        c = config.with_overrides({"motor.torque": level * factor, "motor.torque_file": None})
        op = operating_point(c, build_model(c))
        points.append((op.input_speed, op.input_torque + c.motor.friction * op.input_speed))
    (w1, t1), (w2, t2) = points
    slope = (t2 - t1) / (w2 - w1) if abs(w2 - w1) > 1e-12 * max(abs(w1), 1e-300) else 0.0
    return inertia, t1 - slope * w1, slope


def torque_series(
    config, angle: np.ndarray, fs: float, tracking_hz: float, lead_s: float = LEAD_S
) -> tuple[np.ndarray, np.ndarray]:
    """The input torque (N·m) that drives ``config``'s torque-driven train along the record's
    speed: times (s) and torques at ``PROFILE_RATE_HZ`` points a second, ``T = J·ω̇ + T_ss(ω)``
    (:func:`drive_train`) with ω the input speed of :func:`set_point_series`. The series starts
    ``lead_s`` before the record (the record's first sample at ``t = lead_s``): over the lead-in the
    speed rises from a steady speed to join the record's first speed and acceleration,
    ``ω(τ) = ω₀ + ω̇₀·(τ + τ²/L + τ³/3L²)`` for τ in [−L, 0], so that the run starts at rest
    relative to its steady state and the torque has no step.

    Examples
    --------
    A record at a steady speed needs the steady torque; the train's inertia adds ``J·ω̇``:

    >>> from epicycle.config import load_preset
    >>> cfg = load_preset("nrel-5mw")
    >>> J, a, s = drive_train(cfg)
    >>> w0 = cfg.model.nominal_input_speed
    >>> t = np.arange(20000) / 500.0                    # 40 s at 500 Hz
    >>> angle = w0 * (t + 0.01 * t**2)                  # ω = w0·(1 + 0.02·t)
    >>> ts, torque = torque_series(cfg, angle, 500.0, 0.2)
    >>> at = (ts > 12.0) & (ts < 30.0)
    >>> expected = J * 0.02 * w0 + a + s * w0 * (1 + 0.02 * (ts[at] - 2.0))
    >>> bool(np.allclose(torque[at], expected, rtol=1e-3))
    True
    """
    times, w = set_point_series(config, angle, fs, tracking_hz)
    inertia, a, s = drive_train(config)
    rate = np.gradient(w, times)
    lead = np.linspace(-lead_s, 0.0, max(2, round(lead_s * PROFILE_RATE_HZ)) + 1)[:-1]
    h = lead + lead**2 / lead_s + lead**3 / (3 * lead_s**2)
    w_lead = w[0] + rate[0] * h
    rate_lead = rate[0] * (1 + lead / lead_s) ** 2
    ts = np.r_[lead, times] + lead_s
    return ts, inertia * np.r_[rate_lead, rate] + a + s * np.r_[w_lead, w]


@dataclass(frozen=True)
class ProfileDrive:
    """How to drive a model along a record's operating profile: the configuration overrides and
    inputs (a set-point or a torque series), the lead-in before the record's first sample, the
    record's length, the sample rate and the channels of the runs."""

    overrides: dict[str, Any]
    inputs: ModelInputs
    lead_s: float
    duration: float
    fs: float
    channels: tuple[str, ...]

    def run(self, config) -> Recording:
        """``config`` (its defects kept: the healthy model or an equivalent defect) run along the
        profile as the diagnosis runs its model (:func:`epicycle.diagnosis.model.model_config`),
        the lead-in cut off: a noise-free record with the model's carrier angle."""
        from epicycle.diagnosis.model import model_config
        from epicycle.diagnosis.stator import model_channels
        from epicycle.dynamics.simulation import simulate

        run = model_config(config.with_overrides(self.overrides))
        res = simulate(run, self.lead_s + self.duration, self.fs, inputs=self.inputs)
        start = round(self.lead_s * res.fs)
        n = min(res["carrier_angle"].size - start, round(self.duration * res.fs) + 1)
        cut = slice(start, start + n)
        chans = {k: v[cut] for k, v in model_channels(res, self.channels).items()}
        return Recording("model", res.fs, chans, res["carrier_angle"][cut])


def step_window() -> tuple[float, float]:
    """The span of :func:`loop_step_response` before and after the step, s."""
    return STEP_LEAD_S, STEP_SETTLE_S


def loop_step_response(config, fs: float, tracking_hz: float) -> np.ndarray:
    """The speed loop's response to a small step of its set point, per unit of the step, at
    ``PROFILE_RATE_HZ`` points a second over :func:`step_window` before and after the step: a
    short run of ``config`` (speed-controlled, from its operating point at
    ``controller.set_point``, output at ``fs``) whose speed is measured as a record's is
    (:func:`set_point_series`, smoothed to ``tracking_hz``: the smoothing's own spread included).

    Convolved with a set-point series (:func:`followed_speed`), it predicts the speed a full run
    would follow, while the loop stays linear over the swing (its voltage within its limits)."""
    from epicycle.diagnosis.model import model_config
    from epicycle.dynamics.simulation import simulate

    w0 = config.controller.set_point
    before, after = step_window()
    t_step = before + 1.0  # a second more on each side: the smoothing's edges
    end = t_step + after + 1.0
    t = np.array([0.0, t_step, t_step + 1e-3, end + 1.0])
    w = w0 * np.array([1.0, 1.0, 1.0 + STEP_SIZE, 1.0 + STEP_SIZE])
    res = simulate(model_config(config), end, fs, inputs=ModelInputs(set_point_series=(t, w)))
    ts, ws = set_point_series(config, res["carrier_angle"], res.fs, tracking_hz)
    k = np.arange(-round(before * PROFILE_RATE_HZ), round(after * PROFILE_RATE_HZ) + 1)
    return (np.interp(t_step + k / PROFILE_RATE_HZ, ts, ws) - w0) / (w0 * STEP_SIZE)


def followed_speed(w: np.ndarray, step: np.ndarray, lead: int) -> np.ndarray:
    """The speed a linear loop with the step response ``step`` (:func:`loop_step_response`,
    ``PROFILE_RATE_HZ`` points a second, its first ``lead`` points before the step) follows when
    its set point runs through ``w`` (the same rate) from a steady start at ``w[0]``: the set
    point's increments convolved with the step response (scipy.signal).

    Examples
    --------
    A loop that lags by one sample, and one that follows exactly:

    >>> late = np.r_[np.zeros(3), np.ones(10)]
    >>> followed_speed(np.array([1.0, 2.0, 4.0, 4.0]), late, lead=2).tolist()
    [1.0, 1.0, 2.0, 4.0]
    >>> exact = np.r_[np.zeros(2), np.ones(11)]
    >>> followed_speed(np.array([1.0, 2.0, 4.0, 4.0]), exact, lead=2).tolist()
    [1.0, 2.0, 4.0, 4.0]
    """
    from scipy.signal import convolve

    increments = np.diff(w, prepend=w[0])
    settled = np.r_[step, np.full(w.size, step[-1])]  # past its end the loop has settled
    # sample i + lead of the convolution: each increment m answered at lag i − m
    return w[0] + convolve(increments, settled)[lead : lead + w.size]


def profile_drive(
    config, recording: Recording, angle: np.ndarray, tracking_hz: float, fs: float, channels
) -> tuple[ProfileDrive | None, str]:
    """The drive that runs ``config``'s model along ``recording``'s speed profile (carrier angle
    ``angle``) for its whole length at ``fs`` (channels ``channels``), and a description; None
    (with the reason) for a drive that follows neither a set point nor a torque (a turbine's
    aerodynamic rotor), and for a PMSG (not used automatically yet: :func:`torque_drive`).

    A torque drive gets :func:`torque_series`; a speed-controlled drive the record's speed as its
    set point, corrected once by the speed the loop would miss (its lag: :func:`loop_step_response`
    and :func:`followed_speed`)."""
    chans = tuple(channels)
    start = {"solver.initial_state": "operating_point"}
    torque_drive_kind = config.motor.kind == "torque" and not config.controller.enabled
    if torque_drive_kind and config.rotor is None and config.generator.kind != "pmsg":
        drive = torque_drive(config, recording, angle, tracking_hz, fs, chans)
        return drive, "the healthy model driven by the input torque that follows the record's speed profile"
    if not (config.controller.enabled and config.motor.kind == "dc_motor"):
        return None, "the healthy model at the record's mean speed (this drive's profile is not rebuilt)"
    t, w = set_point_series(config, angle, recording.fs, tracking_hz)
    sets = {**start, "controller.set_point": float(w[0]), "controller.set_point_file": None}
    # the speed loop lags its set point (paper rig: a fifth of a 0.1 Hz swing): the set point
    # corrected once by the speed the loop misses following the measured speed, predicted from
    # its step response (test_set_point.py: within a tenth of the lag of what a full run along
    # the profile follows, in a fifth of the time); a loop slower than the step run, or a record
    # shorter than it, gets that full run
    before, after = step_window()
    step = None
    if recording.duration > before + after + 2.0:  # else the full run is the shorter
        step = loop_step_response(config.with_defects().with_overrides(sets), fs, tracking_hz)
        tail = step[-round(STEP_TAIL_S * PROFILE_RATE_HZ) :]
        if np.ptp(tail) >= 0.01 * max(abs(tail[-1]), 1e-12):
            step = None  # a loop slower than the step run
    if step is not None:
        followed = followed_speed(w, step, round(before * PROFILE_RATE_HZ))
    else:
        first = ProfileDrive(sets, ModelInputs(set_point_series=(t, w)), 0.0, recording.duration, fs, chans)
        t1, w1 = set_point_series(config, first.run(config.with_defects()).carrier_angle, fs, tracking_hz)
        followed = np.interp(t, t1, w1)
    drive = ProfileDrive(
        sets, ModelInputs(set_point_series=(t, 2 * w - followed)), 0.0, recording.duration, fs, chans
    )
    return drive, "the healthy model driven by the record's speed profile"


def profile_recording(
    config, recording: Recording, angle: np.ndarray, tracking_hz: float, fs: float, channels
) -> tuple[Recording | None, str]:
    """The healthy model (``config``, no defects) run along ``recording``'s speed profile
    (:func:`profile_drive`), and a description; None (with the reason) for a drive whose profile
    is not rebuilt."""
    drive, text = profile_drive(config, recording, angle, tracking_hz, fs, channels)
    return (None if drive is None else drive.run(config.with_defects())), text


def torque_drive(
    config, recording: Recording, angle: np.ndarray, tracking_hz: float, fs: float, channels
) -> ProfileDrive:
    """The :class:`ProfileDrive` of a torque-driven ``config`` (``motor.kind = "torque"``) along
    ``recording``'s speed (carrier angle ``angle``): the input torque of :func:`torque_series`; a
    PMSG's run (its braking torque does not depend on the speed, so the operating point cannot
    place it) starts at the lead-in's first speed (``model.nominal_input_speed``).
    :func:`profile_drive` uses it for a DC generator; a PMSG's record may call it directly (on
    ``nrel-5mw-pmsg`` with a ±15 % torque swing the model's speed follows the record's within
    0.01 %)."""
    t, torque = torque_series(config, angle, recording.fs, tracking_hz)
    times, w = set_point_series(config, angle, recording.fs, tracking_hz)
    first = float(w[0] - np.gradient(w, times)[0] * LEAD_S / 3)  # the lead-in's ω(−L)
    sets: dict[str, Any] = {
        "solver.initial_state": "operating_point",
        "motor.torque": float(torque[0]),
        "motor.torque_file": None,
    }
    if config.generator.enabled and config.generator.kind == "pmsg":  # it starts where it is told
        sets["model.nominal_input_speed"] = first
    return ProfileDrive(
        sets, ModelInputs(torque_series=(t, torque)), LEAD_S, recording.duration, fs, tuple(channels)
    )
