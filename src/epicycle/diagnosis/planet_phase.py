"""Which planet, from the mesh phase of its impacts in the machine currents (with a carrier angle).

The phase model (:func:`epicycle.gears.geometry.planet_tooth_count`; ``tests/test_planets.py``
checks it against the simulation): on the mesh clock ``p = Z_r·θ_c/2π`` of the absolute carrier
angle (zero when planet 1 stands at ψ = 0), tooth k of planet n meets the mesh of flank f when its
count ``p + c_nf`` is ``k − 1`` (mod Z_p). A tooth defect thus strikes once per planet-tooth cycle
(Z_p mesh periods); which tooth only adds whole mesh periods, so what tells the planets apart is
the fractional mesh phase ``−c_nf`` (mod 1) of the impacts, which follows each planet's own mesh
phase (the planets are identical otherwise: the currents see them through the same shafts).

The method, everything referenced to the absolute carrier angle (so neither where the record starts
nor how the speed varies within it matters):

1. **Synchronous average.** Each current, high-passed below the planet-tooth cycle rate, is
   averaged over each whole planet-tooth cycle of the clock (``SAMPLES_PER_TOOTH`` bins per mesh
   period, bin 0 where the clock is a multiple of Z_p); each cycle's mean and mesh harmonics,
   splined across the cycles, are removed (a drifting speed or load leaves nothing), and the
   cycles are averaged. The mesh harmonics (orders that are multiples of Z_p) are left out: what
   is left is what the planets' teeth add. Each order is scaled by its noise, the standard error
   of the mean over the cycles, with ``MODEL_ERROR`` of the measured amplitude added as the
   model's error, so that residual energies read in noise units.
2. **Templates.** The model at the record's speed with the equivalent spall on tooth 1 of planet 1,
   once on its sun flank and once on its ring flank, ``TEMPLATE_CYCLES`` cycles from the operating
   point, averaged alike per cycle; the start's decaying transient is extrapolated away (one
   dominant Floquet multiplier per cycle, estimated from the successive cycle averages).
3. **Hypotheses.** For planet n and tooth k, each flank's template is delayed by the phase model's
   ``k − 1 − (c_nf − c_1f)`` mesh periods and the two flanks' amplitudes are fitted by
   non-negative least squares (a pit on the sun flank, the ring flank, or both).
4. **Decision.** A planet is named when its best hypothesis explains at least ``MIN_SIGNATURE``
   noise units and beats the best hypothesis of every other planet by a log-likelihood ratio of
   at least ``MIN_LOG_LIKELIHOOD``, the noise scale taken as the larger of the record's noise and
   what the best fit leaves unexplained (a signature the model does not reproduce weakens the
   evidence instead of deciding it). Otherwise it does not name one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.ndimage import median_filter
from scipy.signal import butter, sosfiltfilt

from epicycle.diagnosis.model import equivalent_defect, model_config
from epicycle.gears.geometry import planet_tooth_count
from epicycle.io import Recording

SAMPLES_PER_TOOTH = 16  # bins of the synchronous average per mesh period
TEMPLATE_CYCLES = 3  # planet-tooth cycles the model runs per template
TEMPLATE_RATE = 64  # model samples per mesh period
SUB_BINS = 8  # points per bin averaged when a template is binned
# the templates' absolute tolerance (× each state's scale): the impacts' mesh phase needs more than
# the severity fit's diagnosis.model.MODEL_ATOL = 1e-4, at which a planet-2 spall's lead over the
# next planet fell from over 8 to 7.7 and a ring-flank pit's signature to 22.5 noise units, below
# 25 (tests/test_planets.py): neither was named
TEMPLATE_ATOL = 1e-5
MIN_CYCLES = 6  # whole planet-tooth cycles the record must cover
MODEL_ERROR = 0.3  # relative error of the model's signature per order, counted as noise
NOISE_ORDERS = 5  # orders over which the noise of the average is smoothed
HIGH_PASS = 0.5  # high-pass corner of the currents, times the lowest planet-tooth cycle rate
MIN_SIGNATURE = 25.0  # noise units the best hypothesis must explain
MIN_LOG_LIKELIHOOD = 8.0  # its lead over every other planet's best, natural log
FLANKS = ("sun", "ring")
BOTH_FLANKS = 0.3  # the smaller flank's amplitude, relative, for the report to say both


def tooth_cycle_averages(
    x: np.ndarray, clock: np.ndarray, planet_teeth: int, per_tooth: int = SAMPLES_PER_TOOTH
) -> np.ndarray:
    """The averages of ``x`` over each whole planet-tooth cycle of an absolute mesh clock.

    Cycle m spans the clock ``[m·Z_p, (m + 1)·Z_p)`` and its bin b the mesh phases
    ``[b, b + 1)/per_tooth`` of the cycle, whatever the clock's value at the first sample (the
    cycles the record covers only in part are left out). Each bin is the mean of its samples, or
    ``x`` interpolated at the bin's centre where it holds none.

    Parameters
    ----------
    x : ndarray
        Signal.
    clock : ndarray
        Mesh clock at each sample, mesh periods (``Z_r·θ_c/2π``), increasing.
    planet_teeth : int
        Mesh periods per cycle, Z_p.
    per_tooth : int
        Bins per mesh period.

    Returns
    -------
    ndarray, shape (cycles, Z_p·per_tooth)

    Raises
    ------
    ValueError
        If the record covers no whole cycle.

    Examples
    --------
    >>> clock = np.arange(0.0, 40.0, 1 / 256) + 0.3              # starts mid-cycle
    >>> avg = tooth_cycle_averages(np.cos(2 * np.pi * clock / 4), clock, 4, per_tooth=8)
    >>> avg.shape, round(float(avg[:, 0].mean()), 3)             # bin 0 is the cycle's start
    ((9, 32), 0.993)
    """
    bins = planet_teeth * per_tooth
    first, last = math.ceil(clock[0] / planet_teeth), math.floor(clock[-1] / planet_teeth)
    if last <= first:
        raise ValueError("the record covers no whole planet-tooth cycle")
    inside = (clock >= first * planet_teeth) & (clock < last * planet_teeth)
    cell = np.floor((clock[inside] - first * planet_teeth) * per_tooth).astype(np.int64)
    np.clip(cell, 0, (last - first) * bins - 1, out=cell)
    counts = np.bincount(cell, minlength=(last - first) * bins)
    sums = np.bincount(cell, weights=x[inside], minlength=counts.size)
    out = np.divide(sums, counts, out=np.zeros(counts.size), where=counts > 0)
    empty = counts == 0
    if empty.any():
        centres = first * planet_teeth + (np.flatnonzero(empty) + 0.5) / per_tooth
        out[empty] = np.interp(centres, clock, x)
    return out.reshape(last - first, bins)


def without_slow_parts(averages: np.ndarray, planet_teeth: int) -> np.ndarray:
    """The single cycles' averages without the mesh-synchronous part and what modulates it slowly:
    each cycle's mean and mesh harmonics (orders ``l·Z_p``, complex amplitudes), interpolated
    between the cycles' centres by cubic splines, are subtracted bin by bin.

    A part that repeats with the cycle keeps its other orders untouched. A speed or load that
    varies would otherwise leave its mean slope in the average (a sawtooth over the cycle, with
    lines at every order) and the slow change of the mesh ripple's amplitude within a cycle
    (lines beside every mesh harmonic).

    Examples
    --------
    >>> x = (np.arange(5 * 32) + 0.5) / 32                      # 5 cycles of 32 bins, Z_p = 2
    >>> drift = 0.3 * x * (1 + np.cos(2 * np.pi * 2 * x))        # a drift and a modulated mesh
    >>> planet = np.cos(2 * np.pi * x) + 0.2 * np.sin(2 * np.pi * 3 * x)   # a planet's tooth
    >>> out = np.fft.rfft(without_slow_parts((drift + planet).reshape(5, 32), 2), axis=1)
    >>> bool(np.allclose(out[:, 1::2], np.fft.rfft(planet.reshape(5, 32), axis=1)[:, 1::2]))
    True
    """
    cycles, bins = averages.shape
    spectra = np.fft.rfft(averages, axis=1)
    mesh = np.arange(0, spectra.shape[1], planet_teeth)
    if cycles < 2:
        spectra[:, mesh] = 0.0
        return np.fft.irfft(spectra, n=bins, axis=1)
    where = np.arange(cycles)[:, None] + (np.arange(bins)[None, :] + 0.5) / bins
    amplitude = CubicSpline(np.arange(cycles) + 0.5, spectra[:, mesh], axis=0)(where)
    weight = np.where((mesh == 0) | (2 * mesh == bins), 1.0, 2.0) / bins
    carrier = np.exp(2j * np.pi * np.outer(np.arange(bins), mesh) / bins)
    return averages - np.real(np.sum(amplitude * (weight * carrier)[None, :, :], axis=2))


def cycle_orders(planet_teeth: int, per_tooth: int = SAMPLES_PER_TOOTH) -> np.ndarray:
    """Orders of the cycle average kept: 1 up to below the average's Nyquist order, without the
    mesh harmonics (multiples of Z_p).

    >>> cycle_orders(3, per_tooth=2)
    array([1, 2])
    """
    j = np.arange(1, planet_teeth * per_tooth // 2)
    return j[j % planet_teeth != 0]


def steady_cycle(folds: list[np.ndarray]) -> np.ndarray:
    """The steady cycle average from successive cycle averages ``F_m = F + λ^m·g`` of a run
    starting off its periodic state: ``F_M + D_M·λ/(1 − λ)`` with ``D_m = F_{m+1} − F_m`` and λ
    the least-squares ratio of the last two differences (the last average when |λ| ≥ 0.9).

    Examples
    --------
    >>> g, steady = np.array([1.0, 2.0j]), np.array([3.0, 1.0])
    >>> bool(np.allclose(steady_cycle([steady + (0.5j) ** m * g for m in range(3)]), steady))
    True
    """
    if len(folds) < 3:
        return folds[-1]
    d0, d1 = folds[-2] - folds[-3], folds[-1] - folds[-2]
    norm = np.vdot(d0, d0)
    lam = np.vdot(d0, d1) / norm if abs(norm) > 0 else 0.0
    if abs(lam) >= 0.9:
        return folds[-1]
    return folds[-1] + d1 * lam / (1 - lam)


@dataclass(frozen=True)
class PlanetFit:
    """The best hypothesis of one planet: energy explained (noise units), tooth (from 1) and the
    sun- and ring-flank amplitudes (relative to the equivalent spall of the templates)."""

    explained: float
    tooth: int
    sun: float
    ring: float


def measured_spectra(recording, gs) -> tuple[np.ndarray, np.ndarray]:
    """Each current channel's synchronous average as spectra at :func:`cycle_orders`
    (channels × orders), and the noise of each.

    The channel is first high-passed (4th-order Butterworth, forward and backward) at
    ``HIGH_PASS`` times the lowest cycle rate of the record: a speed varying by ±20 % moves the
    currents by as much, a thousand times the defect's signature, and what a spline through the
    cycles' means leaves of it would otherwise stay in the average. The noise is the standard
    error of the mean of the single cycles' spectra, smoothed over ``NOISE_ORDERS`` neighbouring
    orders (a running median), so that whatever does not repeat with the cycle (noise, a speed
    that varies, other gears) weighs as noise, order by order."""
    clock = gs.ring_teeth * recording.carrier_angle / (2 * math.pi)
    orders = cycle_orders(gs.planet_teeth)
    zp = gs.planet_teeth
    ends = np.arange(math.ceil(clock[0] / zp), math.floor(clock[-1] / zp) + 1) * zp
    longest = np.max(np.diff(np.interp(ends, clock, np.arange(clock.size)))) / recording.fs
    sos = butter(4, HIGH_PASS / longest, "highpass", fs=recording.fs, output="sos")
    pad = min(int(3 * longest * recording.fs / HIGH_PASS), clock.size - 1)
    means, noises = [], []
    for x in recording.channels.values():
        slow_free = sosfiltfilt(sos, x - np.mean(x), padlen=pad)
        cycles = without_slow_parts(tooth_cycle_averages(slow_free, clock, zp), zp)
        spectra = np.fft.rfft(cycles, axis=1)[:, orders]
        m = spectra.shape[0]
        mean = spectra.mean(axis=0)
        var = np.sum(np.abs(spectra - mean) ** 2, axis=0) / (m * (m - 1))
        smooth = median_filter(var, size=NOISE_ORDERS, mode="nearest")
        means.append(mean)
        noises.append(np.sqrt(np.maximum(smooth, 1e-300 + 1e-12 * smooth.max()) / 2))
    return np.asarray(means), np.asarray(noises)


def flank_templates(at_speed, depth: float, chans: Sequence[str], mesh_hz: float) -> dict[str, np.ndarray]:
    """Spectra (channels × :func:`cycle_orders`) of the steady cycle average of the model at
    ``at_speed`` (mesh frequency about ``mesh_hz``) with a spall of ``depth`` on tooth 1 of
    planet 1, per flank."""
    from epicycle.dynamics.simulation import simulate

    gs = at_speed.gear_set
    zp, per = gs.planet_teeth, SAMPLES_PER_TOOTH
    grid = (np.arange(zp * per * SUB_BINS) + 0.5) / (per * SUB_BINS)
    orders = cycle_orders(zp)
    out = {}
    for flank in FLANKS:
        spall = equivalent_defect("planet", "spall", depth, planet=1, flank=flank)
        duration = 1.05 * (TEMPLATE_CYCLES * zp + 1) / mesh_hz
        run = model_config(at_speed.with_defects(spall), TEMPLATE_ATOL)
        res = simulate(run, duration, TEMPLATE_RATE * mesh_hz)
        clock = gs.ring_teeth * res["carrier_angle"] / (2 * math.pi)
        cycles = min(TEMPLATE_CYCLES, int(clock[-1] // zp))
        rows = []
        for ch in chans:
            folds = []
            for m in range(cycles):
                avg = np.interp(m * zp + grid, clock, res[ch]).reshape(-1, SUB_BINS).mean(axis=1)
                folds.append(np.fft.rfft(avg)[orders])
            rows.append(steady_cycle(folds))
        out[flank] = np.asarray(rows)
    return out


def planet_delays(config) -> np.ndarray:
    """``c_nf − c_1f`` (teeth) per planet (rows) and flank (sun, ring): planet n's tooth k meets
    flank f ``k − 1 − (c_nf − c_1f)`` mesh periods after planet 1's tooth 1."""
    gs = config.gear_set
    in_phase = config.mesh.phasing == "in_phase"
    return np.array(
        [
            [
                float(
                    planet_tooth_count(gs, 0.0, n, f, in_phase) - planet_tooth_count(gs, 0.0, 1, f, in_phase)
                )
                for f in FLANKS
            ]
            for n in range(1, gs.n_planets + 1)
        ]
    )


def fit_planets(
    measured: np.ndarray, templates: dict[str, np.ndarray], delays: np.ndarray, planet_teeth: int
) -> list[PlanetFit]:
    """Each planet's best hypothesis over its teeth: the templates (whitened like ``measured``,
    channels × orders) delayed by ``k − delay`` mesh periods per flank, their amplitudes fitted by
    non-negative least squares (both flanks on tooth k + 1, or one)."""
    orders = cycle_orders(planet_teeth)
    k = np.arange(planet_teeth)
    ts, tr = templates["sun"], templates["ring"]
    x = {f: np.sum(measured * np.conj(templates[f]), axis=0) for f in FLANKS}
    g_ss, g_rr = float(np.sum(np.abs(ts) ** 2)), float(np.sum(np.abs(tr) ** 2))
    cross = np.sum(ts * np.conj(tr), axis=0)
    fits = []
    for d_s, d_r in delays:
        b_s = np.real(np.exp(2j * np.pi * np.outer(k - d_s, orders) / planet_teeth) @ x["sun"])
        b_r = np.real(np.exp(2j * np.pi * np.outer(k - d_r, orders) / planet_teeth) @ x["ring"])
        g_sr = float(np.real(np.sum(cross * np.exp(-2j * np.pi * orders * (d_r - d_s) / planet_teeth))))
        det = g_ss * g_rr - g_sr * g_sr
        if det > 1e-9 * g_ss * g_rr:  # both flanks, where both amplitudes come out positive
            a_s, a_r = (g_rr * b_s - g_sr * b_r) / det, (g_ss * b_r - g_sr * b_s) / det
        else:
            a_s = a_r = np.full(planet_teeth, -1.0)
        both = np.where((a_s >= 0) & (a_r >= 0), a_s * b_s + a_r * b_r, -np.inf)
        sun = np.maximum(b_s, 0) ** 2 / g_ss
        ring = np.maximum(b_r, 0) ** 2 / g_rr
        best = np.maximum(both, np.maximum(sun, ring))
        i = int(np.argmax(best))
        if best[i] == both[i]:
            amp = (float(a_s[i]), float(a_r[i]))
        elif best[i] == sun[i]:
            amp = (max(float(b_s[i]), 0.0) / g_ss, 0.0)
        else:
            amp = (0.0, max(float(b_r[i]), 0.0) / g_rr)
        fits.append(PlanetFit(float(best[i]), i + 1, *amp))
    return fits


def identify_planet_by_phase(
    recording, at_speed, depth: float, chans: Sequence[str]
) -> tuple[int | None, str]:
    """Which planet, from the mesh phase of the impacts (see the module); ``(None, why)`` when the
    evidence does not single one out."""
    gs = at_speed.gear_set
    zp = gs.planet_teeth
    clock = gs.ring_teeth * recording.carrier_angle / (2 * math.pi)
    cycles = math.floor(clock[-1] / zp) - math.ceil(clock[0] / zp)
    if cycles < MIN_CYCLES:
        return None, (
            f"not identified: the record covers {max(cycles, 0)} whole planet-tooth cycles ({zp} mesh "
            f"periods each); the synchronous average needs at least {MIN_CYCLES}"
        )
    channels = {k: v for k, v in recording.channels.items() if k in chans}
    measured, noise = measured_spectra(
        Recording(recording.source, recording.fs, channels, recording.carrier_angle), gs
    )
    mesh_hz = (clock[-1] - clock[0]) * recording.fs / (clock.size - 1)
    templates = flank_templates(at_speed, depth, list(channels), mesh_hz)
    noise = np.sqrt(noise**2 + (MODEL_ERROR * np.abs(measured)) ** 2 / 2)
    templates = {f: t / noise for f, t in templates.items()}
    measured = measured / noise
    fits = fit_planets(measured, templates, planet_delays(at_speed), zp)
    total = float(np.sum(np.abs(measured) ** 2))
    ranked = sorted(range(len(fits)), key=lambda i: fits[i].explained, reverse=True)
    top, runner = fits[ranked[0]], fits[ranked[1]]
    dof = 2 * measured.size - 2
    scale = max(1.0, (total - top.explained) / dof)
    lead = (top.explained - runner.explained) / (2 * scale)
    signature = top.explained / scale
    text = ", ".join(
        f"planet {i + 1}: {(f.explained - top.explained) / (2 * scale):.1f}" for i, f in enumerate(fits)
    )
    big, small = max(top.sun, top.ring), min(top.sun, top.ring)
    where = (
        "both flanks" if small >= BOTH_FLANKS * big else f"its {'sun' if top.sun == big else 'ring'} flank"
    )
    if signature < MIN_SIGNATURE:
        return None, (
            f"not identified: the planets' impact signature in the synchronous average explains "
            f"{signature:.1f} noise units, below {MIN_SIGNATURE:g}; it does not guess"
        )
    if lead < MIN_LOG_LIKELIHOOD:
        return None, (
            f"not identified: the mesh phase of the impacts does not single out one planet "
            f"(log-likelihood per planet against the best: {text}; a lead of {MIN_LOG_LIKELIHOOD:g} "
            "needed); it does not guess"
        )
    return ranked[0] + 1, (
        f"identified from the mesh phase of the impacts: planet {ranked[0] + 1} (a defect on {where} "
        f"fits best; log-likelihood per planet against the best: {text})"
    )
