"""Steps 1–4 of the diagnosis on one record: speed, families, statistics, thresholds, indicators."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from epicycle.diagnosis.lines import (
    DEFECT_FREQUENCY,
    LOCATIONS,
    decimate,
    excess_power,
    exclusive_lines,
    guard_mask,
    line_families,
    line_statistics,
    lobe_noise,
    lobe_powers,
)
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.diagnosis.speed import estimate_carrier_hz
from epicycle.diagnosis.stator_statistic import (
    is_stator_analysis,
    planet_comb,
    stator_weights,
    weighted_null_thresholds,
    weighted_statistics,
)
from epicycle.diagnosis.thresholds import null_thresholds, residual_density
from epicycle.errors import DataError
from epicycle.results import ReadOnly, to_plain
from epicycle.signal import psd

CARRIED_RATIO = 4.0  # a line a measured healthy baseline carries: lobe power over its lobe noise


@dataclass(frozen=True)
class LineAnalysis(ReadOnly):
    """What :func:`analyse` finds in a record (steps 1–4 of :mod:`epicycle.diagnosis`).

    An intermediate object, read-only all the way down (:class:`epicycle.results.ReadOnly`):
    :func:`epicycle.diagnosis.diagnose` turns it into a
    :class:`~epicycle.diagnosis.result.DiagnosisResult`, the severity fit compares the model's with
    the record's. Units are those of the record: Hz and s for a record in time, carrier orders and
    revolutions for one in the carrier-angle domain (:mod:`epicycle.diagnosis.angle`); powers are
    in the channels' units squared (A² for currents). Dictionaries keyed by location hold
    ``"sun"``, ``"planet"`` and ``"ring"``.

    Attributes
    ----------
    statistics : dict of str to float
        The detection statistic ``T_L`` per location: the family's noise-normalised lobe powers,
        summed over the lines and the channels (dimensionless; a sum of unit-mean terms under
        "no defect"); for a stator record the planet's weighted by each line's expected SNR
        (:mod:`epicycle.diagnosis.stator_statistic`).
    thresholds : dict of str to float
        Detection threshold of ``T_L`` per location (Monte Carlo, or as given to :func:`analyse`).
    own_statistics : dict of str to float
        ``T_L`` over the location's *own* lines (those no other location's impact comb reaches).
    own_thresholds : dict of str to float or None
        Their thresholds; None when the thresholds were given (no Monte Carlo ran).
    excess : dict of str to float
        Excess power of each family over its lobes' expected noise, summed over the channels
        (units²): what the severity fit matches.
    indicators : dict of str to dict
        The classic indicators per channel (:func:`current_indicators`); empty when not asked for.
    spectra : dict of str to (ndarray, ndarray)
        Per channel, the frequencies (Hz or orders) and the one-sided PSD (units²/Hz or per order)
        of the band-limited channel.
    families : dict of str to ndarray
        The lines of each location's family (Hz or orders), after those a baseline carries left.
    carrier_hz : float
        Carrier frequency (Hz; 1.0 in the carrier-angle domain).
    speed_source : str
        Where ``carrier_hz`` came from (``"given"`` when passed to :func:`analyse`).
    frequencies : dict of str to float
        The kinematic frequencies at ``carrier_hz``
        (:func:`epicycle.gears.kinematics.fault_frequencies`: ``"mesh"``, the defect frequencies).
    rate : float
        Sample rate of the band-limited channels (Hz, or samples per revolution).
    n : int
        Samples per band-limited channel.
    """

    statistics: dict[str, float]
    thresholds: dict[str, float]
    own_statistics: dict[str, float]
    own_thresholds: dict[str, float] | None
    excess: dict[str, float]
    indicators: dict[str, dict[str, float]]
    spectra: dict[str, tuple[np.ndarray, np.ndarray]]
    families: dict[str, np.ndarray]
    carrier_hz: float
    speed_source: str
    frequencies: dict[str, float]
    rate: float
    n: int

    @property
    def resolution(self) -> float:
        """Spectral resolution, Hz (or orders): ``rate / n``."""
        return self.rate / self.n

    def guard(self) -> np.ndarray:
        """The guard mask of the spectra's bins (:func:`epicycle.diagnosis.lines.guard_mask`: mesh
        harmonics and every family line), as the statistics used it."""
        f0 = next(iter(self.spectra.values()))[0]
        return guard_mask(f0, self.families, self.frequencies, self.resolution)

    def as_dict(self) -> dict[str, Any]:
        """The analysis as JSON-ready plain data (:func:`epicycle.results.to_plain`: lists for the
        arrays, None for NaN)."""
        return to_plain({f.name: getattr(self, f.name) for f in fields(self)})


def drop_carried_lines(
    baseline,
    spectra: dict[str, tuple[np.ndarray, np.ndarray]],
    families: dict[str, np.ndarray],
    ff: dict[str, Any],
    resolution: float,
    guard: np.ndarray,
    f_max: float,
    rate: float,
) -> None:
    """Remove from ``families`` (in place) the lines a healthy ``baseline`` record carries.

    A line is carried when, in some current channel, its lobe power in the baseline exceeds
    ``CARRIED_RATIO`` (4) × the baseline's lobe noise and the excess over that noise exceeds half
    the record's lobe noise (the record's spectra ``spectra``, with ``guard``): significant in the
    baseline and not small against the record's noise. The baseline is band-limited as the record
    (``f_max``). A noise line exceeds 4× its lobe noise once in about 560 (the statistic's gamma
    law, standard deviation 0.66); at 10×, as before, a machine tone at 6.5× its lobe noise stayed
    in the families of a record with one measured baseline and 70 % of healthy records alarmed.
    """
    for k, xb in baseline.channels.items():
        if k not in spectra:
            continue
        fb, pb = psd(decimate(xb, baseline.fs, f_max)[0], rate)
        f, p = spectra[k]
        for loc in LOCATIONS:
            if families[loc].size:
                lines = families[loc]
                noise = lobe_noise(f, p, lines, guard)
                noise_b = lobe_noise(fb, pb, lines, guard_mask(fb, families, ff, resolution))
                lobe_b = lobe_powers(fb, pb, lines)
                carried = (lobe_b > CARRIED_RATIO * noise_b) & (lobe_b - noise_b > 0.5 * noise)
                families[loc] = lines[~carried]


def current_indicators(
    raw: np.ndarray,
    band_limited: np.ndarray,
    rate: float,
    f_m: float,
    excess: dict[str, float],
    carrier_angle: np.ndarray | None,
    ring_teeth: int,
) -> dict[str, float]:
    """The classic indicators of one current channel: ripple, kurtosis, crest factor (of the raw
    samples), THD (MATLAB convention, and about the mesh frequency, of the band-limited ones), the
    families' excess powers ``excess`` and, with a carrier angle, the TSA gear indicators."""
    from epicycle.signal import gear_indicators, ripple, thd, thd_given, tsa

    rp = ripple(raw)
    ind = {
        "ripple std/mean": rp.ripple_ratio,
        "peak-to-peak": rp.peak_to_peak,
        "kurtosis": rp.kurtosis,
        "crest factor": rp.crest_factor,
        "THD % (MATLAB thd)": thd(band_limited, rate).percent,
        "THD % about f_mesh (harmonics 2-6)": thd_given(band_limited, rate, f_m, window="hann").percent
        if 6 * f_m < rate / 2
        else math.nan,
    }
    for loc in LOCATIONS:
        ind[f"{loc} family excess power"] = excess[loc]
    if carrier_angle is not None:
        ta = tsa(raw, carrier_angle, samples_per_rev=max(256, 8 * ring_teeth))
        ind.update({f"TSA {name}": val for name, val in gear_indicators(ta, ring_teeth).items()})
    return ind


def check_length(
    recording, config, carrier_hz: float, what: str = "record", parameter: str | None = None
) -> None:
    """Raise :class:`DataError` when ``recording`` holds fewer than 5 periods of the lowest defect
    frequency at ``carrier_hz`` (its own units: s and Hz, or revolutions and orders).

    Five periods put the lines of a family 5 bins apart, so that the ±2-bin lobe of a sideband
    ``f_m ± f_d`` leaves out the main lobe of the mesh harmonic next to it. A healthy baseline's
    spectrum is read at the same lines (:func:`drop_carried_lines`), so it needs as much
    (``what = "baseline"``, ``parameter = "baseline"``): shorter, the mesh harmonics' lobes make
    lines look carried and the baseline hides them from the record.
    """
    from epicycle.gears.kinematics import fault_frequencies

    gs = config.gear_set
    ff = fault_frequencies(gs.sun_teeth, gs.planet_teeth, gs.ring_teeth, gs.n_planets, carrier_hz)
    lowest = min(ff[DEFECT_FREQUENCY[loc]] for loc in LOCATIONS)
    if recording.duration < 5 / lowest:
        # in the angle domain (carrier_hz = 1: one revolution per unit) the units are revolutions
        # and carrier orders; at a real 1 Hz carrier, seconds and revolutions are the same numbers
        span, rate = ("carrier revolutions", "carrier orders") if carrier_hz == 1.0 else ("s", "Hz")
        raise DataError(
            f"{recording.source}: {what} of {recording.duration:.3g} {span} holds fewer than 5 "
            f"periods of the lowest defect frequency ({lowest:.4g} {rate}): need ≥ {5 / lowest:.3g} {span}",
            parameter=parameter,
        )


def analyse(
    recording,
    config,
    settings: DiagnosisSettings | None = None,
    carrier_hz: float | None = None,
    baseline=None,
    thresholds: dict[str, float] | None = None,
    families: dict[str, np.ndarray] | None = None,
    indicators: bool = True,
    tones: tuple[np.ndarray, np.ndarray] | None = None,
) -> LineAnalysis:
    """Statistics, thresholds and indicators of a record (steps 1–4 of :mod:`epicycle.diagnosis`).

    Parameters
    ----------
    recording : Recording
        Every channel is analysed as a current (constant channels are skipped).
    config : Config
    settings : DiagnosisSettings, optional
    carrier_hz : float, optional
        The carrier frequency; estimated (:func:`estimate_carrier_hz`) when not given.
    baseline : Recording, optional
        A healthy record: the lines it carries leave the families (:func:`drop_carried_lines`).
    thresholds : dict, optional
        Detection thresholds per location; when given, no Monte Carlo runs and
        ``own_thresholds`` is None.
    families : dict, optional
        The line families (Hz) to use instead of computing them.
    indicators : bool
        Compute the classic indicators per channel (else ``indicators`` is empty).
    tones : (ndarray, ndarray), optional
        Lines a healthy machine carries, for the Monte Carlo null: frequencies and powers of shape
        (draws, channels, lines) in units of each line's lobe noise
        (:func:`epicycle.diagnosis.baselines.baseline_tones`).

    Returns
    -------
    LineAnalysis
        The statistics and thresholds per location, the families' excess powers, the indicators
        per channel, the spectra and families behind them.
    """
    settings = settings or DiagnosisSettings()
    if carrier_hz is None:
        carrier_hz, source = estimate_carrier_hz(recording, config)
    else:
        source = "given"
    chans = {k: v for k, v in recording.channels.items() if np.ptp(v) > 0}
    if not chans:
        raise DataError(f"{recording.source}: every selected channel is constant")
    gs = config.gear_set
    f_m = gs.ring_teeth * carrier_hz
    f_max = (settings.mesh_harmonics + 0.6) * f_m
    dec = {k: decimate(v, recording.fs, f_max) for k, v in chans.items()}
    rate = next(iter(dec.values()))[1]
    n = next(iter(dec.values()))[0].size
    resolution = rate / n
    computed, ff = line_families(config, carrier_hz, rate, resolution, settings)
    stator = is_stator_analysis(chans)  # a PMSG's stator record: the planet's whole comb, weighted
    if stator:
        computed["planet"] = planet_comb(computed, ff, min(f_max, 0.45 * rate), resolution)
    families = computed if families is None else {k: np.asarray(v, dtype=float) for k, v in families.items()}
    check_length(recording, config, carrier_hz)
    spectra = {k: psd(x, rate) for k, (x, _) in dec.items()}
    f0 = next(iter(spectra.values()))[0]
    guard = guard_mask(f0, families, ff, resolution)
    if baseline is not None:
        drop_carried_lines(baseline, spectra, families, ff, resolution, guard, f_max, rate)
        guard = guard_mask(f0, families, ff, resolution)
    masks = exclusive_lines(config, families, f_m, resolution)
    weights = stator_weights(spectra, families, guard) if stator else {}
    stats = dict.fromkeys(LOCATIONS, 0.0)
    own = dict.fromkeys(LOCATIONS, 0.0)
    excess = dict.fromkeys(LOCATIONS, 0.0)
    table: dict[str, Any] = {}
    for c, (k, (x, _)) in enumerate(dec.items()):
        f, p = spectra[k]
        for loc in LOCATIONS:
            if families[loc].size:
                if loc in weights:  # a stator record's planet: the weighted matched lobes
                    line = weighted_statistics(f, p, families[loc], guard, weights[loc][c])
                else:
                    line = line_statistics(f, p, families[loc], guard)
                stats[loc] += float(np.sum(line))
                own[loc] += float(np.sum(line[masks[loc]]))
                excess[loc] += excess_power(f, p, families[loc], guard)
        if indicators:  # the excess powers summed over the channels so far (this one included)
            table[k] = current_indicators(
                chans[k], x, rate, f_m, excess, recording.carrier_angle, gs.ring_teeth
            )
    if thresholds is None:
        densities = None
        if settings.null_noise == "record":
            densities = [residual_density(*spectra[k], guard) for k in dec]
        thresholds, own_thresholds = null_thresholds(
            n, rate, families, ff, resolution, len(dec), settings, masks, densities, tones
        )
        if weights:  # a stator record's planet: the null of its weighted statistic
            w_whole, w_own = weighted_null_thresholds(
                n, rate, families, ff, resolution, settings, masks, weights, densities, tones
            )
            thresholds, own_thresholds = {**thresholds, **w_whole}, {**own_thresholds, **w_own}
    else:
        own_thresholds = None
    return LineAnalysis(
        statistics=stats,
        thresholds=thresholds,
        own_statistics=own,
        own_thresholds=own_thresholds,
        excess=excess,
        indicators=table,
        spectra=spectra,
        families=families,
        carrier_hz=carrier_hz,
        speed_source=source,
        frequencies=ff,
        rate=rate,
        n=n,
    )


def likely_location(
    recording, config, settings: DiagnosisSettings, carrier_hz: float, analysis=None
) -> tuple[str, float]:
    """The location whose exclusive lines stand out most from the noise in ``recording`` (the
    record as :func:`analyse` reads it, at ``carrier_hz``), before any model run, and by how much:
    ``z = (S − n)/√n`` with S the sum of the noise-normalised powers of its n exclusive lines over
    the channels (about 1 a line on pure noise), the lines a healthy model carries not left out.
    A guess to start the severity fit's first model run early, not a decision. ``analysis``: that
    analysis, when it is at hand."""
    ones = dict.fromkeys(LOCATIONS, 1.0)
    a = analysis or analyse(recording, config, settings, carrier_hz, thresholds=ones, indicators=False)
    f_m = config.gear_set.ring_teeth * carrier_hz
    masks = exclusive_lines(config, a.families, f_m, a.rate / a.n)
    score = {}
    for loc in LOCATIONS:
        n = max(int(np.count_nonzero(masks[loc])) * len(a.spectra), 1)
        score[loc] = (a.own_statistics[loc] - n) / math.sqrt(n)
    best = max(score, key=score.get)
    return best, score[best]
