"""Diagnosis from machine currents: detect a gear defect, locate it, estimate its size, and
name the planet (from the currents' mesh phase or a ring transducer's vibration).

Method (every step is a stated convention):

1. **Operating point** (:mod:`~epicycle.diagnosis.speed`). The carrier frequency ``f_c`` comes from
   a carrier angle when the record has one (least-squares slope), else from the strongest mesh line
   of the currents within ±20 % of the nominal: the lowest mesh harmonic that reaches the
   rotational response (``l·Z_s ≡ 0 mod N``). Then the record is checked against the
   configuration (:mod:`~epicycle.diagnosis.applicability`: sample rate, speed, mesh line, current
   levels); a record that does not fit is returned as ``status = "not applicable"``, undiagnosed.
2. **Families** (:mod:`~epicycle.diagnosis.lines`). For each location (sun, planet, ring) the lines
   ``k·f_d`` (k = 1…4) and the sidebands ``l·f_m + k·f_d`` (l = 1, 2; k = ±1…±3), where f_d is the
   location's defect frequency (physics-notes §6). Lines within 2.5 frequency bins of a mesh
   harmonic, of a line of another location, or of a line the healthy baseline already carries are
   dropped: they cannot tell the locations apart.
3. **Statistic.** Each line's power (leakage-corrected: the ±2-bin Hann lobe,
   :func:`epicycle.signal.amplitude_at` convention) is divided by the noise expected in the lobe
   from the local noise floor (the *mean* of the power spectral density over ±40 bins, the guarded
   bins — every family line and mesh harmonic ±3 bins — left out), and summed over the family and
   the current channels: ``T_L``.
4. **Threshold** (:mod:`~epicycle.diagnosis.thresholds`). ``T_L`` under "no defect" is simulated:
   the same analysis on white Gaussian noise of the record's length, ``realizations`` times; the
   threshold is the (1 − α/3) quantile of a gamma distribution fitted to those values (moments),
   per location (Bonferroni over the three locations), so the stated false-alarm rate α holds for
   the decision "some location exceeds" (checked on fresh healthy records by a test).
5. **Location.** Detection uses each location's whole family; the location is the largest ratio
   of statistic to threshold over the location's *own* lines, those no other location's impact
   comb reaches (:func:`~epicycle.diagnosis.lines.exclusive_lines`), with thresholds from the same
   Monte Carlo. Which planet (:mod:`~epicycle.diagnosis.planets`): reported only when identifiable.
   The currents see the planets through the same shafts and tell them apart only by the mesh phase
   of their impacts (needs a carrier angle, and planets whose meshes are not in phase:
   :mod:`~epicycle.diagnosis.planet_phase`); a ``vibration`` channel from a
   transducer on the ring, with a carrier angle, tells them apart by position (McFadden's windowed
   averages, weighted medians over the turns). Otherwise the report says why it cannot tell.
6. **Severity** (:mod:`~epicycle.diagnosis.severity`). A model-based inverse (in the spirit of Park
   et al. 2016): the configured model at the estimated speed is simulated with an equivalent spall
   on the located gear; the spall depth is scaled until the simulated family's excess line power
   matches the measured one (``P ∝ depth²`` for small defects, then the secant slope in log-log),
   and an interval follows from the noise's spread of the measured excess power. The same fit with
   an equivalent root crack gives its stiffness loss (``crack_equivalent``): the family power alone
   does not tell a spall from a crack.

:func:`diagnose` runs all six steps and returns a :class:`DiagnosisResult`; :func:`analyse` runs
steps 1–4 on one record (a :class:`LineAnalysis`); :func:`detectability` is the ROC/AUC study of
the current indicators (:class:`DetectabilityResult`).
"""

from epicycle.diagnosis.analysis import LineAnalysis, analyse
from epicycle.diagnosis.core import diagnose
from epicycle.diagnosis.detectability import DetectabilityResult, detectability
from epicycle.diagnosis.result import DiagnosisResult
from epicycle.diagnosis.settings import DiagnosisSettings
from epicycle.diagnosis.speed import estimate_carrier_hz

__all__ = [
    "DetectabilityResult",
    "DiagnosisResult",
    "DiagnosisSettings",
    "LineAnalysis",
    "analyse",
    "detectability",
    "diagnose",
    "estimate_carrier_hz",
]
