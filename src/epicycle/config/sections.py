"""The sections of a configuration: gear set, mesh, machines, controller, model, solver, transducer.

Every section is a frozen pydantic model that forbids unknown keys and NaN or infinite values; all
values are SI unless the field name says otherwise (``_deg``).

Types are strict (pydantic's strict mode): an integer field takes an integer only (``n_planets =
true`` or ``= 3.0`` is refused: TOML tells ``3`` from ``3.0``, and a count written as a decimal is
more often a value put in the wrong field than a count), a boolean a boolean, a number a number
(an integer is a number: ``sun_stiffness = 100000000`` is fine; ``"1.4e10"`` and ``true`` are
not), a string a string. A list field (``planet_positions_deg``, ``defects``) takes a TOML array;
its entries are strict as well.
"""

from __future__ import annotations

import warnings
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from epicycle.errors import GeometryWarning
from epicycle.gears.geometry import geometry_violations

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


class Section(BaseModel):
    """Base of every configuration section: frozen, no unknown keys, no NaN or infinity."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, strict=True)


class GearSetConfig(Section):
    """Geometry and inertia of a single planetary stage.

    Base radii follow the tooth counts, ``r_b = m·z·cos α₀/2``, so the speed ratio is exactly
    ``1 + Z_r/Z_s``. The operating centre distance ``centre_distance`` (default: the standard
    sun-planet centre distance ``m·(Z_s + Z_p)/2``) fixes one operating pressure angle per mesh type,
    ``r_c·cos α_sp = r_bs + r_bp`` and ``r_c·cos α_rp = r_br − r_bp``, which is how profile-shifted
    sets (``Z_r ≠ Z_s + 2·Z_p``) are described.
    """

    sun_teeth: Annotated[int, Field(ge=3, description="Z_s")]
    planet_teeth: Annotated[int, Field(ge=3, description="Z_p")]
    ring_teeth: Annotated[int, Field(ge=6, description="Z_r")]
    n_planets: Annotated[int, Field(ge=1, le=24)]
    planet_positions_deg: tuple[float, ...] | None = Field(
        default=None,
        strict=False,  # a TOML array (a list) is taken; its entries stay strict numbers
        description="angular positions of the planets; default equally spaced",
    )
    module: Positive | None = Field(
        default=None, description="transverse module m, m; default 2·sun_pitch_radius/Z_s"
    )
    pressure_angle_deg: Annotated[float, Field(gt=0, lt=45)] = Field(
        description="standard (generating) transverse pressure angle α₀, degrees"
    )
    centre_distance: Positive | None = Field(
        default=None, description="operating centre distance a_w (= carrier radius r_c), m"
    )
    profile_shifted: bool = Field(
        default=False,
        description="the set is profile-shifted: Z_r ≠ Z_s + 2·Z_p is allowed (needs centre_distance)",
    )
    sun_mesh_pressure_angle_deg: Annotated[float, Field(gt=0, lt=60)] | None = Field(
        default=None, description="stated operating pressure angle of the sun-planet mesh (checked)"
    )
    ring_mesh_pressure_angle_deg: Annotated[float, Field(gt=0, lt=60)] | None = Field(
        default=None, description="stated operating pressure angle of the ring-planet mesh (checked)"
    )
    sun_pitch_radius: Positive | None = Field(
        default=None, description="stated sun pitch radius, m (checked; used by paper_literal)"
    )
    planet_pitch_radius: Positive | None = Field(
        default=None, description="stated planet pitch radius, m (checked; used by paper_literal)"
    )
    carrier_radius: Positive | None = Field(
        default=None, description="stated carrier radius, m (checked; used by paper_literal)"
    )
    sun_mass: NonNegative | None = Field(default=None, description="kg (not used torsionally)")
    planet_mass: NonNegative = Field(description="kg; adds N·m_p·r_c² to the carrier inertia")
    ring_mass: NonNegative | None = Field(default=None, description="kg (not used torsionally)")
    carrier_mass: NonNegative | None = Field(
        default=None, description="kg, without the planets (planar model; not used torsionally)"
    )
    sun_inertia: Positive = Field(description="polar moment of inertia, kg·m²")
    planet_inertia: Positive = Field(description="polar moment of inertia of one planet, kg·m²")
    carrier_inertia: Positive = Field(description="kg·m², without the planets")
    ring_inertia: Positive | None = Field(default=None, description="kg·m² (torsional ring only)")
    ring_support: Literal["fixed", "torsional"] = "fixed"
    ring_support_stiffness: NonNegative = Field(default=0.0, description="N·m/rad")
    ring_support_damping: NonNegative = Field(default=0.0, description="N·m·s/rad")
    strict: bool = Field(
        default=True, description="geometry violations are errors (true) or warnings (false)"
    )

    @property
    def effective_module(self) -> float:
        """The module used: as configured, or from the stated sun pitch radius."""
        if self.module is not None:
            return self.module
        assert self.sun_pitch_radius is not None
        return 2.0 * self.sun_pitch_radius / self.sun_teeth

    @model_validator(mode="after")
    def _check(self) -> GearSetConfig:
        if self.planet_positions_deg is not None and len(self.planet_positions_deg) != self.n_planets:
            raise ValueError(
                f"planet_positions_deg has {len(self.planet_positions_deg)} entries but "
                f"n_planets = {self.n_planets}"
            )
        if self.module is None and self.sun_pitch_radius is None:
            raise ValueError("give the module or the sun_pitch_radius (module = 2·r_s/Z_s)")
        if self.ring_support == "torsional":
            if self.ring_inertia is None:
                raise ValueError("ring_inertia is required when ring_support = 'torsional'")
            if self.ring_support_stiffness <= 0:
                raise ValueError("ring_support_stiffness must be > 0 when ring_support = 'torsional'")
        for message in geometry_violations(self):
            if self.strict:
                raise ValueError(message)
            warnings.warn(f"gear_set: {message}", GeometryWarning, stacklevel=2)
        return self


class MeshConfig(Section):
    """Mesh stiffness, damping, phasing and contact non-linearities (per mesh type)."""

    sun_stiffness: Positive = Field(description="mean sun-planet mesh stiffness, N/m")
    ring_stiffness: Positive = Field(description="mean ring-planet mesh stiffness, N/m")
    stiffness_model: Literal["constant", "sinusoidal", "rectangular"] = "constant"
    stiffness_variation: Annotated[float, Field(ge=0, lt=1)] = Field(
        default=0.0,
        description="sinusoidal: S_a/S_m; rectangular: (k_max − k_min)/k_mean",
    )
    stiffness_phase_deg: float = Field(default=0.0, description="φ₀ of the sinusoidal model")
    sun_contact_ratio: Annotated[float, Field(gt=1, lt=2)] | None = Field(
        default=None, description="ε_α of the sun mesh; default from standard addenda"
    )
    ring_contact_ratio: Annotated[float, Field(gt=1, lt=2)] | None = Field(
        default=None, description="ε_α of the ring mesh; default from standard addenda"
    )
    transition_width: Annotated[float, Field(ge=0, le=0.2)] = Field(
        default=0.02, description="rectangular model: width of each tooth-pair change, mesh periods"
    )
    damping_ratio: NonNegative = Field(
        default=0.05, description="ζ: c = 2ζ·sqrt(k_mean·m_e) per mesh unless given below"
    )
    sun_damping: NonNegative | None = Field(default=None, description="N·s/m, overrides ζ")
    ring_damping: NonNegative | None = Field(default=None, description="N·s/m, overrides ζ")
    phasing: Literal["sequential", "in_phase"] = Field(
        default="sequential", description="planet mesh phasing from the positions, or all in phase"
    )
    sun_ring_phase: float = Field(
        default=0.0, description="γ_rs: ring-mesh phase behind the sun mesh of one planet, periods"
    )
    tooth_separation: bool = Field(default=False, description="no tensile mesh force")
    backlash: NonNegative = Field(default=0.0, description="total backlash along the line of action, m")


class MotorConfig(Section):
    """The input drive: a DC motor (armature circuit, eqs. 9–10) or a prescribed torque."""

    kind: Literal["dc_motor", "torque"] = "dc_motor"
    resistance: Positive = Field(default=1.0, description="armature resistance R_a, Ω")
    inductance: Positive = Field(default=1e-3, description="armature inductance L_a, H")
    torque_constant: Positive = Field(default=1.0, description="k_t, N·m/A")
    back_emf_constant: Positive = Field(default=1.0, description="k_b, V·s/rad")
    voltage: float = Field(default=0.0, description="constant supply voltage without controller, V")
    torque: float = Field(default=0.0, description="kind = 'torque': constant input torque, N·m")
    torque_file: str | None = Field(
        default=None, description="kind = 'torque': CSV/Parquet with columns time, torque"
    )
    inertia: NonNegative = Field(default=0.0, description="rotor inertia added to the input, kg·m²")
    friction: NonNegative = Field(default=0.0, description="viscous friction, N·m·s/rad")


class GeneratorConfig(Section):
    """The generator on the output member: a DC generator into a resistive load (eqs. 11–12,
    ``kind = "dc"``), or a permanent-magnet synchronous generator behind a machine-side converter
    with PI current control following a torque demand (``kind = "pmsg"``, docs/generator.md; the
    DC fields are then unused). The PMSG defaults are the 5 MW machine of the ``nrel-5mw-pmsg``
    preset, whose file names their source and assumptions."""

    enabled: bool = True
    kind: Literal["dc", "pmsg"] = Field(default="dc", description="DC generator or PMSG")
    back_emf_constant: Positive = Field(default=1.0, description="K_bg, V·s/rad (= N·m/A)")
    armature_resistance: NonNegative = Field(default=0.0, description="Ω")
    load_resistance: Positive = Field(default=10.0, description="R, Ω")
    inductance: Positive = Field(default=1e-3, description="H")
    reaction_torque: bool = Field(
        default=True, description="apply K_bg·i_g on the shaft (the paper's eq. 7 omits it)"
    )
    inertia: NonNegative = Field(
        default=0.0,
        description="rotor inertia, kg·m²: about the output member (dc), about the generator's own "
        "shaft (pmsg, referred to the output member by gear_ratio²)",
    )
    friction: NonNegative = Field(default=0.0, description="viscous friction, N·m·s/rad")
    # ---- kind = "pmsg" (epicycle.dynamics.pmsg)
    pole_pairs: Annotated[int, Field(ge=1, le=200)] = Field(default=3, description="p")
    stator_resistance: NonNegative = Field(default=0.011185, description="R_s per phase, Ω")
    d_inductance: Positive = Field(default=4.1242e-3, description="L_d, H")
    q_inductance: Positive = Field(default=4.1242e-3, description="L_q, H")
    flux_linkage: Positive = Field(
        default=6.3889, description="ψ_m, V·s (Wb): peak phase flux linkage of the magnets"
    )
    current_bandwidth: Positive = Field(
        default=2 * 3.141592653589793 * 100.0,
        description="closed-loop bandwidth α of the d and q current loops, rad/s "
        "(k_p = α·L, k_i = α·R_s: i/i* = α/(s + α))",
    )
    current_kp: Positive | None = Field(default=None, description="V/A; overrides α·L on both axes")
    current_ki: NonNegative | None = Field(default=None, description="V/(A·s); overrides α·R_s")
    id_strategy: Literal["zero", "mtpa"] = Field(
        default="zero", description="d-current reference: i_d = 0, or maximum torque per ampere"
    )
    gear_ratio: Positive = Field(
        default=1.0, description="speed ratio from the stage's output member to the generator rotor"
    )
    torque_demand: float = Field(
        default=0.0,
        description="constant torque demand on the generator shaft, N·m (positive brakes); a "
        "discrete controller may write the parameter generator_torque_demand between chunks",
    )
    discon_file: str | None = Field(
        default=None,
        description="pmsg: the ROSCO parameter file (DISCON.IN) of the turbine controller the "
        "generator runs under, or 'rosco:CASE' for a case the rosco package ships; its generator "
        "speeds VS_MinOMSpd…VS_RefSpd are the speeds the diagnosis finds plausible (a [rotor] "
        "configuration uses its own controller's); none: ±25 % of the nominal speed",
    )

    @model_validator(mode="after")
    def _check_kind(self) -> GeneratorConfig:
        if self.kind == "dc" and self.enabled and self.gear_ratio != 1.0:
            raise ValueError(
                f"generator.gear_ratio = {self.gear_ratio} needs generator.kind = 'pmsg' "
                "(the DC generator sits on the output member), or generator.enabled = false"
            )
        return self


class LoadConfig(Section):
    """External load torque on the output member, besides the generator."""

    torque: float = Field(default=0.0, description="constant load torque, N·m")


class ControllerConfig(Section):
    """PI speed controller: measures the input-member speed, sets the motor voltage."""

    enabled: bool = False
    set_point: float = Field(default=0.0, description="input-member speed set point, rad/s")
    set_point_file: str | None = Field(
        default=None,
        description="a set-point profile instead of set_point: CSV/Parquet with columns time (s) "
        "and set_point (input-member speed, rad/s)",
    )
    kp: NonNegative = Field(default=0.0, description="V/(rad/s)")
    ki: NonNegative = Field(default=0.0, description="V/rad")
    voltage_min: float | None = Field(default=None, description="V; none = unlimited")
    voltage_max: float | None = Field(default=None, description="V; none = unlimited")
    anti_windup: NonNegative = Field(
        default=10.0, description="back-calculation gain 1/T_t, 1/s (acts only when saturated)"
    )

    @model_validator(mode="after")
    def _check(self) -> ControllerConfig:
        if self.set_point_file is not None:
            if self.set_point != 0.0:
                raise ValueError(
                    "give either controller.set_point or controller.set_point_file, not both "
                    f"(set_point = {self.set_point}; set it to 0 to follow the file)"
                )
            if not self.enabled:
                raise ValueError("controller.set_point_file needs controller.enabled = true")
        if (
            self.voltage_min is not None
            and self.voltage_max is not None
            and self.voltage_min >= self.voltage_max
        ):
            raise ValueError(
                f"voltage_min ({self.voltage_min}) must be below voltage_max ({self.voltage_max})"
            )
        return self


class ModelConfig(Section):
    """Which equations are solved."""

    drive: Literal["sun", "carrier"] = Field(
        default="sun", description="driven (input) member; the other one is the output"
    )
    dof: Literal["torsional", "planar"] = Field(
        default="torsional",
        description="torsional: one rotation per member; planar: x, y, u = r·θ per member "
        "(Lin & Parker 1999; needs the masses and [bearings])",
    )
    gyroscopic: bool = Field(
        default=False,
        description="planar: the gyroscopic and centripetal terms of the carrier frame at the "
        "nominal carrier speed (LP99's free-vibration analysis neglects them)",
    )
    paper_literal: bool = Field(
        default=False,
        description=(
            "reproduce the founding paper's equations as printed: pitch radii as base radii, carrier "
            "arm r_c·cos α, no generator reaction torque, excitation at a constant mesh frequency. "
            "Not energy-consistent; for the reproduction report only."
        ),
    )
    mesh_phase: Literal["angle", "time"] = Field(
        default="angle",
        description="mesh cycle from the gear angles, or from time at the nominal mesh frequency",
    )
    nominal_input_speed: Positive | None = Field(
        default=None,
        description="input-member speed for the time-based mesh phase and `info`, rad/s; "
        "default the controller set point",
    )


class SolverConfig(Section):
    """Time integration (CyRK's compiled explicit Runge–Kutta or implicit solvers)."""

    method: Literal["RK45", "DOP853", "RK23", "LSODA", "Radau", "BDF"] = "RK45"
    rtol: Annotated[float, Field(gt=0, lt=1)] = 1e-6
    atol: Annotated[float, Field(gt=0, lt=1)] = Field(
        default=1e-8, description="relative to each state's characteristic scale"
    )
    max_step: Positive | None = Field(
        default=None, description="s; default an eighth of the nominal mesh period"
    )
    chunk: Positive = Field(default=0.5, description="integration segment, s of model time")
    initial_state: Literal["rest", "operating_point"] = "rest"
    max_steps_per_chunk: Annotated[int, Field(ge=100)] = 5_000_000


class VibrationConfig(Section):
    """A transducer fixed on the ring (the ``vibration`` channel; see :mod:`epicycle.dynamics.sensors`)."""

    sensor_angle_deg: float = Field(
        default=0.0, description="transducer position on the ring, degrees from planet 1 at t = 0"
    )
    window_span_deg: Annotated[float, Field(gt=0, le=360)] = Field(
        default=360.0,
        description="angular span of the Hann transmission window, degrees (McFadden & Smith 1985)",
    )
