"""Shared fixtures: configurations built from plain dictionaries, warnings policy."""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest

from epicycle.config import Config, load_preset, validate_config
from epicycle.errors import GeometryWarning

# A consistent, unshifted textbook set: 21/39/99 teeth (concentric, (21+99)/3 = 40).
BASE = {
    "name": "test-set",
    "gear_set": {
        "sun_teeth": 21,
        "planet_teeth": 39,
        "ring_teeth": 99,
        "n_planets": 3,
        "module": 0.004,
        "pressure_angle_deg": 20.0,
        "planet_mass": 1.2,
        "sun_inertia": 0.02,
        "planet_inertia": 0.05,
        "carrier_inertia": 0.5,
    },
    "mesh": {"sun_stiffness": 3e8, "ring_stiffness": 4e8, "damping_ratio": 0.05},
    "motor": {
        "kind": "dc_motor",
        "resistance": 0.5,
        "inductance": 2e-3,
        "torque_constant": 0.8,
        "back_emf_constant": 0.8,
        "friction": 1e-3,
    },
    "generator": {
        "back_emf_constant": 20.0,
        "load_resistance": 8.0,
        "armature_resistance": 0.5,
        "inductance": 5e-3,
        "friction": 2e-3,
    },
    "controller": {"enabled": True, "set_point": 100.0, "kp": 2.0, "ki": 20.0},
    "solver": {"initial_state": "operating_point"},
}


def make_config(**sections) -> Config:
    """BASE with sections updated key by key, e.g. make_config(mesh={"backlash": 1e-5})."""
    data = copy.deepcopy(BASE)
    for name, values in sections.items():
        if isinstance(values, dict) and isinstance(data.get(name), dict):
            data[name].update(values)
        else:
            data[name] = values
    return validate_config(data)


@pytest.fixture
def paper():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        return load_preset("paper")


@pytest.fixture
def paper_literal():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        return load_preset("paper-literal")


def noisy(res, rng, channels=("motor_current", "generator_current"), snr=20.0, angle=False):
    """A Recording of ``res``'s channels with white noise at ``snr`` dB relative to each channel's
    AC RMS; with ``angle`` it carries the carrier angle (a tacho)."""
    from epicycle.io import Recording

    out = {
        k: res[k] + rng.normal(scale=np.std(res[k]) / 10 ** (snr / 20), size=res[k].size) for k in channels
    }
    return Recording("test", res.fs, out, res["carrier_angle"] if angle else None)
