"""Signal analysis against signals with exactly known content."""

from __future__ import annotations

import math

import numpy as np
import pytest

from epicycle.signal import (
    amplitude_at,
    band_power,
    psd,
    ripple,
    sideband_family,
    thd,
    thd_given,
)

MATLAB_DBC = 10 * math.log10((0.01**2 + 0.005**2) / 2**2)  # −45.05 dBc, the documentation's check


def _matlab_example(fs=1000.0, n=1000, f0=100.0, dc=0.0):
    t = np.arange(n) / fs
    return (
        dc
        + 2 * np.cos(2 * np.pi * f0 * t)
        + 0.01 * np.cos(2 * np.pi * 2 * f0 * t)
        + 0.005 * np.cos(2 * np.pi * 3 * f0 * t)
    )


def test_matlab_documentation_example():
    r = thd(_matlab_example(), 1000.0)
    assert r.dbc == pytest.approx(MATLAB_DBC, abs=1e-3)
    assert round(r.dbc, 2) == -45.05
    assert r.percent == pytest.approx(100 * 10 ** (MATLAB_DBC / 20), rel=1e-4)
    assert r.fundamental_hz == pytest.approx(100.0, abs=1e-6)
    assert r.frequencies[:3] == pytest.approx([100, 200, 300], abs=1e-6)
    assert r.powers[:3] == pytest.approx([2.0, 5e-5, 1.25e-5], rel=1e-4)  # A²/2
    assert "MATLAB thd()" in r.convention and "6 tones" in r.convention


@pytest.mark.parametrize("f0", [100.37, 61.9, 123.456])
def test_non_integer_periods(f0):
    r = thd(_matlab_example(f0=f0, n=2000), 1000.0)
    assert r.dbc == pytest.approx(MATLAB_DBC, abs=0.02)
    assert r.fundamental_hz == pytest.approx(f0, abs=0.01)


def test_dc_offset_is_excluded():
    r = thd(_matlab_example(dc=25.0), 1000.0)
    assert r.dbc == pytest.approx(MATLAB_DBC, abs=1e-3)
    assert r.dc_power == pytest.approx(625.0, rel=1e-3)
    # counting DC as distortion (an RMS meter's convention) is a different number entirely
    with_dc = thd_given(_matlab_example(dc=25.0), 1000.0, 100.0, dc="include")
    assert with_dc.percent == pytest.approx(100 * math.sqrt((625 + 6.25e-5) / 2.0), rel=1e-3)


def test_harmonics_above_nyquist_are_omitted_unless_aliased():
    fs, f0 = 500.0, 110.0
    t = np.arange(5000) / fs
    # 330 Hz (3rd harmonic) lies above Nyquist: sampled, it appears at 170 Hz
    x = np.cos(2 * np.pi * f0 * t) + 0.02 * np.cos(2 * np.pi * 220 * t) + 0.05 * np.cos(2 * np.pi * 330 * t)
    omitted = thd(x, fs)
    assert 10 ** (omitted.dbc / 10) == pytest.approx(0.02**2, rel=1e-3)
    assert np.isnan(omitted.frequencies[2])
    folded = thd(x, fs, aliased=True)
    assert 10 ** (folded.dbc / 10) == pytest.approx(0.02**2 + 0.05**2, rel=1e-3)
    assert folded.frequencies[2] == pytest.approx(170.0, abs=0.01)


def test_noise_leaves_the_estimate_close():
    rng = np.random.default_rng(4)
    x = _matlab_example(n=10000, fs=10000.0) + 1e-4 * rng.normal(size=10000)
    assert thd(x, 10000.0).dbc == pytest.approx(MATLAB_DBC, abs=0.1)


def test_default_estimator_ceiling_is_sqrt5():
    t = np.arange(4000) / 4000.0
    # the fundamental is the largest tone; five harmonics just below it approach the ceiling
    near = np.cos(2 * np.pi * 40 * t) + sum(0.999 * np.cos(2 * np.pi * 40 * h * t) for h in range(2, 7))
    assert thd(near, 4000.0).percent == pytest.approx(99.9 * math.sqrt(5), rel=1e-4)
    # a larger "harmonic" becomes the fundamental: the ceiling holds whatever the labels
    swapped = 0.5 * np.cos(2 * np.pi * 40 * t) + np.cos(2 * np.pi * 80 * t)
    assert thd(swapped, 4000.0).fundamental_hz == pytest.approx(80.0)
    rng = np.random.default_rng(2)
    for _ in range(20):
        amps = rng.uniform(0.01, 1.0, size=6)
        x = sum(a * np.cos(2 * np.pi * 40 * h * t + rng.uniform(0, 6.3)) for h, a in enumerate(amps, 1))
        assert thd(x, 4000.0).percent <= 100 * math.sqrt(5) * (1 + 1e-6)


def test_given_fundamental_and_rms_methods():
    t = np.arange(3000) / 1000.0
    x = (
        1.0 * np.cos(2 * np.pi * 50 * t)
        + 0.3 * np.cos(2 * np.pi * 100 * t)
        + 0.1 * np.cos(2 * np.pi * 77 * t)
    )
    h = thd_given(x, 1000.0, 50.0)
    assert h.percent == pytest.approx(30.0, rel=1e-3)  # only the harmonic counts
    r = thd_given(x, 1000.0, 50.0, method="rms")
    assert r.percent == pytest.approx(100 * math.sqrt(0.3**2 + 0.1**2), rel=1e-3)  # inter-harmonic too
    with pytest.raises(ValueError, match="fundamental_hz"):
        thd_given(x, 1000.0, 700.0)


def test_amplitude_at_handles_leakage():
    fs = 1000.0
    t = np.arange(3000) / fs
    for f0 in (40.0, 40.1667, 40.3333):  # on a bin, a third and two thirds between bins
        x = 0.7 * np.cos(2 * np.pi * f0 * t + 0.3)
        assert amplitude_at(x, fs, f0) == pytest.approx(0.7, rel=2e-3)


def test_psd_welch_and_band_power_obey_parseval():
    rng = np.random.default_rng(5)
    x = rng.normal(scale=2.0, size=2**14)
    f, p = psd(x, 200.0, method="welch", nperseg=1024)
    assert np.sum(p) * (f[1] - f[0]) == pytest.approx(4.0, rel=0.05)
    assert band_power(x, 200.0, 0.0, 100.0, window="boxcar") == pytest.approx(np.var(x), rel=1e-9)


def test_sideband_family_of_a_phase_modulated_carrier():
    from scipy.special import jv

    fs, fc, fm, beta = 2000.0, 200.0, 9.0, 0.4
    t = np.arange(int(20 * fs)) / fs
    x = np.cos(2 * np.pi * fc * t + beta * np.sin(2 * np.pi * fm * t))
    fam = sideband_family(x, fs, fc, fm, harmonics=(1,), n_orders=2)
    expected = [abs(jv(k, beta)) for k in (-2, -1, 0, 1, 2)]  # Bessel amplitudes
    assert fam.amplitudes[0] == pytest.approx(expected, rel=5e-3)
    assert fam.frequencies[0].tolist() == [182.0, 191.0, 200.0, 209.0, 218.0]


def test_ripple_metrics():
    rng = np.random.default_rng(6)
    g = ripple(5.0 + rng.normal(size=200000))
    assert g.kurtosis == pytest.approx(3.0, abs=0.05)
    assert g.ripple_ratio == pytest.approx(0.2, rel=0.01)
    square = ripple(np.where(np.arange(1000) % 100 < 50, 1.0, -1.0) + 3)
    assert square.kurtosis == pytest.approx(1.0) and square.crest_factor == pytest.approx(1.0)


def test_invalid_signals_are_rejected():
    with pytest.raises(ValueError, match="NaN"):
        thd(np.array([1.0, np.nan] * 10), 10.0)
    with pytest.raises(ValueError, match="1-D"):
        ripple(np.ones(3))
