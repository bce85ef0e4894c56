"""White noise on a PMSG's three phase currents at a stated signal-to-noise ratio, with the two
references an SNR of a stator record can mean (:data:`SNR_REFERENCES`):

* ``"ripple"`` — **the convention of the DC-current records** (``benchmarks/bench_diagnosis.py``,
  the detectability study, :func:`epicycle.diagnosis.swing.ripple_rms`): the noise is referred to
  the *ripple* of the current, the part the drivetrain modulates, not to its operating level. For
  a DC machine the level is the DC current; for the stator currents it is the 50–60 Hz
  fundamental, which in the rotor (dq) frame is the slowly varying ``i_d, i_q``. So the currents
  are taken to the rotor frame (amplitude-invariant Park transform with the electrical angle
  ``θ_e``: ``i_d + j·i_q = ⅔·(i_a + a·i_b + a²·i_c)·e^{−jθ_e}``), their slow part below the
  tracking cut removed as :func:`~epicycle.diagnosis.swing.ripple_rms` does, and the ripple's RMS
  ``R = √(r_d² + r_q²)`` is the reference: the noise on *each* rotor-frame axis has the power
  ``R²·10^(−SNR/10)``. With ``i_d`` held at 0 (``generator.id_strategy = "zero"``) ``R`` is the
  ripple of ``i_q``, the torque current, and ``i_q`` gets exactly the noise a DC generator current
  of that ripple gets at that SNR. Without the electrical angle (a record has only the currents)
  ``R`` is the ripple of the space vector's magnitude ``|i|`` (= ``|i_d + j·i_q|``; equal to the
  above when ``i_d`` is held at 0). The cut is the diagnosis's tracking bandwidth
  (:func:`epicycle.diagnosis.angle.tracking_hz`) at the record's mean carrier speed, read from the
  currents' mean electrical frequency.
* ``"phase"`` — the noise on each phase ``SNR`` dB below that phase current's own power (its
  mean square, the fundamental included): :func:`epicycle.diagnosis.stator.phase_current_noise`.

White Gaussian noise of standard deviation ``σ`` on each phase, independent between phases, is
noise of ``√(2/3)·σ`` on each rotor-frame axis (``(4 + 1 + 1)/9·σ²`` on ``i_α``, ``2/3·σ²`` on
``i_β``, isotropic, so in any rotating frame), so the ripple reference puts
``σ = R·10^(−SNR/20)/√(2/3)`` on each phase. :func:`snr_reference_ratio_db` is the difference of
the two references: a ripple SNR ``s`` puts on the phases the noise of a phase SNR
``s + ratio``. On the turbulent 60 s ``nrel-5mw-turbine`` records (TI 0.1) the ratio is 46–56 dB
(``benchmarks/bench_stator.py`` prints it per record): 20 dB referred to the ripple is 66–76 dB
referred to the phase power. The ripple there is the converter following ROSCO's torque demand
through the turbulence; the gears' own modulation of the currents is in their *phase* (the
electrical angle), which the rotor frame takes out. Behind a constant demand the rotor-frame
current has no ripple at all, and the ripple reference is refused (:func:`stator_current_noise`).
"""

from __future__ import annotations

import math

import numpy as np

from epicycle.errors import ConfigError, DataError

SNR_REFERENCES = ("ripple", "phase")
DQ_PER_PHASE = math.sqrt(2.0 / 3.0)  # a rotor-frame axis's noise σ over each phase's (amplitude-invariant)


def _park(phases: dict[str, np.ndarray]) -> np.ndarray:
    from epicycle.diagnosis.stator import STATOR_PHASES, park_vector

    return park_vector(*(np.asarray(phases[k], dtype=float) for k in STATOR_PHASES))


def mean_electrical_hz(phases: dict[str, np.ndarray], fs: float) -> float:
    """The mean electrical frequency (Hz) of three phase currents sampled at ``fs``: the turns of
    their space vector over the record."""
    phase = np.unwrap(np.angle(_park(phases)))
    return float((phase[-1] - phase[0]) / (2 * math.pi) * fs / max(phase.size - 1, 1))


def ripple_cut_hz(phases: dict[str, np.ndarray], fs: float, config) -> float:
    """The cut below which a stator current's variation is its operating point, Hz: the
    diagnosis's tracking bandwidth at the record's mean carrier speed (from the currents'
    electrical frequency and ``config``'s pole pairs and gear ratios)."""
    from epicycle.diagnosis.angle import tracking_hz
    from epicycle.diagnosis.stator import electrical_turns_per_carrier_turn

    return tracking_hz(config, mean_electrical_hz(phases, fs) / electrical_turns_per_carrier_turn(config))


def dq_ripple_rms(
    phases: dict[str, np.ndarray], fs: float, cut_hz: float, electrical_angle: np.ndarray | None = None
) -> float:
    """The ripple RMS ``R`` of the current in the rotor frame above ``cut_hz`` (A; module text):
    ``√(r_d² + r_q²)`` of ``i_d, i_q`` from ``electrical_angle`` (rad), or without it the ripple
    of the space vector's magnitude.

    Examples
    --------
    >>> t = np.arange(40_000) / 2000.0
    >>> theta = 2 * np.pi * 58.7 * t
    >>> amp = 1500.0 + 3.0 * np.sin(2 * np.pi * 5.0 * t)  # i_q = 1500 A with a 3 A, 5 Hz ripple
    >>> i = {f"stator_current_{k}": amp * np.cos(theta - n * 2 * np.pi / 3) for n, k in enumerate("abc")}
    >>> round(float(dq_ripple_rms(i, 2000.0, 0.2) / (3.0 / np.sqrt(2))), 2)
    1.0
    """
    from epicycle.diagnosis.swing import ripple_rms

    vector = _park(phases)
    if electrical_angle is None:
        return ripple_rms(np.abs(vector), fs, cut_hz)
    dq = vector * np.exp(-1j * np.asarray(electrical_angle, dtype=float))
    return math.hypot(ripple_rms(dq.real, fs, cut_hz), ripple_rms(dq.imag, fs, cut_hz))


def phase_power(phases: dict[str, np.ndarray]) -> float:
    """The phase currents' mean power (mean square, A², averaged over the three phases)."""
    return float(np.mean([np.mean(np.square(x)) for x in phases.values()]))


def snr_reference_ratio_db(
    phases: dict[str, np.ndarray], fs: float, cut_hz: float, electrical_angle: np.ndarray | None = None
) -> float:
    """How many dB the phase reference lies above the ripple reference: the per-phase noise of a
    ripple SNR ``s`` is that of a phase SNR ``s + ratio`` (``10·log10(⅔·P/R²)``, ``P`` the
    phases' mean power, ``R`` :func:`dq_ripple_rms`)."""
    ripple = dq_ripple_rms(phases, fs, cut_hz, electrical_angle)
    return float(10 * math.log10(DQ_PER_PHASE**2 * phase_power(phases) / max(ripple, 1e-300) ** 2))


def stator_current_noise(
    phases: dict[str, np.ndarray],
    fs: float,
    snr_db: float,
    rng: np.random.Generator,
    config,
    *,
    reference: str = "ripple",
    electrical_angle: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The three phase currents ``phases`` (sampled at ``fs``) with independent white Gaussian
    noise on each, at ``snr_db`` below the ``reference`` (``"ripple"`` or ``"phase"``: module
    text). ``config`` (the PMSG's pole pairs and gear ratios) sets the ripple's cut.

    Raises
    ------
    ConfigError
        For a reference other than :data:`SNR_REFERENCES`.
    DataError
        With the ripple reference, when the rotor-frame current has no ripple (below 1e-9 of its
        mean magnitude: a converter holding a constant demand, as ``nrel-5mw-pmsg`` at constant
        speed, 1e-10 A on 1500 A): the reference would put no noise on the record.

    Examples
    --------
    >>> from epicycle.config import load_preset
    >>> t = np.arange(120_000) / 2000.0
    >>> theta = 2 * np.pi * 58.7 * t
    >>> amp = 1500.0 + 3.0 * np.sin(2 * np.pi * 5.0 * t)
    >>> i = {f"stator_current_{k}": amp * np.cos(theta - n * 2 * np.pi / 3) for n, k in enumerate("abc")}
    >>> noisy = stator_current_noise(i, 2000.0, 20.0, np.random.default_rng(0), load_preset("nrel-5mw-pmsg"))
    >>> sigma = np.std(noisy["stator_current_a"] - i["stator_current_a"])
    >>> round(float(sigma * np.sqrt(2 / 3) / (0.1 * 3.0 / np.sqrt(2))), 2)  # dq noise 20 dB under the ripple
    1.0
    """
    from epicycle.diagnosis.stator import phase_current_noise

    if reference not in SNR_REFERENCES:
        raise ConfigError(
            f"the SNR reference is one of {', '.join(SNR_REFERENCES)} (got {reference!r})",
            parameter="reference",
        )
    if reference == "phase":
        return phase_current_noise(phases, snr_db, rng)
    ripple = dq_ripple_rms(phases, fs, ripple_cut_hz(phases, fs, config), electrical_angle)
    level = float(np.mean(np.abs(_park(phases))))
    if not ripple > 1e-9 * level:
        raise DataError(
            f"the current in the rotor frame has no ripple above the tracking cut ({ripple:.3g} A on "
            f"{level:.4g} A): an SNR referred to it is no noise; use the phase reference",
            parameter="reference",
        )
    sigma = ripple * 10 ** (-snr_db / 20) / DQ_PER_PHASE
    return {k: np.asarray(x, float) + rng.normal(scale=sigma, size=np.size(x)) for k, x in phases.items()}
