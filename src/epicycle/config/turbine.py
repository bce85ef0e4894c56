"""The wind turbine around the gearbox: ``[rotor]``, ``[wind]``, ``[drivetrain]`` and
``[turbine_controller]``.

A configuration with a ``[rotor]`` section is a turbine: the rotor (its inertia on a torsional
spring-damper low-speed shaft) drives the planet carrier with the aerodynamic torque
``Q = ½·ρ·π·R³·Cq(λ, β)·v²`` of the rotor-effective wind ``v``; a discrete controller (ROSCO's
compiled ``libdiscon``, or fixed demands) sets the generator torque demand and the blade pitch
between integration chunks. Every unset turbine value (``None``) is read from the turbine's own
files (:mod:`epicycle.io.turbine`: the ElastoDyn deck, ``DISCON.IN``, the Cp/Ct/Cq table).

The rest of the gearbox is a ratio (``generator.gear_ratio``). The high-speed shaft is rigid by
default (``drivetrain.hss_stiffness = None``: the generator's inertia cast through the ratio onto the
stage's output member, the model of every run before it existed, unchanged bit for bit); a
stiffness (N·m/rad on the generator shaft) makes the generator rotor its own degree of freedom on a
spring-damper ``T_hss = k_h·(G·θ_out − θ_g) + c_h·(G·ω_out − ω_g)``
(:mod:`epicycle.dynamics.drivetrain`). The NREL 5 MW ElastoDyn deck has no high-speed-shaft
compliance (its ``DTTorSpr`` is the whole drivetrain's, cast to the low-speed shaft), so the
presets keep it rigid; docs/wind-turbine.md gives a worked value, labelled an assumption.

Examples
--------
>>> RotorConfig(modulation_3p=0.02).modulation_3p
0.02
>>> WindConfig(mean_speed=8.0, file="wind.csv")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
pydantic_core._pydantic_core.ValidationError: 1 validation error for WindConfig
...
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from epicycle.config.sections import NonNegative, Positive, Section


class RotorConfig(Section):
    """The rotor and its aerodynamics, from an OpenFAST/ROSCO case folder."""

    deck: str | None = Field(
        default=None,
        description="folder with the ElastoDyn deck, DISCON.IN and the Cp/Ct/Cq table; "
        "'rosco:CASE' for a case the rosco package ships; default ROSCO's NREL-5MW",
    )
    radius: Positive | None = Field(
        default=None, description="rotor (tip) radius R, m; default ElastoDyn TipRad"
    )
    table_file: str | None = Field(
        default=None, description="Cp/Ct/Cq table (ROSCO format); default DISCON.IN's PerfFileName"
    )
    hub_height: Positive | None = Field(
        default=None, description="m; default TowerHt + Twr2Shft + OverHang·sin(ShftTilt) of the deck"
    )
    air_density: Positive | None = Field(default=None, description="ρ, kg/m³; default DISCON.IN WE_RhoAir")
    modulation_3p: Annotated[float, Field(ge=0, lt=0.5)] = Field(
        default=0.0,
        description="relative amplitude a of a 3P aerodynamic-torque modulation Q·(1 + a·cos 3θ_rotor) "
        "(tower shadow and shear, stated as a parameter); 0 = none",
    )


class WindConfig(Section):
    """The wind at the rotor: steady, turbulent (IEC 61400-1 Kaimal, pyconturb) or a file."""

    mean_speed: Positive | None = Field(default=None, description="mean hub-height wind speed, m/s")
    turbulence_intensity: Annotated[float, Field(ge=0, lt=1)] = Field(
        default=0.0, description="longitudinal σ_u / mean_speed at a point; 0 = steady wind"
    )
    seed: Annotated[int, Field(ge=0)] = Field(default=0, description="seed of the turbulence")
    file: str | None = Field(
        default=None,
        description="a rotor-effective wind series instead: CSV/Parquet with columns time (s) and "
        "wind_speed (m/s), or an OpenFAST output (.out/.outb: Time, Wind1VelX)",
    )
    grid_points: Annotated[int, Field(ge=2, le=15)] = Field(
        default=5, description="turbulence grid points per side over the rotor disk (n × n)"
    )
    time_step: Annotated[float, Field(gt=0, le=1)] = Field(
        default=0.1, description="sample interval of the generated turbulence, s"
    )

    @model_validator(mode="after")
    def _check(self) -> WindConfig:
        if self.file is not None and self.mean_speed is not None:
            raise ValueError("give either wind.mean_speed or wind.file, not both")
        if self.file is None and self.mean_speed is None:
            raise ValueError("wind needs mean_speed (m/s) or file (a wind series)")
        if self.file is not None and self.turbulence_intensity > 0:
            raise ValueError("wind.turbulence_intensity applies to generated wind, not to wind.file")
        return self


class DrivetrainConfig(Section):
    """Rotor inertia, the compliant low-speed shaft and the generator side."""

    rotor_inertia: Positive | None = Field(
        default=None, description="blades and hub, kg·m²; default DISCON WE_Jtot − ElastoDyn GenIner·GBRatio²"
    )
    shaft_stiffness: Positive | None = Field(
        default=None, description="low-speed shaft, N·m/rad; default ElastoDyn DTTorSpr"
    )
    shaft_damping: NonNegative | None = Field(
        default=None, description="low-speed shaft, N·m·s/rad; default ElastoDyn DTTorDmp"
    )
    generator_inertia: NonNegative | None = Field(
        default=None,
        description="on the generator shaft, kg·m², cast to the output member through generator.gear_ratio; "
        "default ElastoDyn GenIner",
    )
    gearbox_inertia: NonNegative = Field(
        default=0.0,
        description="the gearbox's stages after the planetary one (shafts and wheels), kg·m² referred to "
        "the generator shaft, cast to the stage's output member through generator.gear_ratio, on the "
        "stage's side of a compliant high-speed shaft; 0 = the NREL 5 MW deck, which has no such term",
    )
    hss_stiffness: Positive | None = Field(
        default=None,
        description="high-speed shaft (stage output to generator), N·m/rad on the generator shaft; "
        "None = rigid (the generator's inertia on the stage's output member, as the NREL 5 MW deck)",
    )
    hss_damping: NonNegative = Field(
        default=0.0,
        description="high-speed shaft damping, N·m·s/rad on the generator shaft (with hss_stiffness)",
    )
    ideal_generator: bool = Field(
        default=True,
        description="the generator torque equals the demand (an ideal torque-following generator "
        "and converter: no electrical dynamics, no losses)",
    )


class TurbineControllerConfig(Section):
    """The discrete turbine controller: generator torque demand and blade pitch."""

    kind: Literal["rosco", "fixed", "file"] = Field(
        default="rosco",
        description="'rosco': the compiled ROSCO controller; 'fixed': constant demands; 'file': the "
        "generator torque and pitch of an OpenFAST output file replayed (turbine_controller.file)",
    )
    file: str | None = Field(
        default=None,
        description="'file': an OpenFAST output (.out/.outb, read with openfast-io) whose GenTq (kN·m) "
        "and BldPitch1 (°) are the demands, held per time_step; RotSpeed (rpm) at its start the "
        "initial rotor speed",
    )
    discon_file: str | None = Field(
        default=None, description="ROSCO parameter file; default the deck's DISCON.IN"
    )
    time_step: Annotated[float, Field(gt=0, le=1)] = Field(
        default=0.01, description="controller period, s (the demands are held between calls)"
    )
    generator_torque: NonNegative = Field(default=0.0, description="'fixed': generator torque demand, N·m")
    pitch_deg: Annotated[float, Field(ge=-10, le=90)] = Field(
        default=0.0, description="'fixed': blade pitch, °"
    )
    initial_rotor_speed: Positive | None = Field(
        default=None, description="rad/s; default the controller's steady state at the first wind speed"
    )

    @model_validator(mode="after")
    def _check(self) -> TurbineControllerConfig:
        if self.kind == "file" and self.file is None:
            raise ValueError("turbine_controller.kind = 'file' needs turbine_controller.file (a .out/.outb)")
        if self.file is not None and self.kind != "file":
            raise ValueError("turbine_controller.file is replayed by kind = 'file' only")
        return self


def turbine_violation(config) -> str | None:
    """The first rule a configuration with turbine sections breaks (one line), or None."""
    turbine = config.rotor is not None
    if not turbine:
        for name in ("wind", "drivetrain", "turbine_controller"):
            if getattr(config, name) is not None:
                return f"[{name}] needs a [rotor] section (a wind turbine)"
        return None
    if config.wind is None:
        return "a [rotor] needs a [wind] section (mean_speed or file)"
    motor = config.motor
    if config.model.drive != "carrier":
        return "a wind turbine drives the carrier: set model.drive = 'carrier'"
    if motor.kind != "torque" or motor.torque != 0.0 or motor.torque_file is not None or motor.inertia != 0.0:
        return (
            "with a [rotor] the rotor is the drive: set motor.kind = 'torque', motor.torque = 0, "
            "motor.inertia = 0 and no motor.torque_file (the rotor's inertia is drivetrain.rotor_inertia)"
        )
    drivetrain = config.drivetrain
    ideal = drivetrain is None or drivetrain.ideal_generator
    if ideal and config.generator.enabled:
        return (
            "drivetrain.ideal_generator follows the torque demand: set generator.enabled = false "
            "(or drivetrain.ideal_generator = false with a generator that follows it)"
        )
    if not ideal and not (config.generator.enabled and config.generator.kind == "pmsg"):
        return (
            "drivetrain.ideal_generator = false needs a torque-following generator (generator.kind = 'pmsg')"
        )
    if config.load.torque != 0.0:
        return "with a [rotor] the generator is the load: set load.torque = 0"
    pmsg = config.generator.enabled and config.generator.kind == "pmsg"
    own = drivetrain is not None and drivetrain.generator_inertia == 0.0
    if drivetrain is not None and drivetrain.hss_stiffness is not None and own and not (
        pmsg and config.generator.inertia > 0
    ):
        return (
            "drivetrain.hss_stiffness makes the generator its own degree of freedom: it needs an "
            "inertia (drivetrain.generator_inertia > 0, or unset for the deck's GenIner)"
        )
    if drivetrain is not None and drivetrain.hss_damping > 0 and drivetrain.hss_stiffness is None:
        return (
            "drivetrain.hss_damping needs drivetrain.hss_stiffness (a rigid high-speed shaft has no damper)"
        )
    return None
