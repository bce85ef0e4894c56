"""Bad input to a turbine's compliant high-speed shaft (issue 13, ``drivetrain.hss_stiffness``,
``hss_damping``): the error contract (tests/bad_input.py::refused), the field named."""

from __future__ import annotations

import pytest
from bad_input import refused

from epicycle.config import load_preset
from epicycle.errors import ConfigError

RUN = ["simulate", "--preset", "nrel-5mw-turbine", "--duration", "0.05", "--fs", "100"]


@pytest.mark.parametrize(
    ("settings", "needle"),
    [
        (["drivetrain.hss_stiffness=0"], "drivetrain.hss_stiffness"),
        (["drivetrain.hss_stiffness=-1e7"], "drivetrain.hss_stiffness"),
        (["drivetrain.hss_stiffness=stiff"], "drivetrain.hss_stiffness"),
        (["drivetrain.hss_stiffness=1e7", "drivetrain.hss_damping=-5"], "drivetrain.hss_damping"),
        (["drivetrain.hss_damping=100"], "drivetrain.hss_damping"),  # a damper without its shaft
        (["drivetrain.hss_stiffness=1e7", "drivetrain.generator_inertia=0"], "drivetrain.generator_inertia"),
    ],
)
def test_bad_high_speed_shaft_settings_are_refused(capsys, tmp_path, settings, needle):
    args = [*RUN]
    for setting in settings:
        args += ["--set", setting]
    refused(capsys, tmp_path, args, needle)


def test_the_library_names_the_field():
    with pytest.raises(ConfigError, match="hss_stiffness") as err:
        load_preset("nrel-5mw-turbine", {"drivetrain.hss_stiffness": 0.0})
    assert "drivetrain.hss_stiffness" in str(err.value) or err.value.parameter == "drivetrain.hss_stiffness"
