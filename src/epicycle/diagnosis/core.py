"""The diagnosis of one record: :func:`diagnose` (the method: :mod:`epicycle.diagnosis`)."""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from epicycle.config.limits import check_memory, memory_limit
from epicycle.diagnosis.analysis import analyse, check_length, likely_location
from epicycle.diagnosis.angle import angle_frame, carrier_angle
from epicycle.diagnosis.applicability import check_channels, misfits, speed_band
from epicycle.diagnosis.baselines import null_from_baselines
from epicycle.diagnosis.lines import DEFECT_FREQUENCY, LOCATIONS
from epicycle.diagnosis.model import model_method, simulated_recording, start_fit
from epicycle.diagnosis.planets import (
    MIN_PLANET_TURNS,
    identify_planet,
    identify_planet_from_vibration,
    planet_averages,
    planet_reason,
    planet_turns,
    vibration_indicators,
)
from epicycle.diagnosis.profile import PROFILE_MIN_VARIATION, profile_drive
from epicycle.diagnosis.result import DiagnosisResult
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.diagnosis.severity import config_at_speed, severity
from epicycle.diagnosis.speed import estimate_carrier_hz
from epicycle.diagnosis.stator import is_stator_record, stator_record
from epicycle.diagnosis.stator_profile import (
    at_record_load,
    follows_torque,
    severity_withheld,
    stator_profile_recording,
    stator_torque,
)
from epicycle.diagnosis.stator_turbine import (
    is_turbine_model,
    mean_carrier_speed,
    measurable_family,
    turbine_model_rate,
)
from epicycle.errors import ConfigError, DataError, GeometryWarning
from epicycle.gears.kinematics import fault_frequencies

logger = logging.getLogger(__name__)

__all__ = ["DiagnosisResult", "DiagnosisSettings", "analyse", "diagnose"]

SEVERITY_KIND = (
    "equivalent depth of a 10° raised-cosine spall, m (the spall on one tooth of the located gear, "
    "a planet's on its sun flank, that gives the measured excess family power in the configured model)"
)
SEVERITY_PERIODS = 40  # model time per severity run: periods of the lowest defect frequency (15 put a
# planet spall 27 % high: at the coarser resolution the mesh line's leakage skirt raises the floors)
# the severity fit's first run starts beside the null's healthy run when a location's exclusive
# lines stand this far out of the noise (analysis.likely_location; healthy records: ≤ 2.2 in 8)
GUESS_SCORE = 3.0
# peak memory of a diagnosis per sample and channel of the record, B (tracemalloc: 93–115 B on
# 60 and 120 s paper records at 10 kHz, constant speed and a ±8 % swing; the model runs included)
BYTES_PER_SAMPLE = 150


def diagnose(
    recording,
    config,
    baseline=None,
    settings: DiagnosisSettings | None = None,
    baselines: Sequence | None = None,
    baseline_bins: int = 1,
) -> DiagnosisResult:
    """Detect, locate and size a gear defect from a record of machine currents.

    Parameters
    ----------
    recording : Recording
        The measured record (:func:`epicycle.io.read_recording`). Every channel except
        ``vibration`` is analysed as a machine current; a ``vibration`` channel (a transducer
        on the ring at ``config.vibration``) together with a carrier angle names the planet.
    config : Config
        The gearbox model (geometry, machines, nominal speed).
    baseline : Recording, optional
        A healthy record of the same machine; its lines are excluded from the families. Without
        it the healthy model is simulated at the estimated speed (along the record's own speed
        profile when the speed varies and the drive follows a set point:
        :mod:`epicycle.diagnosis.profile`) for the same purpose.
    settings : DiagnosisSettings, optional
    baselines : sequence of Recording, optional
        Healthy records of the same machine: the null distribution comes from those in the
        record's operating cell (:mod:`epicycle.diagnosis.baselines`); with too few there, the
        model's null, as ``null_source`` says.
    baseline_bins : int
        Bins per operating axis (mean speed, mean load) over the baselines' range.

    Returns
    -------
    DiagnosisResult
        With ``status = "not applicable"`` and the reasons in ``not_applicable_reason`` when the
        record does not fit ``config`` (:mod:`epicycle.diagnosis.applicability`: sample rate,
        speed, mesh line, current levels); nothing is diagnosed then.

    Raises
    ------
    DataError
        Without a current channel, with a channel that is not one of the model's currents, with
        only constant channels, a record too short for the lowest defect frequency, or no way to
        find the speed.
    """
    with warnings.catch_warnings():  # derived configurations repeat the warnings already shown
        warnings.simplefilter("ignore", GeometryWarning)
        if isinstance(baseline_bins, bool) or not isinstance(baseline_bins, int) or baseline_bins < 1:
            raise ConfigError(
                f"baseline_bins must be a whole number ≥ 1 (got {baseline_bins!r})", parameter="baseline_bins"
            )
        check_size(recording)
        return _diagnose(
            recording,
            config,
            baseline,
            settings or DiagnosisSettings(),
            tuple(baselines or ()),
            baseline_bins,
        )


def check_size(recording) -> None:
    """Refuse a record whose diagnosis would exceed the memory ceiling
    (:func:`epicycle.config.limits.check_memory`), with the estimate: :data:`BYTES_PER_SAMPLE` a
    sample and channel, and the longest span that fits."""
    n = max((np.size(v) for v in recording.channels.values()), default=0)
    channels = max(len(recording.channels), 1)
    span = memory_limit() / (BYTES_PER_SAMPLE * channels * recording.fs)
    check_memory(
        BYTES_PER_SAMPLE * n * channels,
        f"{recording.source}: diagnosing its {n:,} samples × {channels} channels",
        f"diagnose a shorter span of it (up to about {span:.3g} s at {recording.fs:g} Hz)",
        parameter="recording",
    )


def _diagnose(full, config, baseline, settings: DiagnosisSettings, baselines=(), bins=1) -> DiagnosisResult:
    stator = is_stator_record(full)
    if stator:  # a PMSG's phase currents: Park's vector and its electrical angle
        phases, full = full, stator_record(full, config)  # (checks the phases and the PMSG)
        config = at_record_load(config, stator_torque(phases, config), mean_carrier_speed(full))
    if full.carrier_angle is not None and settings.planet1_angle_deg:
        full = replace(full, carrier_angle=full.carrier_angle - math.radians(settings.planet1_angle_deg))
    currents = {k: v for k, v in full.channels.items() if k != "vibration"}
    if not currents:
        raise DataError(
            f"{full.source}: no current channel; defects are detected, located and sized from "
            "machine currents, and a 'vibration' channel only serves to name the planet"
        )
    recording = replace(full, channels=currents)  # the angle and its source kept
    check_channels(recording)
    carrier_hz, source, misfit = math.nan, "not estimated", misfits(recording, config, settings)
    if not misfit:
        band = speed_band(config)
        if band is not None and band.high_hz > 0:  # too short even at the fastest plausible speed
            check_length(recording, config, band.high_hz)
        carrier_hz, source = estimate_carrier_hz(recording, config)
        misfit = misfits(recording, config, settings, carrier_hz, source)
    if misfit:
        return DiagnosisResult.not_applicable(recording.source, misfit, carrier_hz, source, settings)
    check_length(recording, config, carrier_hz)
    if baseline is not None:  # read at the record's lines: it needs the same length
        check_length(baseline, config, carrier_hz, "baseline", parameter="baseline")
    angle, source = carrier_angle(recording, config, carrier_hz)  # as to_angle_domain, the angle kept
    frame = angle_frame(config, settings, angle, recording.fs)
    in_angle = frame.record(recording, angle)
    carrier_hz = frame.carrier_hz
    logger.debug("%s: carrier %.6g Hz from the %s", recording.source, carrier_hz, source)
    config, at_speed, sim = model_setup(config, carrier_hz, recording, settings)
    sim_duration, sim_fs, chans = sim
    with_angle = replace(recording, carrier_angle=angle)  # the tacholess angle too: profiles follow it
    drive, described, early = model_runs(
        in_angle, with_angle, frame, config, settings, at_speed, baseline, sim, stator
    )
    try:
        a, null_source = null_analysis(
            in_angle, with_angle, frame, config, settings, baseline, baselines, bins, at_speed, sim,
            (drive, described),
        )
        averages, indicators = {}, dict(a.indicators)
        if "vibration" in full.channels:
            if full.carrier_angle is not None and planet_turns(full, at_speed) >= MIN_PLANET_TURNS:
                averages = planet_averages(full, at_speed)
            indicators["vibration"] = vibration_indicators(full, at_speed, averages)
        ratios = {loc: a.statistics[loc] / a.thresholds[loc] for loc in LOCATIONS}
        detected = any(r > 1 for r in ratios.values())
        own = {loc: a.own_statistics[loc] / a.own_thresholds[loc] for loc in LOCATIONS}
        location = max(own, key=own.get) if detected else None
        if early is not None and early.location != location:  # a wrong guess: its runs stop
            early.close(wait=False)
        reason = (  # "not identified: ..." until a planet is named; "planet not named: ..." withholds it
            planet_reason(config, full, settings.planet1_angle_deg)
            if location in ("planet", None)
            else f"not applicable: the defect is located on the {location}"
        )
        size = interval = planet = crack = estimate = None
        withheld = severity_withheld(config, frame.variation) if detected and stator else ""
        fit_on, note = a, withheld
        if detected and not withheld and stator and is_turbine_model(config):  # diagnosis/stator_turbine.py
            fit_on, early, note = measurable_family(a, at_speed, location, settings, sim, frame)
        if detected and not withheld:
            estimate = severity(
                in_angle,
                at_speed,
                location,
                fit_on,
                settings,
                sim_duration,
                sim_fs,
                chans,
                frame,
                along=drive,
                early=early,
            )
            if estimate is not None:
                size, interval, crack = estimate.depth, estimate.interval, estimate.crack
            identifiable = location == "planet" and reason.startswith("not identified")
            if identifiable and "vibration" in full.channels and recording.carrier_angle is not None:
                planet, reason = identify_planet_from_vibration(full, at_speed, averages)
            elif identifiable and size is not None and recording.carrier_angle is not None:
                planet, reason = identify_planet(recording, at_speed, size, chans)
    finally:  # a wrong guess's runs too, and on an error: nothing runs on after the result
        if early is not None:
            early.close()
    return DiagnosisResult(
        detected=detected,
        location=location,
        planet=planet,
        planet_reason=reason,
        severity=size,
        severity_interval=interval,
        severity_kind=SEVERITY_KIND,
        severity_note=note,
        crack_equivalent=crack,
        severity_noise_interval=None if estimate is None else estimate.noise_interval,
        te_area=None if estimate is None else estimate.te_area,
        te_area_interval=None if estimate is None else estimate.te_area_interval,
        statistics=a.statistics,
        thresholds=a.thresholds,
        carrier_hz=carrier_hz,
        speed_source=source,
        speed_range_hz=frame.speed_range_hz,
        indicators=indicators,
        settings=settings,
        source=recording.source,
        families={k: v.tolist() for k, v in a.families.items()},
        location_ratios=own,
        planet_averages=averages,
        spectrum=a.spectra,
        null_source=null_source,
    )


def model_setup(config, carrier_hz: float, recording, settings):
    """The configuration and its steady version at ``carrier_hz`` (``at_speed``, healthy) that
    every model run derives from, their solver's method the diagnosis's
    (:func:`~epicycle.diagnosis.model.model_method`), and the runs' (duration, rate, channels):
    ``SEVERITY_PERIODS`` of the lowest defect frequency (at least 2 s), 8 samples per period of
    the highest mesh harmonic read plus one (at least 500 Hz, at most the record's), the record's
    channels that are not constant."""
    at_speed = config_at_speed(config.with_defects(), carrier_hz)
    method = {"solver.method": model_method(at_speed)}
    gs = config.gear_set
    ff = fault_frequencies(gs.sun_teeth, gs.planet_teeth, gs.ring_teeth, gs.n_planets, carrier_hz)
    lowest = min(ff[DEFECT_FREQUENCY[loc]] for loc in LOCATIONS)
    duration = settings.severity_duration or max(SEVERITY_PERIODS / lowest, 2.0)
    fs = min(recording.fs, max(8 * (settings.mesh_harmonics + 1) * ff["mesh"], 500.0))
    fs = turbine_model_rate(config, fs)  # a turbine's: whole samples per controller period
    chans = [k for k, v in recording.channels.items() if np.ptp(v) > 0]
    return config.with_overrides(method), at_speed.with_overrides(method), (duration, fs, chans)


def model_runs(in_angle, recording, frame, config, settings, at_speed, baseline, sim, stator: bool):
    """The model drive along ``recording``'s speed profile (:func:`~epicycle.diagnosis.profile.
    profile_drive`: when the speed varies, without a measured ``baseline``; else None) and its
    description, and the severity fit's runs started early for the location guessed from the
    record alone (:func:`~epicycle.diagnosis.analysis.likely_location`;
    :func:`~epicycle.diagnosis.model.start_fit`), None when no location stands out by
    :data:`GUESS_SCORE`, and for a ``stator`` record."""
    duration, fs, chans = sim
    drive, described = None, ""
    if baseline is None and frame.variation > PROFILE_MIN_VARIATION and not follows_torque(config):
        angle = recording.carrier_angle
        drive, described = profile_drive(config, recording, angle, frame.tracking_hz, fs, chans)
    if stator:
        return drive, described, None
    ones = dict.fromkeys(LOCATIONS, 1.0)
    before = analyse(in_angle, config, settings, 1.0, thresholds=ones, indicators=False)
    guess, score = likely_location(in_angle, config, settings, 1.0, before)
    if score < GUESS_SCORE:
        return drive, described, None
    early = start_fit(at_speed, guess, duration, fs, chans, drive, (before, frame, settings))
    return drive, described, early


def null_analysis(
    in_angle, recording, frame, config, settings, baseline, baselines, bins, at_speed, sim, profile
):
    """Steps 2–4 on the record in the angle domain ``in_angle`` (``recording`` in time, with its
    carrier angle, measured or tacholess), with the null they rest on, and its
    description: the healthy model's lines (at the record's speed profile when the speed varies,
    ``profile`` = (:class:`~epicycle.diagnosis.profile.ProfileDrive` or None, its description),
    :mod:`epicycle.diagnosis.profile`; or the measured ``baseline``'s) leave the families; the
    thresholds come from the ``baselines`` in the record's cell when there are enough
    (:mod:`epicycle.diagnosis.baselines`), else from the model's null."""
    duration, fs, chans = sim
    described, model = "the healthy model at the record's mean speed", None
    drive, text = profile
    if baseline is None:
        if frame.variation > PROFILE_MIN_VARIATION and follows_torque(config):  # a PMSG's stator
            model, described = stator_profile_recording(  # currents: diagnosis/stator_profile.py
                config, recording, recording.carrier_angle, frame.tracking_hz, fs, chans
            )
        elif frame.variation > PROFILE_MIN_VARIATION:
            described = text
            model = None if drive is None else drive.run(config.with_defects())
        baseline = model or simulated_recording(at_speed, duration, fs, chans)
        angle = None
    else:
        described = f"the measured baseline {baseline.source}"
        angle, _ = carrier_angle(baseline, config, estimate_carrier_hz(baseline, config)[0])
    model_null = f"model: lines of {described} left out, {settings.null_noise} noise"
    if not baselines:
        return analyse(in_angle, config, settings, 1.0, frame.record(baseline, angle)), model_null
    ones = dict.fromkeys(LOCATIONS, 1.0)
    first = analyse(
        in_angle, config, settings, 1.0, frame.record(baseline, angle), thresholds=ones, indicators=False
    )
    tones, families, text = null_from_baselines(
        recording, frame, config, settings, first.families, list(first.spectra), baselines, bins
    )
    if tones is None:
        text = f"{model_null} ({text})"
    return analyse(in_angle, config, settings, 1.0, families=families, tones=tones), text
