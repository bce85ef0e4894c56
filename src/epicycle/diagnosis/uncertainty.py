"""The shape-independent size of a local defect and the model-form part of the severity interval.

**Transmission-error area.** The currents see what a defect does to the loaded transmission error
(TE) while the damaged tooth is in mesh: a depression of the TE along the line of action. Its
*area per engagement* is ``A = ∫ Δe ds`` over the contact's travel s along the line of action (one
mesh period is one base pitch ``p_b = π·m·cos α₀``), in m²:

* a spall of depth D and width w mesh periods (raised cosine): ``A = D·p_b·w/2``;
* a root crack of stiffness loss l over w mesh periods (raised cosine W): under the static mesh
  force the tooth deflects ``δ_s·l·W`` more to first order in l (δ_s the static mesh deflection),
  so ``A = δ_s·l·p_b·w/2``, the area of a spall of depth ``δ_s·l``;
* a measured angle profile: ``scale·∫(v − median v)`` over one revolution.

Two defects of different shapes with the same area put about the same power on the defect's low
harmonics; they differ on the mesh sidebands as their widths differ.

**Model-form uncertainty.** A real machine differs from its configuration; the severity fit
(:mod:`epicycle.diagnosis.severity`) uses the configuration. :func:`model_form_interval`
propagates the ranges in :data:`PARAMETER_RANGES` through the inverse: the sensitivity of the
simulated excess power to each parameter at the fitted size (one model run per parameter at the
range's end) turns into a spread of the fitted size, ``Δlog D = −Δlog E / p`` with p the fit's
log-log slope. The spreads add in quadrature with the fits' own tolerance, and with the noise
interval give the 95 % interval. The severity is the equivalent 10° spall's depth: a defect of
another shape has another equivalent depth, not an error of it. The TE area, the shape-independent
size, also carries the shape spread (see :func:`assess`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from epicycle.diagnosis.analysis import LineAnalysis
from epicycle.diagnosis.lines import lobe_noise, lobe_powers, noise_floors
from epicycle.diagnosis.thresholds import shaped_noise
from epicycle.dynamics.machines import operating_point
from epicycle.dynamics.model import build_model
from epicycle.gears.geometry import contact_ratios, derive_geometry
from epicycle.signal import psd

REFERENCE_WIDTH_DEG = 10.0  # the equivalent spall's width (epicycle.config.Spall's default)


def base_pitch(config) -> float:
    """The base pitch ``p_b = 2π·r_bs/Z_s = π·m·cos α₀``, m: the line-of-action travel per mesh
    period (the same on the sun and the ring meshes).

    Examples
    --------
    >>> from epicycle.config import load_preset
    >>> round(base_pitch(load_preset("nrel-5mw")) * 1e3, 3)   # π·45 mm·cos 20°
    132.846
    """
    g = derive_geometry(config.gear_set, literal=config.model.paper_literal)
    return 2 * math.pi * g.r_bs / config.gear_set.sun_teeth


def _teeth(config, gear: str) -> int:
    gs = config.gear_set
    return {"sun": gs.sun_teeth, "planet": gs.planet_teeth, "ring": gs.ring_teeth}[gear]


def static_mesh_force(config) -> float:
    """One planet's mesh force at the operating point, N (a turbine's model with its files read)."""
    from epicycle.io import read_model_inputs

    op = operating_point(config, build_model(config, read_model_inputs(config) if config.rotor else None))
    return abs(op.mesh_force)


def static_mesh_deflection(config, mesh: str) -> float:
    """Static deflection of one planet's ``mesh`` ("sun" or "ring") under the operating point's
    mesh force, m (mean stiffness)."""
    k = config.mesh.sun_stiffness if mesh == "sun" else config.mesh.ring_stiffness
    return static_mesh_force(config) / k


def crack_width_periods(config, gear: str, mesh: str) -> float:
    """A crack's default engagement, mesh periods: the contact ratio of ``mesh``."""
    eps = config.mesh.ring_contact_ratio if mesh == "ring" else config.mesh.sun_contact_ratio
    return eps or contact_ratios(config.gear_set)[1 if mesh == "ring" else 0]


def spall_area(depth: float, width_periods: float, pitch: float) -> float:
    """TE area of a raised-cosine spall, m²: ``depth·pitch·width/2``.

    Examples
    --------
    >>> spall_area(2e-6, 0.5, 0.01)
    5e-09
    """
    return depth * pitch * width_periods / 2


def crack_area(loss: float, deflection: float, width_periods: float, pitch: float) -> float:
    """TE area of a raised-cosine root crack to first order in its loss, m²: the static mesh
    deflection grows by ``δ_s·l·W``, the TE of a spall of depth ``δ_s·l`` (a deep crack's grows
    faster, ``δ_s·l·W/(1 − l·W)`` at a fixed force; the load the other planets take off it works the
    other way).

    Examples
    --------
    >>> crack_area(0.3, 1e-6, 1.5, 0.01) == spall_area(0.3e-6, 1.5, 0.01)
    True
    """
    return spall_area(loss * deflection, width_periods, pitch)


def te_area_of(defect, config) -> float:
    """The loaded transmission-error area per engagement of ``defect`` (a spall, a crack or an
    angle profile holding one pit) in the machine ``config``, m² along the line of action."""
    pitch = base_pitch(config)
    z = _teeth(config, defect.gear)
    mesh = defect.gear if defect.gear != "planet" else ("ring" if defect.flank == "ring" else "sun")
    if defect.kind == "spall":
        return spall_area(defect.depth, defect.width_deg / 360 * z, pitch)
    if defect.kind == "crack":
        width = (
            defect.width_deg / 360 * z if defect.width_deg else crack_width_periods(config, defect.gear, mesh)
        )
        return crack_area(defect.stiffness_loss, static_mesh_deflection(config, mesh), width, pitch)
    if defect.kind == "profile" and defect.domain == "angle":
        from epicycle.io import read_profile

        x, v = read_profile(defect.file, defect.x_column, defect.value_column, "angle")
        order = np.argsort(x)
        x, v = np.r_[x[order], x[order][0] + 360.0], np.r_[v[order], v[order][0]]
        dev = np.abs(v - np.median(v)) * defect.scale
        return float(np.trapezoid(dev, x) / 360 * z * pitch)
    raise ValueError(f"no transmission-error area for a {defect.kind} defect")


# ---------------------------------------------------------------------------- model-form spread
# How far a real machine may differ from its configuration (issue 11): the range's end run by
# :func:`perturbations`. One run at one end stands for a one-σ change of log power: it also covers
# an opposite end up to twice as strong (a uniform position in the range has σ = end/√3). The mesh
# stiffness runs both ends and counts the one that changes the power more: with the stiff end
# alone the intervals covered 27 of 30 and 16 of 20 mismatched machines (bench_mismatch.py, seeds
# 10 000 and 30 000), and all seven misses were on machines with a mesh 8–20 % softer than
# configured (half the machines drawn have one), an end the stiff run does not see.
PARAMETER_RANGES = {
    "mesh stiffness": 0.20,  # ± relative, both meshes
    "stiffness variation": 0.30,  # ± relative
    "damping": 2.0,  # × and ÷ (log-uniform)
    "contact ratio": 0.1,  # ± absolute (rectangular stiffness wave only)
    "stiffness wave": 1.0,  # the other wave (sinusoidal ↔ rectangular), half the time
}
Z95 = 1.959963984540054  # two-sided 95 % normal quantile
FIT_TOLERANCE = 0.02  # the fits' own accuracy (their 2 % step), a 95 % half-width in log size
NOISE_DRAWS = 40  # noisy copies behind the noise part of the interval


@dataclass(frozen=True)
class SeverityEstimate:
    """What step 6 of the diagnosis finds (see :mod:`epicycle.diagnosis.severity`).

    ``depth`` (m) is the equivalent 10° spall's, ``interval`` its 95 % interval with the
    model-form part, ``noise_interval`` the part from the record's noise alone; ``crack`` the
    equivalent root crack (loss, low, high; ``interval``'s relative width); ``te_area`` (m²) the
    transmission-error area per engagement and its 95 % interval; ``sensitivities`` the change of
    log excess power at the fitted size when each parameter of :data:`PARAMETER_RANGES` sits at its
    range's end.
    """

    depth: float
    interval: tuple[float, float]
    noise_interval: tuple[float, float]
    crack: tuple[float, float, float] | None
    te_area: float
    te_area_interval: tuple[float, float]
    sensitivities: dict[str, float] = field(default_factory=dict)


def perturbations(config) -> list[tuple[str, dict[str, Any], float]]:
    """The runs behind the model-form spread: (parameter, configuration overrides at the end of its
    range in :data:`PARAMETER_RANGES`, the variance that end stands for, in its units). Parameters
    that cannot act in ``config`` (a stiffness variation of a constant stiffness; a contact ratio
    outside the rectangular wave) are left out."""
    mesh = config.mesh
    r = PARAMETER_RANGES
    up = 1 + r["mesh stiffness"]
    down = 1 - r["mesh stiffness"]
    runs: list[tuple[str, dict[str, Any], float]] = [
        (
            "mesh stiffness",
            {"mesh.sun_stiffness": mesh.sun_stiffness * up, "mesh.ring_stiffness": mesh.ring_stiffness * up},
            1.0,
        ),
        (  # both ends: a softer mesh brings the modes down towards the family lines
            "mesh stiffness (soft end)",
            {
                "mesh.sun_stiffness": mesh.sun_stiffness * down,
                "mesh.ring_stiffness": mesh.ring_stiffness * down,
            },
            1.0,
        ),
    ]
    damping: dict[str, Any] = {"mesh.damping_ratio": mesh.damping_ratio * r["damping"]}
    for key in ("sun_damping", "ring_damping"):
        if getattr(mesh, key) is not None:
            damping[f"mesh.{key}"] = getattr(mesh, key) * r["damping"]
    runs.append(("damping", damping, 1.0))
    if mesh.stiffness_model != "constant" and mesh.stiffness_variation > 0:
        varied = min(mesh.stiffness_variation * (1 + r["stiffness variation"]), 0.95)
        runs.append(("stiffness variation", {"mesh.stiffness_variation": varied}, 1.0))
        other = "rectangular" if mesh.stiffness_model == "sinusoidal" else "sinusoidal"
        runs.append(("stiffness wave", {"mesh.stiffness_model": other}, 1.0))
    if mesh.stiffness_model == "rectangular":
        eps = [min(crack_width_periods(config, "sun", m) + r["contact ratio"], 1.99) for m in ("sun", "ring")]
        runs.append(
            ("contact ratio", {"mesh.sun_contact_ratio": eps[0], "mesh.ring_contact_ratio": eps[1]}, 1.0)
        )
    return runs


def model_spread(base: tuple[float, float], runs: list[tuple[float, float, float]]) -> tuple[float, float]:
    """The standard deviation of log excess power (whole family, low lines) over the parameter
    ranges: ``√(Σ v_i·(log E_i/E_0)²)`` from the excess ``base`` = (E_0, E_0,low) and the runs
    (E_i, E_i,low, v_i).

    Examples
    --------
    >>> s, _ = model_spread((1.0, 1.0), [(1.21, 1.0, 1.0), (1.0, 1.0, 1.0)])
    >>> round(s, 6) == round(math.log(1.21), 6)
    True
    """
    total = low = 0.0
    for e, e_low, var in runs:
        total += var * math.log(max(e, 1e-300) / max(base[0], 1e-300)) ** 2
        low += var * math.log(max(e_low, 1e-300) / max(base[1], 1e-300)) ** 2
    return math.sqrt(total), math.sqrt(low)


def widen(value: float, noise: tuple[float, float], log_sd: float) -> tuple[float, float]:
    """The 95 % interval of ``value`` from its noise interval ``noise`` (relative low, high) and a
    model-form spread of ``log_sd`` in log: each side's log half-width and ``1.96·log_sd`` in
    quadrature. A noise interval reaching 0 (the noise alone could explain the power) keeps 0 as
    its low end.

    Examples
    --------
    >>> lo, hi = widen(1.0, (0.9, 1.1), 0.0)
    >>> round(lo, 6), round(hi, 6)
    (0.9, 1.1)
    >>> lo, hi = widen(2.0, (1.0, 1.0), 0.1)
    >>> round(hi / 2, 4) == round(math.exp(1.96 * 0.1), 4)
    True
    >>> widen(1.0, (0.0, 1.2), 0.1)[0]
    0.0

    A spread the model-form runs cannot bound (a run whose family power vanished) leaves the
    interval open above instead of overflowing:

    >>> widen(1.0, (0.9, 1.1), 480.0)[1]
    inf
    """
    m = Z95 * log_sd
    low = value * math.exp(-math.hypot(math.log(noise[0]), m)) if noise[0] > 0 else 0.0
    high = math.hypot(math.log(noise[1]), m)
    return low, value * math.exp(high) if high < 700.0 else math.inf


def line_excess(spectra, lines: np.ndarray, guard: np.ndarray, fallback_guard=None) -> np.ndarray:
    """Per channel (rows, in ``spectra``'s order) and line, lobe power − the noise expected in the
    lobe, floored at 0 (units²); where ``guard`` leaves a line too few floor bins, its floor with
    ``fallback_guard`` (:func:`epicycle.diagnosis.lines.noise_floors`)."""
    rows = []
    for f, p in spectra.values():
        fb = None if fallback_guard is None else noise_floors(f, p, lines, fallback_guard)
        rows.append(np.clip(lobe_powers(f, p, lines) - lobe_noise(f, p, lines, guard, fb), 0, None))
    return np.asarray(rows)


def noise_spread(
    analysis: LineAnalysis, location: str, model_lines: np.ndarray, low: np.ndarray, seed: int
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Relative 95 % noise intervals of a size estimated as √(excess), for the whole family and for
    its low lines ``low``: ``NOISE_DRAWS`` copies of the record made of the model's lines
    (``model_lines``, power per channel and line) as sinusoids at the family's frequencies plus
    Gaussian noise of each record channel's own noise spectrum (its local floors, which leave the
    lines out), analysed as the record is; the 2.5 % and 97.5 % quantiles of √(excess / mean), each
    widened to include 1."""
    rng = np.random.default_rng(seed)
    lines = analysis.families[location]
    rate, n = analysis.rate, analysis.n
    guard, detection = sizing_guard(analysis, location), analysis.guard()
    t = np.arange(n) / rate
    total = np.zeros(NOISE_DRAWS)
    low_total = np.zeros(NOISE_DRAWS)
    for (f, p), powers in zip(analysis.spectra.values(), model_lines, strict=True):
        phases = rng.uniform(0, 2 * math.pi, lines.size)
        clean = np.sqrt(2 * powers) @ np.cos(2 * math.pi * np.outer(lines, t) + phases[:, None])
        floor = noise_floors(f, p, f, guard, noise_floors(f, p, f, detection))
        x = clean + shaped_noise(rng, floor, n, rate, NOISE_DRAWS)
        fx, px = psd(x, rate)
        noise = lobe_noise(fx, px, lines, guard, noise_floors(fx, px, lines, detection))
        ex = np.clip(lobe_powers(fx, px, lines) - noise, 0, None)
        total += ex.sum(axis=-1)
        low_total += ex[:, low].sum(axis=-1)

    def rel(values: np.ndarray) -> tuple[float, float]:
        r = np.sqrt(values / max(float(np.mean(values)), 1e-300))
        lo, hi = np.quantile(r, [0.025, 0.975])
        return min(float(lo), 1.0), max(float(hi), 1.0)

    return rel(total), (rel(low_total) if low.any() else (1.0, 1.0))


def sizing_guard(a: LineAnalysis, location: str) -> np.ndarray:
    """The bins the sizing's noise floors leave out: the analysis's guard (family lines, mesh
    harmonics) and every line of the located defect's comb, ±3 bins: each family line continued
    at the defect frequency ``f_d`` over the band (:func:`comb_mask`), in or out of the family.

    The detection's floors guard only the family. A floor window (±40 bins) that reaches the
    defect's other lines takes some of their power for noise, and how much depends on the
    resolution: the severity fit's model runs are shorter than a long record, and on the paper
    rig their ±40 bins (±1.39 Hz at 28.8 s) reached a planet spall's next comb lines (1.39 Hz
    apart), which a 60 s record's (±0.67 Hz) do not. Its 25 µm planet spalls came out 2.3 % deep
    (noise-free records; fitted with runs as long as the record, −0.01 %).
    """
    from epicycle.diagnosis.lines import DEFECT_FREQUENCY

    f = next(iter(a.spectra.values()))[0]
    f_d = a.frequencies[DEFECT_FREQUENCY[location]]
    return a.guard() | comb_mask(f, a.families[location], f_d, a.resolution)


def comb_mask(f: np.ndarray, lines: np.ndarray, f_d: float, resolution: float) -> np.ndarray:
    """The bins of ``f`` within 3 bins (``resolution``) of a line ``x + k·f_d`` (``x`` in
    ``lines``, k any integer), in the band of ``f``. A defect's lines repeat at its frequency: a
    family (its first harmonics and the sidebands of the first mesh harmonics,
    :func:`epicycle.diagnosis.lines.phased_orders`) so continued marks the rest of its comb, and
    only that (a sequentially phased ring defect's lines are the multiples of N carrier orders,
    not every ``l·f_m ± k·f_d``).

    Examples
    --------
    >>> f = np.arange(0.0, 5.0, 0.1)
    >>> [round(float(x), 1) for x in f[comb_mask(f, np.array([2.0]), 2.0, 0.1)]]
    [1.7, 1.8, 1.9, 2.0, 2.1, 2.2, 2.3, 3.7, 3.8, 3.9, 4.0, 4.1, 4.2, 4.3]
    """
    top = f[-1] + 3 * resolution
    if lines.size == 0 or not f_d > 0:
        return np.zeros(f.size, dtype=bool)
    k = np.arange(-math.ceil(float(lines.max()) / f_d), math.ceil(top / f_d) + 1)
    marks = np.unique((lines[:, None] + k[None, :] * f_d).ravel())
    marks = marks[(marks > 0) & (marks <= top)]  # sorted
    if marks.size == 0:
        return np.zeros(f.size, dtype=bool)
    i = np.searchsorted(marks, f)
    left, right = marks[np.clip(i - 1, 0, marks.size - 1)], marks[np.clip(i, 0, marks.size - 1)]
    return np.minimum(np.abs(f - left), np.abs(right - f)) <= 3 * resolution + 1e-12


def sized_excess(a: LineAnalysis, location: str) -> np.ndarray:
    """Per channel and line of ``location``'s family, the excess power of an analysis
    (:func:`epicycle.diagnosis.analysis.analyse`) with the sizing's floors
    (:func:`sizing_guard`; a line they leave too few bins keeps the detection's floor): what the
    severity fit matches, on the record and on its model runs."""
    return line_excess(a.spectra, a.families[location], sizing_guard(a, location), a.guard())


def assess(
    analysis: LineAnalysis,
    location: str,
    config,
    depth: float,
    loss: float | None,
    runs: dict[str, tuple[float, LineAnalysis]],
    varied: Sequence[LineAnalysis],
    seed: int,
    ceiling: float,
    nominal_depth: float | None = None,
) -> SeverityEstimate:
    """The intervals of a fitted equivalent spall ``depth`` (and crack ``loss``), and the TE area.

    ``runs`` holds the fits' last model runs (size, analysis) under "spall" and "crack" (the
    crack's a run of the same kind as ``varied``'s); ``varied`` the analyses of the model with the
    spall at ``nominal_depth`` (where the severity fit put them; ``depth`` when not given), first as
    configured (the nominal run the others are compared with), then with each of
    :func:`perturbations` applied, in that order. The depth's interval combines the noise
    (:func:`noise_spread`) and the parameters (:func:`model_spread`, the depth ∝ √power) by
    :func:`widen`; the crack's loss gets the
    same relative interval (capped at ``ceiling``). The TE area comes from the family's *low lines*
    (below half the mesh frequency): a short pulse train puts power ∝ area² on its low harmonics
    whatever its shape, so ``A = A_spall·√(measured / model)`` over those lines, with the fit's
    last spall run. Its interval spans that, the equivalent spall's own area (right if the defect has
    the reference shape) and the low-line estimate from the fitted crack's run (a pulse of another
    width and cause, its power brought to the fit's runs by the nominal run's ratio to them),
    widened by the low lines' noise and parameter spreads.
    """
    lines = analysis.families[location]
    low = lines < 0.5 * analysis.frequencies["mesh"]
    d1, a1 = runs["spall"]
    at_d1 = sized_excess(a1, location)
    model_lines = at_d1 * (depth / d1) ** 2
    noise, noise_low = noise_spread(analysis, location, model_lines, low, seed)
    measured_low = float(sized_excess(analysis, location)[:, low].sum())
    nominal = sized_excess(varied[0], location)
    base = (float(nominal.sum()), float(nominal[:, low].sum()))
    sens: dict[str, float] = {}
    ends: dict[str, tuple[float, float, float]] = {}  # per parameter, the end that changes most
    for (name, _, var), run in zip(perturbations(config), varied[1:], strict=True):
        ex = sized_excess(run, location)
        sens[name] = math.log(max(float(ex.sum()), 1e-300) / max(base[0], 1e-300))
        key = name.split(" (")[0]
        if key not in ends or abs(sens[name]) > abs(
            math.log(max(ends[key][0], 1e-300) / max(base[0], 1e-300))
        ):
            ends[key] = (float(ex.sum()), float(ex[:, low].sum()), var)
    sd, sd_low = model_spread(base, list(ends.values()))
    fit = 2 * FIT_TOLERANCE / Z95  # in log power, as sd
    sd, sd_low = math.hypot(sd, fit), math.hypot(sd_low, fit)
    interval = widen(depth, noise, sd / 2)
    crack = None
    if loss is not None:
        crack = (loss, loss * interval[0] / depth, min(loss * interval[1] / depth, ceiling))
    pitch = base_pitch(config)
    z = _teeth(config, location)
    mesh = "ring" if location == "ring" else "sun"
    reference = spall_area(depth, REFERENCE_WIDTH_DEG / 360 * z, pitch)
    areas = [reference]
    if measured_low > 0 and at_d1[:, low].sum() > 0:
        ratio = math.sqrt(measured_low / at_d1[:, low].sum())
        areas = [spall_area(d1, REFERENCE_WIDTH_DEG / 360 * z, pitch) * ratio, reference]
        if loss is not None and loss < ceiling and "crack" in runs and nominal[:, low].sum() > 0:
            l1, a_c = runs["crack"]
            # the crack's run is of the nominal run's kind: its low-line power times the fit
            # run's over the nominal's (both at the nominal run's depth, ∝ depth² on those lines)
            at_nominal = depth if nominal_depth is None else nominal_depth
            to_fit = at_d1[:, low].sum() * (at_nominal / d1) ** 2 / float(nominal[:, low].sum())
            c_low = float(sized_excess(a_c, location)[:, low].sum()) * to_fit
            if c_low > 0:
                first = crack_area(
                    l1,
                    static_mesh_deflection(config, mesh),
                    crack_width_periods(config, location, mesh),
                    pitch,
                )
                areas.append(first * math.sqrt(measured_low / c_low))
    lo = widen(min(areas), noise_low, sd_low / 2)[0]
    hi = widen(max(areas), noise_low, sd_low / 2)[1]
    return SeverityEstimate(
        depth=depth,
        interval=interval,
        noise_interval=(depth * noise[0], depth * noise[1]),
        crack=crack,
        te_area=areas[0],
        te_area_interval=(lo, hi),
        sensitivities=sens,
    )
