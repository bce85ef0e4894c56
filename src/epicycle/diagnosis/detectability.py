"""Detectability study: how small a defect the current indicators find, against noise and
against the speed varying within the record.

For each defect location (sun, planet, ring) and type (spall depth, root-crack stiffness loss) and
a grid of sizes, the model is simulated once (noise-free); white noise at each SNR is added
``realizations`` times to the defective and to the healthy record, and each indicator's
distribution healthy vs defective gives its ROC curve and AUC (Mann–Whitney). The detection limit
is the smallest size whose detection probability reaches 90 % at a 1 % false-alarm rate (the
threshold: the 99th percentile of the indicator on healthy records), interpolated on log size.

Speed variation (``speed_variations``): for each relative swing v, healthy and defective records
are simulated with the speed set point (a speed-controlled rig) or the input torque (a torque
drive) following ``1 + v·s(t)`` (:func:`swing_profile`: two slow sines, the same shape for every v,
spanning exactly −1…1 within the record), and, by default, analysed in the carrier-angle domain
as the diagnosis does (:class:`~epicycle.diagnosis.angle.AngleFrame`), with the true carrier angle
(a tacho: the study measures what the physics allows; following the speed without one is the
diagnosis's business). v = 0 is the configured constant operating point.

Conventions: SNR is the ratio of the current's ripple RMS (its AC RMS at constant speed; with a
swing, its RMS above the speed-tracking bandwidth, the slow operating swing left out) to the
noise RMS, in dB; noise is white in *time*, added to the simulated current at its (decimated)
rate, before any resampling to angle. The current is decimated towards 4·f_max, f_max = (mesh
harmonics + 0.6)·f_mesh at the nominal speed, as the diagnosis does; at the study's sample rate of
8·f_max the factor rounds down to 1, so a time-domain record keeps its noise up to 4·f_max, while
the resampling to angle low-passes at 1.1·f_max at the highest speed. The family statistic and
THD, which read spectral densities, do not notice; the ripple ratio and kurtosis, which read the
whole band, see less noise in the angle domain at the same SNR.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from epicycle.config.limits import (
    MAX_REALIZATIONS,
    MAX_STUDY_RUNS,
    MAX_STUDY_SIZES,
    MAX_STUDY_TRIALS,
    check_memory,
)
from epicycle.diagnosis.angle import AngleFrame, angle_frame
from epicycle.diagnosis.detectability_result import INDICATORS, TYPES, DetectabilityResult, case_key
from epicycle.diagnosis.lines import (
    DEFECT_FREQUENCY,
    decimate,
    guard_mask,
    line_families,
    line_statistics,
)
from epicycle.diagnosis.model import equivalent_defect
from epicycle.diagnosis.planets import identify_planet_from_vibration, planet_averages
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.diagnosis.swing import carrier_swing, ripple_rms, swing_inputs, swing_profile
from epicycle.errors import ConfigError, GeometryWarning, ResourceError
from epicycle.io import ModelInputs, Recording
from epicycle.signal import psd

__all__ = [
    "INDICATORS",
    "TYPES",
    "DetectabilityResult",
    "check_axes",
    "check_work",
    "detectability",
    "detection_limit",
    "roc_auc",
    "roc_curve",
]

CURRENTS = ("motor_current", "generator_current")
MAX_VARIATION = 0.3  # the angle frame follows up to this swing (see angle_frame's speed-ratio check)


# ---------------------------------------------------------------------------- statistics
def roc_auc(healthy: np.ndarray, defect: np.ndarray) -> float:
    """P(defect score > healthy score) + ½·P(tie): the Mann–Whitney AUC.

    Examples
    --------
    >>> roc_auc(np.array([0.0, 1.0]), np.array([0.5, 2.0]))
    0.75
    """
    from scipy.stats import mannwhitneyu

    return float(
        mannwhitneyu(defect, healthy, alternative="greater").statistic / (defect.size * healthy.size)
    )


def roc_curve(healthy: np.ndarray, defect: np.ndarray) -> tuple[list[float], list[float]]:
    """(false-alarm rates, detection rates) of the threshold at each score, from (0, 0) to (1, 1)."""
    thr = np.unique(np.r_[healthy, defect])[::-1]
    fpr = [float(np.mean(healthy >= t)) for t in thr]
    tpr = [float(np.mean(defect >= t)) for t in thr]
    return [0.0, *fpr, 1.0], [0.0, *tpr, 1.0]


def detection_limit(sizes: list[float], pd: list[float], target: float = 0.9) -> float | None:
    """The smallest size whose detection probability reaches ``target``, interpolated on log size
    between the grid points; the first size when it already does, None when none does.

    Examples
    --------
    >>> round(detection_limit([1.0, 100.0], [0.8, 1.0]), 6)
    10.0
    """
    for i, p in enumerate(pd):
        if p >= target:
            if i == 0:
                return sizes[0]
            a, b = math.log(sizes[i - 1]), math.log(sizes[i])
            w = (target - pd[i - 1]) / (p - pd[i - 1]) if p > pd[i - 1] else 1.0
            return float(math.exp(a + w * (b - a)))
    return None


# ---------------------------------------------------------------------------- the study
@dataclass(frozen=True)
class _Record:
    """One noise-free simulated record: the band-limited currents, the carrier angle at their
    rate, and the ring transducer's vibration with the carrier angle at the simulation's rate."""

    currents: dict[str, np.ndarray]
    rate: float
    angle: np.ndarray
    transducer: tuple[np.ndarray, np.ndarray]


@dataclass
class _Domain:
    """Where one variation's records are analysed: the time domain (lines at ``carrier_hz``) or,
    with a ``frame``, the carrier-angle domain (lines in carrier orders).

    In the angle domain the records are cut to a whole number of mesh periods (the frame's samples
    per revolution a multiple of Z_r): the mesh harmonics, by far the strongest lines, then fall
    on bins and the Hann window leaks none of their power into the noise floors of the family
    lines beside them. Otherwise the floors there depend on where the record's length happens to
    fall (at 30 dB, half a bin off raises them about threefold near the mesh line), and at each
    speed variation differently. (The time-domain record at the default length holds 20·Z_p mesh
    periods of the paper rig's nominal speed: on bins too.)"""

    config: Any
    settings: DiagnosisSettings
    rate: float  # the band-limited currents' sample rate, Hz
    carrier_hz: float
    frame: AngleFrame | None
    grids: dict[int, tuple[dict[str, np.ndarray], np.ndarray]] = field(default_factory=dict)

    @property
    def fs(self) -> float:
        """Sample rate of the analysed series: Hz, or samples per carrier revolution."""
        return self.rate if self.frame is None else float(self.frame.samples_per_rev)

    def transform(self, series: dict[str, np.ndarray], angle: np.ndarray) -> dict[str, np.ndarray]:
        """``series`` (name → realizations × samples, at ``rate``) in this domain."""
        if self.frame is None:
            return series
        flat = {f"{k}/{r}": row for k, rows in series.items() for r, row in enumerate(rows)}
        out = self.frame.record(Recording("study", self.rate, flat, angle)).channels
        per_mesh = self.frame.samples_per_rev // self.config.gear_set.ring_teeth
        n = len(next(iter(out.values())))
        n -= n % per_mesh  # a whole number of mesh periods: the mesh harmonics fall on bins
        return {k: np.stack([out[f"{k}/{r}"][:n] for r in range(len(rows))]) for k, rows in series.items()}

    def grid(self, n: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """The locations' line families and the guard mask of an ``n``-sample series."""
        if n not in self.grids:
            f_c = self.carrier_hz if self.frame is None else 1.0
            families, ff = line_families(self.config, f_c, self.fs, self.fs / n, self.settings)
            self.grids[n] = families, guard_mask(np.fft.rfftfreq(n, 1 / self.fs), families, ff, self.fs / n)
        return self.grids[n]


@dataclass(frozen=True)
class _Study:
    """What every case of one study shares."""

    config: Any
    duration: float
    fs: float
    f_max: float
    realizations: int
    rng: np.random.Generator

    def run(self, config, inputs: ModelInputs | None = None) -> _Record:
        """The noise-free record of ``config`` driven by ``inputs``."""
        from epicycle.dynamics.simulation import simulate

        res = simulate(config, self.duration, self.fs, inputs=inputs)
        currents, rate = {}, res.fs
        for k in CURRENTS:
            if np.ptp(res[k]) > 0:
                currents[k], rate = decimate(res[k], res.fs, self.f_max)
        angle = res["carrier_angle"]
        step = round(res.fs / rate)  # decimation keeps every step-th time
        return _Record(currents, rate, angle[::step], (res["vibration"], angle))

    def named(self, transducer: tuple[np.ndarray, np.ndarray], snr: float) -> tuple[float, float]:
        """Shares of noisy realizations in which the windowed averages name planet 1 (the damaged
        one) and another planet."""
        vib, angle = transducer
        sd = float(np.std(vib)) / 10 ** (snr / 20)
        right = wrong = 0
        for _ in range(self.realizations):
            noisy = vib + self.rng.normal(scale=sd, size=vib.size)
            rec = Recording("study", self.fs, {"vibration": noisy}, angle)
            planet, _ = identify_planet_from_vibration(rec, self.config, planet_averages(rec, self.config))
            right += planet == 1
            wrong += planet not in (None, 1)
        return right / self.realizations, wrong / self.realizations

    def scores(
        self, record: _Record, domain: _Domain, snr: float, location: str, noise_sd
    ) -> dict[str, np.ndarray]:
        """Each indicator over ``realizations`` noisy copies of the record's currents (noise added
        in time, then brought to ``domain``; summed over channels); the family statistic over
        ``location``'s lines."""
        from epicycle.signal import ripple, thd

        n_r = self.realizations
        noisy = {k: np.empty((n_r, x.size)) for k, x in record.currents.items()}
        for r in range(n_r):
            for k, x in record.currents.items():
                noisy[k][r] = x + self.rng.normal(scale=noise_sd[k] / 10 ** (snr / 20), size=x.size)
        out = {ind: np.zeros(n_r) for ind in INDICATORS}
        for y in domain.transform(noisy, record.angle).values():
            f, p = psd(y, domain.fs)
            families, guard = domain.grid(y.shape[-1])
            out["family statistic"] += np.sum(line_statistics(f, p, families[location], guard), axis=-1)
            for r in range(n_r):
                rp = ripple(y[r])
                out["THD % (MATLAB thd)"][r] += thd(y[r], domain.fs).percent
                out["ripple std/mean"][r] += rp.ripple_ratio
                out["kurtosis"][r] += rp.kurtosis
        return out


def _compare(healthy: np.ndarray, defect: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
    """AUC and detection probability at 1 % false alarms of one indicator, scored in the direction
    it moves with the defect (an indicator may fall), and the signed scores."""
    sign = 1.0 if np.median(defect) >= np.median(healthy) else -1.0
    hs, ds = sign * healthy, sign * defect
    thr = np.quantile(hs, 0.99)
    return roc_auc(hs, ds), float(np.mean(ds > thr)), hs, ds


@dataclass
class _Tables:
    """The study's results as they accumulate (the fields of :class:`DetectabilityResult`)."""

    auc: dict = field(default_factory=dict)
    pdet: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)
    roc: dict = field(default_factory=dict)
    planet_named: dict = field(default_factory=dict)
    planet_misnamed: dict = field(default_factory=dict)
    speed_swing: dict = field(default_factory=dict)


def _variation(
    study: _Study,
    variation: float,
    domain_name: str,
    settings: DiagnosisSettings,
    grid: dict[str, Any],
    tables: _Tables,
    progress: Callable[[str], None] | None,
) -> None:
    """Every case of one speed variation, into ``tables``. ``grid``: snrs, sizes, types,
    locations, the nominal carrier frequency (Hz) and the seed of the swing's shape."""
    cfg, snrs, sizes = study.config, grid["snrs"], grid["sizes"]
    tag = f" (swing ±{100 * variation:g} %)" if variation else ""
    if variation:
        t, factor = swing_profile(np.random.default_rng([grid["seed"], 1]), study.duration, variation)
        run_cfg, inputs = swing_inputs(cfg, t, factor)
    else:
        run_cfg, inputs = cfg, None
    if progress:
        progress("healthy" + tag)
    healthy = study.run(run_cfg, inputs)
    frame = angle_frame(cfg, settings, healthy.transducer[1], study.fs)
    z_r = cfg.gear_set.ring_teeth  # samples per revolution: a multiple of the mesh order (see _Domain)
    frame = replace(frame, samples_per_rev=z_r * math.ceil(frame.samples_per_rev / z_r))
    tables.speed_swing[str(float(variation))] = carrier_swing(
        healthy.transducer[1], study.fs, frame.tracking_hz
    )
    domain = _Domain(
        cfg,
        settings,
        healthy.rate,
        frame.carrier_hz if variation else grid["carrier_hz"],
        frame if domain_name == "angle" else None,
    )
    # the ripple about the (slowly varying) operating point; at constant speed the AC RMS, without
    # the decimation filter's transients at the record's ends (on nrel-5mw they made the plain std
    # 26 times the ripple's, and the limits as many times too large)
    noise_sd = {k: ripple_rms(x, domain.rate, frame.tracking_hz) for k, x in healthy.currents.items()}
    base = {
        (loc, snr): study.scores(healthy, domain, snr, loc, noise_sd)
        for loc in grid["locations"]
        for snr in snrs
    }
    for loc in grid["locations"]:
        for kind in grid["types"]:
            key = case_key(loc, kind, variation)
            for name in ("auc", "pdet", "limits"):
                getattr(tables, name)[key] = {}
            records = []
            for size in sizes[kind]:
                if progress:
                    progress(f"{loc}/{kind} {size:.3g}{tag}")
                records.append(study.run(run_cfg.with_defects(equivalent_defect(loc, kind, size)), inputs))
            if loc == "planet" and cfg.gear_set.n_planets > 1:
                shares = {str(snr): [study.named(r.transducer, snr) for r in records] for snr in snrs}
                tables.planet_named[key] = {snr: [r for r, _ in v] for snr, v in shares.items()}
                tables.planet_misnamed[key] = {snr: [w for _, w in v] for snr, v in shares.items()}
            for snr in snrs:
                auc = tables.auc[key][str(snr)] = {ind: [] for ind in INDICATORS}
                pdet = tables.pdet[key][str(snr)] = {ind: [] for ind in INDICATORS}
                for i, record in enumerate(records):
                    d = study.scores(record, domain, snr, loc, noise_sd)
                    for ind in INDICATORS:
                        a, pd, hs, ds = _compare(base[loc, snr][ind], d[ind])
                        auc[ind].append(a)
                        pdet[ind].append(pd)
                        if i == len(records) // 2 and snr == snrs[len(snrs) // 2]:
                            entry = tables.roc.setdefault(key, {"size": sizes[kind][i], "snr": snr})
                            entry[ind] = roc_curve(hs, ds)
                tables.limits[key][str(snr)] = {
                    ind: detection_limit(sizes[kind], pdet[ind]) for ind in INDICATORS
                }


def check_axes(speed_variations: tuple[float, ...], domain: str) -> tuple[float, ...]:
    """The speed variations as floats, checked: distinct fractions in ``[0, MAX_VARIATION]``;
    ``domain`` ``"angle"`` or ``"time"``.

    Raises
    ------
    ConfigError
        Naming the parameter (``speed_variations`` or ``domain``).
    """
    try:
        variations = tuple(float(v) for v in speed_variations)
    except (TypeError, ValueError):
        variations = ()
    if (
        not variations
        or any(not 0 <= v <= MAX_VARIATION for v in variations)
        or len(set(variations)) < len(variations)
    ):
        raise ConfigError(
            f"speed variations must be distinct fractions in [0, {MAX_VARIATION:g}] "
            f"(0.08 for ±8 %; got {list(speed_variations)})",
            parameter="speed_variations",
        )
    if domain not in ("angle", "time"):
        raise ConfigError(f"domain must be 'angle' or 'time' (got {domain!r})", parameter="domain")
    return variations


def check_snrs(snrs: tuple[float, ...]) -> tuple[float, ...]:
    """The signal-to-noise ratios (dB) as floats, checked: at least one, finite and distinct.

    Raises
    ------
    ConfigError
        Naming the parameter ``snrs``.
    """
    try:
        values = tuple(float(s) for s in snrs)
    except (TypeError, ValueError):
        values = ()
    if not values or not all(map(math.isfinite, values)) or len(set(values)) < len(values):
        raise ConfigError(f"SNRs must be distinct finite numbers in dB (got {list(snrs)})", parameter="snrs")
    return values


def check_work(
    snrs: tuple[float, ...], n_sizes: int, runs_per_size: int, realizations: int, n_variations: int
) -> int:
    """Check a study's size before anything runs (:mod:`epicycle.config.limits`): 2 …
    MAX_STUDY_SIZES sizes, 10 … MAX_REALIZATIONS realizations, at most MAX_STUDY_RUNS simulations
    (``runs_per_size``: locations × types) and MAX_STUDY_TRIALS scored noisy records; returns the
    simulations. Raises ConfigError or ResourceError naming ``n_sizes`` or ``realizations``."""
    for name, value, low, high in (
        ("n_sizes", n_sizes, 2, MAX_STUDY_SIZES),
        ("realizations", realizations, 10, MAX_REALIZATIONS),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ConfigError(f"{name} must be a whole number ≥ {low} (got {value!r})", parameter=name)
        if value > high:
            message = f"{name} = {value}: a study takes at most {high} (epicycle.config.limits)"
            raise ResourceError(message, parameter=name)
    runs = n_variations * (1 + runs_per_size * n_sizes)
    if runs > MAX_STUDY_RUNS:
        raise ResourceError(
            f"the study would simulate {runs} records ({n_variations} speed variations × (1 healthy + "
            f"{runs_per_size} locations×types × {n_sizes} sizes)), more than {MAX_STUDY_RUNS} "
            "(epicycle.config.limits): fewer sizes, types, locations or speed variations",
            parameter="n_sizes",
        )
    trials = runs * len(snrs) * realizations
    if trials > MAX_STUDY_TRIALS:
        raise ResourceError(
            f"the study would score {trials:,} noisy records ({runs} records × {len(snrs)} SNRs × "
            f"{realizations} realizations), more than {MAX_STUDY_TRIALS:,} (epicycle.config.limits): "
            "fewer realizations or SNRs",
            parameter="realizations",
        )
    return runs


def _check_memory(cfg, duration: float, fs: float, n_sizes: int, realizations: int) -> None:
    """The memory of one simulation, and of the records and noisy realizations held at once."""
    from epicycle.dynamics.simulation import memory_estimate

    n = round(duration * fs)
    held = memory_estimate(cfg, n, fs) + 8 * n * (4 * n_sizes + 3 * len(CURRENTS) * realizations)
    what = f"a study of {duration:.4g} s records ({n:,} samples at {fs:.4g} Hz) × {realizations} realizations"
    check_memory(held, what, "shorter records (duration) or fewer realizations", parameter="duration")


def detectability(
    preset: str = "paper",
    snrs: tuple[float, ...] = (10.0, 20.0, 30.0),
    n_sizes: int = 5,
    types: tuple[str, ...] = ("spall", "crack"),
    locations: tuple[str, ...] = ("sun", "planet", "ring"),
    realizations: int = 40,
    duration: float | None = None,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    speed_variations: tuple[float, ...] = (0.0,),
    domain: str = "angle",
) -> DetectabilityResult:
    """Run the study (see the module docstring) on the bundled ``preset``.

    ``speed_variations``: the relative swings of the drive within each record (0.08: the set
    point, or for a torque drive the torque, ±8 %); ``domain``: ``"angle"`` (records resampled to
    uniform carrier angle with the true carrier angle) or ``"time"`` (as recorded, the lines at
    the record's mean carrier frequency).
    """
    from epicycle.config import load_preset
    from epicycle.dynamics.nominal import report
    from epicycle.gears.kinematics import fault_frequencies

    variations = check_axes(speed_variations, domain)
    snrs = check_snrs(snrs)
    check_work(snrs, n_sizes, len(types) * len(locations), realizations, len(variations))
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration must be a number of seconds > 0 (got {duration})", parameter="duration")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        cfg = load_preset(preset, {"solver.initial_state": "operating_point"})
    settings = DiagnosisSettings()
    gs = cfg.gear_set
    f_c = report(cfg).carrier_speed / (2 * math.pi)
    ff = fault_frequencies(gs.sun_teeth, gs.planet_teeth, gs.ring_teeth, gs.n_planets, f_c)
    duration = duration or max(20 / min(ff[k] for k in DEFECT_FREQUENCY.values()), 4.0)
    f_max = (settings.mesh_harmonics + 0.6) * ff["mesh"]
    _check_memory(cfg, duration, max(8 * f_max, 400.0), n_sizes, realizations)
    study = _Study(cfg, duration, max(8 * f_max, 400.0), f_max, realizations, np.random.default_rng(seed))
    grid = {
        "snrs": snrs,
        "sizes": {kind: list(np.geomspace(*TYPES[kind][1], n_sizes)) for kind in types},
        "types": types,
        "locations": locations,
        "carrier_hz": f_c,
        "seed": seed,
    }
    tables = _Tables()
    for v in variations:
        _variation(study, v, domain, settings, grid, tables, progress)
    return DetectabilityResult(
        preset=preset,
        snrs=list(snrs),
        sizes=grid["sizes"],
        auc=tables.auc,
        pd_at_1pct=tables.pdet,
        limits=tables.limits,
        roc=tables.roc,
        realizations=realizations,
        duration=duration,
        planet_named=tables.planet_named,
        planet_misnamed=tables.planet_misnamed,
        variations=list(variations),
        speed_swing=tables.speed_swing,
        drive="set point" if cfg.controller.enabled else "torque",
        domain=domain,
    )
