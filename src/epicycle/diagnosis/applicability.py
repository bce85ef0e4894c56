"""Whether a record fits its configuration: checked before the diagnosis, which refuses a record
that does not (``status = "not applicable"``) instead of reporting a defect the model never made.

The checks, each with its tolerance (module constants):

1. **Sample rate.** The record's Nyquist frequency covers the analysis band with margin: ``fs ≥
   2.5 × f_top``, ``f_top = (max(mesh_harmonics, l) + 0.6)·f_m`` at the record's speed (the band
   :func:`~epicycle.diagnosis.analysis.analyse` keeps, or the mesh harmonic ``l`` the speed is read
   from if higher). Before the speed is known (no carrier angle), a rate that would fail even at
   0.75 × the nominal speed (the slowest plausible) is refused at once.
2. **Speed.** The carrier turns forwards, at a speed the machine runs at (:func:`speed_band`).
   A wind turbine's speed is set by its controller and rotor, not by one nominal point: in region
   2 it follows the wind at the optimal tip-speed ratio (at 8 m/s the NREL 5 MW turns 25 % below
   rated), in region 3 the pitch holds it at rated, and below cut-in it does not generate. For a
   configuration with a ``[rotor]`` (its ``turbine_controller.discon_file`` or the deck's
   ``DISCON.IN``) or a PMSG that names its controller (``generator.discon_file``) the plausible
   mean carrier speeds are the controller's generator speeds from its minimum ``VS_MinOMSpd`` to
   its rated ``max(VS_RefSpd, PC_RefSpd)``, read with ROSCO's reader
   (:func:`epicycle.io.turbine.read_discon`) and cast to the carrier through the gear ratio,
   widened by ±10 % (``TURBINE_MARGIN``: the mean speeds of the records simulated with the
   controller lie inside the range — 16 m/s turbulent within 0.06 % of rated, 6 m/s at 0.70
   rad/s, twice the minimum — and the margin absorbs the speed estimate's and a retuned
   controller's spread while staying far from half the minimum). Every other configuration
   (the DC rigs): within ±25 % of its nominal speed, when it has one.
3. **Mesh line.** The mesh harmonic ``l·f_m`` that reaches the shafts (``l·Z_s ≡ 0 mod N``) stands
   in some current's spectrum where the kinematics put it: a peak within ±1 % (at least ±3 bins)
   at least 15 dB over the median spectrum around it. A noise spectrum's largest bin among the
   few hundred of the ±20 % search band reaches about 10 dB; the mesh line of the healthy records
   the tests use stands 46–62 dB high at constant speed. Without a carrier angle the speed was
   read from that peak, so the check says whether there was a line at all; a speed varying within
   the record smears the line, so it also passes when the band of the plausible speeds (±25 %)
   holds 6 dB more power than each band of its width beside it (figures in docs/diagnosis.md).
   The line must not be harmonic 2–4 of a line 10 dB stronger that is no mesh harmonic (a sample
   rate off by 2 makes one). With a carrier angle the angle places the line; the spectrum is then
   taken in the angle domain (the record resampled to uniform carrier angle), where a varying
   speed does not smear it, and 10 dB suffice when the peak is also the strongest line between
   0.25 and 2.5 × the expected one (white noise did in 1 of 300 records).
4. **Current levels.** A channel that varies must be a current the configured model carries (a
   prescribed-torque motor has none), and its mean magnitude lies within ×1/3…×3 of the
   operating point's current at the record's speed
   (:func:`epicycle.dynamics.machines.operating_point` of the model driven at that speed). A
   record of the AC part only (``|mean| < std``: the mean removed, or a sensor that is not a current)
   has no level to compare: it is refused only when its RMS exceeds 3 × that current (no machine's
   ripple exceeds its current); nothing else about its level is checked.

The checks return reasons, one short phrase each, empty when the record fits.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from epicycle.diagnosis.lines import decimate
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.diagnosis.stator import (
    STATOR_SIGNAL,
    electrical_turns_per_carrier_turn,
    generator_turns_per_carrier_turn,
)
from epicycle.errors import DataError
from epicycle.signal import psd

__all__ = [
    "HIDDEN_BY_NOISE",
    "MODEL_CURRENTS",
    "check_channels",
    "current_level_misfits",
    "mesh_line_misfit",
    "misfits",
    "sample_rate_misfit",
    "speed_band",
    "speed_misfit",
]

#: The channels the diagnosis compares with the model (a ``vibration`` channel only names the planet).
MODEL_CURRENTS = ("motor_current", "generator_current", STATOR_SIGNAL)
RATE_MARGIN = 2.5  # fs ≥ 2.5 × the top of the analysis band
SPEED_RANGE = 0.25  # the carrier within ±25 % of the nominal speed
TURBINE_MARGIN = 0.10  # a turbine's carrier within its controller's speeds, widened by ±10 %
LINE_TOLERANCE = 0.01  # the mesh line within ±1 % of where the kinematics put it
LINE_BINS = 3  # ... and at least ±3 bins
LINE_PROMINENCE_DB = 15.0  # a line: its peak ≥ 15 dB over the median spectrum around it
STRONGEST_LINE_DB = 10.0  # ... or, placed by a carrier angle, ≥ 10 dB and the strongest of 0.25–2.5 ×
SMEARED_LINE_DB = 6.0  # ... or, without an angle, the ±25 % band's power ≥ 6 dB over each side's
SEARCH_BAND = 0.20  # the speed estimate's search band about the nominal mesh line
LOCAL_MEDIAN_BINS = 401  # the mesh-line check reads a stator record over its running median (bins)
LEVEL_FACTOR = 3.0  # mean current within ×1/3 … ×3 of the operating point's
#: Ends the reason when no line at all stands out of the spectrum around the expected mesh line.
HIDDEN_BY_NOISE = "the record's noise may hide the gears"


def check_channels(recording) -> None:
    """Raise :class:`DataError` unless every channel of ``recording`` is one of the model's
    currents (:data:`MODEL_CURRENTS`): the diagnosis compares each with the healthy model's."""
    for name in recording.channels:
        if name not in MODEL_CURRENTS:
            raise DataError(
                f"{recording.source}: channel {name!r} is not a current of the model (the diagnosis "
                f"compares the currents with the model's {', '.join(MODEL_CURRENTS)}; a "
                "'vibration' channel names the planet); select or rename the current channels",
                parameter="channels",
            )


def _mesh_harmonic(config) -> int:
    from epicycle.gears.kinematics import rotational_harmonics

    gs = config.gear_set
    return (rotational_harmonics(gs.sun_teeth, gs.n_planets, 6) or [1])[0]


def _nominal_carrier_hz(config) -> float | None:
    from epicycle.dynamics.nominal import report

    return report(config).frequencies_hz.get("carrier")


@dataclass(frozen=True)
class SpeedBand:
    """The mean carrier speeds (Hz) a configuration's machine plausibly runs at, and where that
    range comes from (one phrase, for the refusal's message)."""

    low_hz: float
    high_hz: float
    source: str
    nominal_hz: float | None = None  # the centre of a DC rig's ±25 % band; None for a turbine's


def _controller_file(config) -> str | None:
    """The ROSCO parameter file whose speeds bound the machine's: a turbine's own controller, or
    the one a PMSG names (``generator.discon_file``); None for neither."""
    from epicycle.io.turbine import DISCON_FILE, case_folder

    if config.rotor is not None:
        ctrl = config.turbine_controller
        if ctrl is not None and ctrl.discon_file is not None:
            return ctrl.discon_file
        return str(case_folder(config.rotor.deck) / DISCON_FILE)
    gen = config.generator
    named = gen.discon_file if gen.enabled and gen.kind == "pmsg" else None
    if named is not None and named.startswith("rosco:"):
        return str(case_folder(named) / DISCON_FILE)
    return named


@functools.lru_cache(maxsize=8)
def _controller_speeds(path: str, mtime_ns: int) -> tuple[float, float]:
    """A ROSCO parameter file's minimum and rated generator speeds (rad/s), read once per file
    version (``mtime_ns``): the checks ask for them several times per record."""
    from epicycle.io.turbine import read_discon

    d = read_discon(path)
    return float(d["VS_MinOMSpd"]), max(float(d["VS_RefSpd"]), float(d["PC_RefSpd"]))


def speed_band(config) -> SpeedBand | None:
    """The plausible mean carrier speeds of ``config`` (see the module text, check 2): a turbine's
    controller's minimum to rated speed ±10 %, otherwise ±25 % of the nominal speed; None when
    the configuration has neither (no nominal speed).

    Raises
    ------
    DataError, ResourceError
        The controller's file is missing or unreadable, or `rosco` is not installed.
    """
    path = _controller_file(config)
    if path is None:
        nominal = _nominal_carrier_hz(config)
        if nominal is None:
            return None
        return SpeedBand(
            (1 - SPEED_RANGE) * nominal,
            (1 + SPEED_RANGE) * nominal,
            f"±{100 * SPEED_RANGE:.0f} % of the config's nominal {nominal:.4g} Hz",
            nominal,
        )
    from pathlib import Path

    w_min, w_rated = _controller_speeds(str(path), Path(path).stat().st_mtime_ns)
    ratio = generator_turns_per_carrier_turn(config)
    hz = 1.0 / (2 * math.pi * ratio)
    return SpeedBand(
        (1 - TURBINE_MARGIN) * w_min * hz,
        (1 + TURBINE_MARGIN) * w_rated * hz,
        f"the turbine controller's generator speeds VS_MinOMSpd {w_min:.4g} to rated {w_rated:.4g} "
        f"rad/s ({Path(path).parent.name}/{Path(path).name}) ÷ {ratio:.4g} to the carrier, "
        f"±{100 * TURBINE_MARGIN:.0f} %",
    )


def _band_top(config, carrier_hz: float, settings: DiagnosisSettings) -> float:
    """The highest frequency the diagnosis reads at ``carrier_hz``, Hz."""
    harmonics = max(settings.mesh_harmonics, _mesh_harmonic(config))
    return (harmonics + 0.6) * config.gear_set.ring_teeth * carrier_hz


def sample_rate_misfit(
    fs: float, config, settings: DiagnosisSettings, carrier_hz: float | None = None
) -> str | None:
    """Why ``fs`` does not cover the analysis band at ``carrier_hz`` (before the speed is known,
    ``None``: at the slowest plausible speed, the message quoting the nominal), or None when it does."""
    if carrier_hz is None:
        nominal, band = _nominal_carrier_hz(config), speed_band(config)
        if nominal is None or band is None or fs >= RATE_MARGIN * _band_top(config, band.low_hz, settings):
            return None
        carrier_hz, where = nominal, "at the config's nominal speed"
    elif fs >= RATE_MARGIN * _band_top(config, carrier_hz, settings):
        return None
    else:
        where = "at the record's speed"
    top = _band_top(config, carrier_hz, settings)
    f_m = config.gear_set.ring_teeth * carrier_hz
    return (
        f"sample rate {fs:.4g} Hz too low: the analysis band reaches {top:.4g} Hz ({top / f_m:.3g} × "
        f"the mesh frequency {f_m:.4g} Hz {where}) and needs ≥ {RATE_MARGIN * top:.4g} Hz"
    )


def speed_misfit(config, carrier_hz: float, source: str) -> str | None:
    """Why the carrier frequency is implausible for ``config`` (not forwards, or outside
    :func:`speed_band`), or None."""
    if not (math.isfinite(carrier_hz) and carrier_hz > 0):
        return f"the carrier does not turn forwards ({carrier_hz:.4g} Hz from the {source})"
    band = speed_band(config)
    if band is None or band.low_hz <= carrier_hz <= band.high_hz:
        return None
    nominal = band.nominal_hz
    if nominal is not None:  # the DC rigs' message, as before
        return (
            f"carrier {carrier_hz:.4g} Hz (from the {source}) is {100 * (carrier_hz / nominal - 1):+.0f} % "
            f"off the config's nominal {nominal:.4g} Hz (plausible within ±{100 * SPEED_RANGE:.0f} %)"
        )
    return (
        f"carrier {carrier_hz:.4g} Hz (from the {source}) is outside the plausible "
        f"{band.low_hz:.4g}–{band.high_hz:.4g} Hz: {band.source}"
    )


def _spectra(recording, config, settings: DiagnosisSettings, f_line: float) -> tuple[list, float, bool]:
    """The (frequency, PSD) of each varying current for the mesh-line check, the Hz of one unit of
    their frequency axis, and whether that axis is in carrier orders. Without a carrier angle, in
    Hz, the record low-passed and down-sampled to about 10 × ``f_line``
    (:func:`~epicycle.diagnosis.lines.decimate`); with one, in orders, that record resampled to
    uniform carrier angle as the diagnosis does it (:func:`~epicycle.diagnosis.angle.angle_frame`,
    its band widened to 2.5 × the line where the rate allows), so that a varying speed does not
    smear the line."""
    import dataclasses

    from epicycle.diagnosis.angle import angle_frame
    from epicycle.io import Recording

    low = {k: decimate(x, recording.fs, 2.5 * f_line) for k, x in recording.channels.items() if np.ptp(x) > 0}
    if recording.carrier_angle is not None and low:
        rate = next(iter(low.values()))[1]
        n = next(iter(low.values()))[0].size
        angle = recording.carrier_angle[:: max(round(recording.fs / rate), 1)][:n]  # decimate keeps x[::q]
        frame = angle_frame(config, settings, angle, rate)
        order = f_line / frame.carrier_hz if frame.carrier_hz > 0 else math.inf
        r_max = float(np.max(np.diff(angle))) * rate / (2 * math.pi)  # rev/s, the fastest step
        top = min(2.5 * order, 0.4 * rate / (1.1 * r_max))
        if top >= 1.2 * order:
            from scipy.fft import next_fast_len

            need = frame.samples_per_rev * top / frame.max_order  # the frame's margin, wider band
            spr = frame.mesh_order * next_fast_len(math.ceil(need / frame.mesh_order), real=True)
            frame = dataclasses.replace(frame, max_order=top, samples_per_rev=spr)
            decimated = Recording(recording.source, rate, {k: y for k, (y, _) in low.items()}, angle)
            orders = frame.record(decimated)
            spectra = [as_line_spectrum(k, *psd(x, orders.fs)) for k, x in orders.channels.items()]
            return spectra, frame.carrier_hz, True
    return [as_line_spectrum(k, *psd(y, rate)) for k, (y, rate) in low.items()], 1.0, False


def as_line_spectrum(name: str, f: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The spectrum ``(f, p)`` of channel ``name`` as the mesh-line check reads it: a stator
    record's :data:`~epicycle.diagnosis.stator.STATOR_SIGNAL` over its running median
    (``LOCAL_MEDIAN_BINS``, scipy.ndimage), any other channel as it is.

    The Park frequency is the derivative of the currents' phase: their white noise rises in it as
    ``f²``, and the strongest bin between 0.25 and 2.5 × the mesh line was the noise's at the top
    of that band, not a line (8 m/s turbine records at 20 dB below the ripple were refused so,
    their mesh line 10–15 dB over the noise around it: 3 of 12 healthy records). Read as the phase
    (``p/f²``) the noise is white, but the gears' low-order lines grow by the same ``1/f²`` and a
    20 µm sun spall's 5th harmonic became the strongest line (docs/generator.md). Over its running
    median, every line stands by its prominence over the spectrum around it, whatever the slope.

    Examples
    --------
    >>> f = np.arange(2000.0)
    >>> p = 1e-6 * (1 + f) ** 2                      # a floor rising as f², a line 10× it at bin 500
    >>> p[500] *= 10.0
    >>> _, q = as_line_spectrum(STATOR_SIGNAL, f, p)
    >>> int(np.argmax(q)), round(float(q[500]), 1)   # the line, by its prominence
    (500, 10.0)
    >>> int(np.argmax(as_line_spectrum("generator_current", f, p)[1]))  # any other channel: as it is
    1999
    """
    if name != STATOR_SIGNAL:
        return f, p
    from scipy.ndimage import median_filter

    return f, p / np.maximum(median_filter(p, size=LOCAL_MEDIAN_BINS, mode="nearest"), 1e-300)


def _line_peaks(
    f: np.ndarray, p: np.ndarray, f_line: float, half: float
) -> tuple[float, float, float, float, bool]:
    """(the peak PSD within ±``half`` of ``f_line``, the median PSD around that band, the strongest
    bin's frequency and PSD between 0.25 and 2.5 × ``f_line``, whether that bin lies within the
    band)."""
    df = f[1] - f[0]
    half = max(half, LINE_BINS * df)
    dist = np.abs(f - f_line)
    band = dist <= half
    around = (dist > half + LINE_BINS * df) & (dist <= half + SEARCH_BAND * f_line) & (f > 0)
    wide = (f >= 0.25 * f_line) & (f <= 2.5 * f_line)
    k = np.flatnonzero(wide)[np.argmax(p[wide])] if wide.any() else 0
    if not band.any() or not around.any():
        return 0.0, 1.0, float(f[k]), float(p[k]), False
    return float(np.max(p[band])), float(np.median(p[around])), float(f[k]), float(p[k]), bool(band[k])


def _band_excess_db(f: np.ndarray, p: np.ndarray, f_nominal: float) -> float:
    """Power within ±25 % (the plausible speeds) of ``f_nominal`` over the larger of the powers in
    the bands of the same width just below and just above, dB: a line smeared over the band
    stands out of both, noise does not, nor a line, or its leakage, that lies beside the band."""
    off = f / f_nominal - 1
    width = 2 * SPEED_RANGE
    band = np.abs(off) <= SPEED_RANGE
    below = (off < -SPEED_RANGE) & (off >= -SPEED_RANGE - width)
    above = (off > SPEED_RANGE) & (off <= SPEED_RANGE + width)
    if not (band.any() and below.any() and above.any()):
        return -math.inf
    beside = max(float(np.sum(p[below])), float(np.sum(p[above])), 1e-300)
    return 10 * math.log10(max(float(np.sum(p[band])), 1e-300) / beside)


def mesh_line_misfit(recording, config, carrier_hz: float, settings: DiagnosisSettings) -> str | None:
    """Why no current shows the mesh line where the kinematics put it at ``carrier_hz`` (see the
    module docstring), or None. With a carrier angle the angle places the line (in the angle
    domain); without, ``carrier_hz`` was read from the strongest peak near the nominal line, which
    must then be a line, and not a harmonic of a line 10 dB stronger that is no mesh harmonic."""
    harm = _mesh_harmonic(config)
    order = harm * config.gear_set.ring_teeth
    f_line = order * carrier_hz
    from_angle = recording.carrier_angle is not None
    spectra, unit, in_orders = _spectra(recording, config, settings, f_line)
    if not spectra:
        return None  # every channel constant: analyse() says so
    at = order if in_orders else f_line  # where the line is, in the spectra's unit
    peaks = [_line_peaks(f, p, at, LINE_TOLERANCE * at) for f, p in spectra]
    best = max(range(len(peaks)), key=lambda j: peaks[j][0] / max(peaks[j][1], 1e-300))
    peak, floor, f_top, p_top, strongest = peaks[best]
    f_top *= unit
    name = "mesh line" if harm == 1 else f"mesh line ({harm} × f_mesh)"
    prominence = 10 * math.log10(max(peak, 1e-300) / max(floor, 1e-300))
    nominal = order * (_nominal_carrier_hz(config) or carrier_hz)
    if in_orders:
        found = prominence >= LINE_PROMINENCE_DB or (strongest and prominence >= STRONGEST_LINE_DB)
    else:  # a line, or the power of one smeared over the search band by a varying speed
        excess = max(_band_excess_db(f, p, nominal) for f, p in spectra)
        found = prominence >= LINE_PROMINENCE_DB or excess >= SMEARED_LINE_DB
    if not found:
        where = f"within ±{100 * SEARCH_BAND:.0f} % of {nominal:.4g} Hz"
        where = f"at {f_line:.4g} Hz" if from_angle else where
        f, p = spectra[best]
        wide = (f >= 0.25 * at) & (f <= 2.5 * at)
        stands = 10 * math.log10(max(p_top, 1e-300) / max(float(np.median(p[wide])), 1e-300))
        if stands < LINE_PROMINENCE_DB:  # no line anywhere near: noise, not another machine's line
            return (
                f"{name} expected {where} not found (strongest line {f_top:.4g} Hz, only {stands:.0f} dB "
                f"over the median: no line stands out between {0.25 * f_line:.4g} and {2.5 * f_line:.4g} Hz; "
                f"{HIDDEN_BY_NOISE})"
            )
        return f"{name} expected {where} not found (strongest line {f_top:.4g} Hz)"
    resolution = 2 * unit * (spectra[0][0][1] - spectra[0][0][0])
    f_m = f_line / harm  # a mesh harmonic is where the kinematics put a line, however strong
    mesh = any(abs(f_top - h * f_m) <= max(LINE_TOLERANCE * h * f_m, resolution) for h in range(1, 7))
    for k in (2, 3, 4):
        below = abs(f_top - f_line / k) <= max(LINE_TOLERANCE * f_line, resolution)
        if below and harm % k and p_top > 10 * peak and not mesh:
            return (
                f"the {name} found at {f_line:.4g} Hz is harmonic {k} of a line 10 dB stronger at "
                f"{f_top:.4g} Hz, which the kinematics do not put there (is the sample rate right?)"
            )
    return None


def current_level_misfits(recording, config, carrier_hz: float) -> list[str]:
    """Why the currents' levels do not fit the configuration's operating point at ``carrier_hz``
    (see the module docstring: ×1/3…×3 of the mean; a record without its mean is compared by its
    RMS against 3 × the current, nothing more), one reason per channel."""
    from epicycle.diagnosis.severity import config_at_speed
    from epicycle.dynamics.machines import operating_point
    from epicycle.dynamics.model import build_model

    expected = {}
    gen = config.generator
    if gen.enabled and gen.kind == "pmsg":  # Park's vector turns at the electrical frequency
        expected[STATOR_SIGNAL] = electrical_turns_per_carrier_turn(config) * carrier_hz
    if any(name in recording.channels for name in MODEL_CURRENTS[:2]):  # the machines' currents
        at_speed = config_at_speed(config.with_defects(), carrier_hz)
        op = operating_point(at_speed, build_model(at_speed))
        expected |= {"motor_current": abs(op.motor_current), "generator_current": abs(op.generator_current)}
    if not expected:
        return []
    scale = max(expected.values())
    reasons = []
    for name, x in recording.channels.items():
        if name not in expected or np.ptp(x) == 0:
            continue
        level, mean, rms = expected[name], abs(float(np.mean(x))), float(np.std(x))
        if level <= 1e-9 * scale:
            reasons.append(f"{name} varies (RMS {rms:.3g}) but the configured model carries none")
        elif mean >= rms and not 1 / LEVEL_FACTOR <= mean / level <= LEVEL_FACTOR:
            reasons.append(
                f"{name} mean {mean:.4g} A is {mean / level:.3g} × the {level:.4g} A of the config's "
                f"operating point at carrier {carrier_hz:.4g} Hz (plausible ×1/{LEVEL_FACTOR:g} to "
                f"×{LEVEL_FACTOR:g})"
            )
        elif mean < rms and rms > LEVEL_FACTOR * level:
            reasons.append(
                f"{name} has no mean and its RMS {rms:.4g} exceeds {LEVEL_FACTOR:g} × the {level:.4g} A "
                f"of the config's operating point at carrier {carrier_hz:.4g} Hz"
            )
    return reasons


def misfits(
    recording,
    config,
    settings: DiagnosisSettings,
    carrier_hz: float | None = None,
    source: str = "",
) -> list[str]:
    """Every reason why ``recording`` does not fit ``config``; empty when it fits.

    Parameters
    ----------
    recording : Recording
        The current channels (and carrier angle) to be diagnosed.
    config : Config
    settings : DiagnosisSettings
    carrier_hz : float, optional
        The record's carrier frequency. Without it only the sample rate is checked, at the
        nominal speed (call this before estimating the speed from the mesh line).
    source : str
        Where ``carrier_hz`` came from (for the messages).

    Returns
    -------
    list of str
        The reasons, in the order of the checks (sample rate, speed, mesh line, current
        levels); a failed sample-rate or speed check stops the others, which would not mean much.
    """
    if carrier_hz is None:
        if recording.carrier_angle is not None:
            return []
        reason = sample_rate_misfit(recording.fs, config, settings)
        return [reason] if reason else []
    for reason in (
        speed_misfit(config, carrier_hz, source),
        sample_rate_misfit(recording.fs, config, settings, carrier_hz),
    ):
        if reason:
            return [reason]
    line = mesh_line_misfit(recording, config, carrier_hz, settings)
    return ([line] if line else []) + current_level_misfits(recording, config, carrier_hz)
