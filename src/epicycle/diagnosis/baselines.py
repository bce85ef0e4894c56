"""The null distribution from healthy baseline records of the same machine, binned by operating
condition (issue 11, item 2: thresholds that hold where the model does not).

A real machine carries lines its healthy model does not produce: a tone of the drive, a
stiffness wave of another shape, an electrical line locked to the shaft. Where such a line falls
on a fault family, the model's null (Gaussian noise, the healthy model's own lines left out)
calls every healthy record of that machine defective. Healthy records of the machine itself know
those lines. Here they set the null:

1. each baseline's *operating condition* is its mean carrier speed (Hz) and its mean load (the
   mean magnitude of its generator current, or of its motor current without one: the quantity
   the machines' torque is proportional to); with ``bins`` = N the baselines' range of each is cut
   into N equal bins, and the baselines in the record's cell (N × N cells) are used; a record
   outside the baselines' range by more than half a bin has no cell;
2. each of those baselines is brought to the record's carrier-angle frame and read at the
   record's family lines: per channel and line, its excess power (lobe power − the lobe noise)
   and its line statistic;
3. a line is *carried* when the baselines' mean statistic exceeds ``1 + 3·LINE_SD/√k`` (k
   baselines; ``LINE_SD`` the statistic's standard deviation on noise); the null's Monte Carlo
   (:func:`epicycle.diagnosis.thresholds.null_thresholds`) then adds to each noise record the
   carried lines of one baseline drawn at random (a bootstrap over the cell's baselines, which
   carries their spread from record to record), with the record's noise
   (``settings.null_noise``).

Fewer than :data:`MIN_PER_BIN` baselines in the record's cell: the model null is used, and the
result says so (``null_source``). A weakly carried line still counts for detection, its share
of the threshold grown by its power; a strongly carried one (:data:`STRONG_RATIO`) leaves the
families, and stays in the null's records.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from epicycle.diagnosis.lines import LOCATIONS, lobe_noise, lobe_powers
from epicycle.errors import DataError

MIN_PER_BIN = 2  # baselines needed in the record's cell; fewer: the model null (stated)
LINE_SD = 0.66  # standard deviation of one line's statistic on Gaussian noise (±2-bin Hann lobe
# over a ±40-bin mean floor; measured on 60 white-noise records of the paper rig, 48 lines)
CARRIED_SIGMAS = 3.0
STRONG_RATIO = 10.0  # a line the baselines carry at 10× its lobe noise leaves the families (as
# a measured baseline's carried lines do, analysis.drop_carried_lines): its power's spread from
# record to record would swamp the statistic (a tone at 20× the lobe noise raised the sun's
# threshold 20-fold and hid a 4 µm spall); it stays in the null's records, where it sets the
# floors of the lines beside it as it does in the record


@dataclass(frozen=True)
class Condition:
    """The operating condition of a record: mean carrier speed (Hz) and mean load (A)."""

    speed_hz: float
    load: float


def load_level(recording) -> float:
    """The mean load of ``recording``: the mean magnitude of its generator current, or of its
    motor current without one (A; the machines' torque is proportional to it)."""
    for name in ("generator_current", "motor_current"):
        x = recording.channels.get(name)
        if x is not None and np.ptp(x) > 0:
            return float(abs(np.mean(x)))
    x = next(iter(recording.channels.values()))
    return float(abs(np.mean(x)))


def cell_of(value: float, lo: float, hi: float, bins: int) -> int | None:
    """The bin of ``value`` among ``bins`` equal bins over [lo, hi]; None when it lies outside
    by more than half a bin (a single bin takes every value).

    Examples
    --------
    >>> cell_of(5.0, 0.0, 10.0, 2), cell_of(10.4, 0.0, 10.0, 4), cell_of(20.0, 0.0, 10.0, 4)
    (1, 3, None)
    """
    if bins == 1:
        return 0
    width = (hi - lo) / bins
    if width <= 0:
        return 0 if abs(value - lo) <= 0.05 * max(abs(lo), 1e-300) else None
    if value < lo - width / 2 or value > hi + width / 2:
        return None
    return int(min(max(math.floor((value - lo) / width), 0), bins - 1))


def select(record: Condition, conditions: Sequence[Condition], bins: int) -> tuple[list[int], str]:
    """The indices of the baselines in ``record``'s cell and a description of the cell."""
    speeds = np.array([c.speed_hz for c in conditions])
    loads = np.array([c.load for c in conditions])
    cells = []
    for values, x in ((speeds, record.speed_hz), (loads, record.load)):
        lo, hi = float(values.min()), float(values.max())
        cells.append((cell_of(x, lo, hi, bins), [cell_of(v, lo, hi, bins) for v in values], lo, hi))
    (cs, bs, s_lo, s_hi), (cl, bl, l_lo, l_hi) = cells
    if cs is None or cl is None:
        return [], "outside the baselines' operating range"
    chosen = [i for i in range(len(conditions)) if bs[i] == cs and bl[i] == cl]
    if bins == 1:
        text = "one bin"
    else:
        ws, wl = (s_hi - s_lo) / bins, (l_hi - l_lo) / bins
        speed = f"{s_lo + cs * ws:.4g}–{s_lo + (cs + 1) * ws:.4g} Hz"
        load = f"{l_lo + cl * wl:.4g}–{l_lo + (cl + 1) * wl:.4g} A"
        text = f"bin {cs + 1}/{bins} of mean carrier speed ({speed}) × {cl + 1}/{bins} of mean load ({load})"
    return chosen, text


def baseline_tones(
    analyses: Sequence, families: dict[str, np.ndarray], channels: Sequence[str]
) -> tuple[np.ndarray, np.ndarray, int]:
    """The carried lines of healthy baselines read at ``families`` (their
    :class:`~epicycle.diagnosis.analysis.LineAnalysis`, each in the record's frame): the lines
    (orders), their excess powers of shape (baselines, channels, lines) in units of each
    baseline's lobe noise at the line (lobe power over lobe noise − 1), zero where a line is not
    carried, and which lines are carried strongly (mean statistic over ``STRONG_RATIO`` in some
    channel: they leave the families). Relative to the noise: the null's Monte Carlo adds them
    at that ratio to its own noise (:func:`epicycle.diagnosis.thresholds.tone_scale`); in units²
    they were added to unit-variance white noise, where a line at 6× its lobe noise in A² was
    lost, and the baselines' null alarmed on 107 of 150 healthy records at a designed 10 %."""
    lines = np.unique(np.concatenate([families[loc] for loc in LOCATIONS if families[loc].size] or [[]]))
    k = len(analyses)
    excess = np.zeros((k, len(channels), lines.size))
    stats = np.zeros((k, len(channels), lines.size))
    for b, a in enumerate(analyses):
        guard = a.guard()
        for c, name in enumerate(channels):
            f, p = a.spectra[name]
            noise = lobe_noise(f, p, lines, guard)
            lobe = lobe_powers(f, p, lines)
            stats[b, c] = lobe / np.maximum(noise, 1e-300)
            excess[b, c] = np.clip(stats[b, c] - 1, 0, None)
    mean = stats.mean(axis=0)
    carried = mean > 1 + CARRIED_SIGMAS * LINE_SD / math.sqrt(max(k, 1))
    strong = (mean > STRONG_RATIO).any(axis=0)
    return lines, np.where(carried[None], excess, 0.0), strong


def check_channels(baseline, channels: Sequence[str]) -> None:
    """Raise :class:`DataError` (``parameter = "baseline"``) when ``baseline`` lacks one of the
    record's analysed ``channels``."""
    missing = [k for k in channels if k not in baseline.channels]
    if missing:
        raise DataError(
            f"{baseline.source}: baseline has no channel {missing[0]!r} (the record's channels: "
            f"{', '.join(channels)})",
            parameter="baseline",
        )


def null_from_baselines(
    recording, frame, config, settings, families: dict[str, np.ndarray], channels: Sequence[str],
    baselines: Sequence, bins: int,
) -> tuple[tuple[np.ndarray, np.ndarray] | None, dict[str, np.ndarray], str]:  # fmt: skip
    """The carried lines of the baselines in ``recording``'s operating cell, for the null's Monte
    Carlo (:func:`baseline_tones`), the families without the strongly carried lines, and the
    description of the null; (None, ``families``, why) when the cell holds fewer than
    :data:`MIN_PER_BIN` baselines (the model null is then used).

    ``recording`` is the record in time (its load level), ``frame`` its carrier-angle frame;
    ``families`` the record's lines (orders) and ``channels`` its analysed channels.

    Raises
    ------
    DataError
        A baseline without one of the record's channels, or too short (``parameter = "baseline"``).
    """
    from epicycle.diagnosis.analysis import analyse, check_length
    from epicycle.diagnosis.angle import carrier_angle
    from epicycle.diagnosis.speed import estimate_carrier_hz

    conditions, angles = [], []
    for b in baselines:
        check_channels(b, channels)
        hz = estimate_carrier_hz(b, config)[0]
        check_length(b, config, hz, "baseline", parameter="baseline")
        angles.append(carrier_angle(b, config, hz)[0])
        conditions.append(Condition(hz, load_level(b)))
    chosen, cell = select(Condition(frame.carrier_hz, load_level(recording)), conditions, bins)
    if len(chosen) < MIN_PER_BIN:
        return (
            None,
            families,
            (
                f"the model's null: {len(chosen)} of {len(baselines)} baselines in the record's cell "
                f"({cell}), {MIN_PER_BIN} needed"
            ),
        )
    given = {"thresholds": dict.fromkeys(LOCATIONS, 1.0), "families": families, "indicators": False}
    analyses = []
    for i in chosen:
        b = baselines[i]
        framed = frame.record(replace(b, channels={k: b.channels[k] for k in channels}), angles[i])
        analyses.append(analyse(framed, config, settings, 1.0, **given))
    lines, powers, strong = baseline_tones(analyses, families, channels)
    carried = int((powers.max(axis=(0, 1)) > 0).sum())
    kept = {loc: v[~np.isin(v, lines[strong])] for loc, v in families.items()}
    return (
        (lines, powers),
        kept,
        (
            f"baselines: {len(chosen)} of {len(baselines)} healthy records ({cell}); "
            f"{carried} line(s) they carry in the null, {int(strong.sum())} of them strong enough to leave "
            f"the families; {settings.null_noise} noise"
        ),
    )
