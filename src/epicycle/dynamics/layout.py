"""Named layouts of the state vector and of the parameter vector of the compiled kernel.

The kernel (:mod:`epicycle.dynamics.kernel`) reads one flat ``float64`` parameter vector ``p`` and a
state vector ``y``. Their layouts are defined here once, by name, and used by the kernel, the model
assembly, the simulation, the modal analysis and the tests; nothing else indexes them by number.

The planar model (:mod:`epicycle.dynamics.planar`) has its own layouts,
:mod:`epicycle.dynamics.planar_layout` (re-exported here).

State vector (N planets; physics-notes §2, relative coordinates)::

    carrier angle θ_c, carrier speed ω_c,
    x_s, ẋ_s                      sun deviation from rigid rotation (m, m/s)
    x_1 … x_N, ẋ_1 … ẋ_N          planets' deviations
    x_r, ẋ_r                      ring (zero unless torsionally supported)
    i_a, I, i_g                   armature current, PI integrator, generator current
    i_d, i_q, z_d, z_q            PMSG stator currents (rotor frame) and current-PI integrators
    energy ledger                 ``LEDGER`` integrals, J
    φ, ω_R                        a turbine's shaft twist θ_R − θ_c and rotor speed (else zero)
    φ_h, ω_g, E_h                 with a compliant high-speed shaft only (``hss_on``): its twist
                                  G·θ_out − θ_g, the generator speed and its damping loss (J)

Parameter vector: the scalars named in ``PARAMETERS`` (header), then per-planet tables (sun and
ring mesh phases, planet positions), the defect table, tabulated profiles and the input series
(``n_series`` times, then as many values, at ``offset_series``: the input torque of a
``MOTOR_SERIES`` drive, or the speed controller's set point of a DC drive; ``n_series = 0``: none),
at the offsets the header stores.

Examples
--------
>>> s = StateLayout(3)
>>> s.size, s.armature_current, s.stator_current_d, s.ledger.start, s.shaft_twist
(35, 12, 15, 19, 33)
>>> PARAMETERS[P_KS]
'sun_stiffness'
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

# the planar model's layouts, importable from here as before
from epicycle.dynamics.planar_layout import CENTRAL as CENTRAL
from epicycle.dynamics.planar_layout import CENTRAL_DOF as CENTRAL_DOF
from epicycle.dynamics.planar_layout import DEFECT_WIDTH as DEFECT_WIDTH
from epicycle.dynamics.planar_layout import MESH_WIDTH as MESH_WIDTH
from epicycle.dynamics.planar_layout import PLANET_DOF as PLANET_DOF
from epicycle.dynamics.planar_layout import R_KMODEL as R_KMODEL
from epicycle.dynamics.planar_layout import R_KPHASE as R_KPHASE
from epicycle.dynamics.planar_layout import R_KVAR as R_KVAR
from epicycle.dynamics.planar_layout import R_NDEFECT as R_NDEFECT
from epicycle.dynamics.planar_layout import R_NMESH as R_NMESH
from epicycle.dynamics.planar_layout import R_NPAR as R_NPAR
from epicycle.dynamics.planar_layout import R_NQ as R_NQ
from epicycle.dynamics.planar_layout import R_NSTATE as R_NSTATE
from epicycle.dynamics.planar_layout import R_RATE as R_RATE
from epicycle.dynamics.planar_layout import R_WIDTH as R_WIDTH
from epicycle.dynamics.planar_layout import RESPONSE_HEADER as RESPONSE_HEADER
from epicycle.dynamics.planar_layout import RESPONSE_LEDGER as RESPONSE_LEDGER
from epicycle.dynamics.planar_layout import PlanarLayout as PlanarLayout
from epicycle.dynamics.planar_layout import ResponseLayout as ResponseLayout

#: Names of the header entries of the parameter vector, in order (``P_<NAME>`` is each index).
PARAMETERS = (
    "n_state",
    "n_par",
    "n_planets",
    "ring_free",
    "carrier_radius",
    "sun_base_radius",
    "planet_base_radius",
    "ring_base_radius",
    "cos_alpha_sun",
    "cos_alpha_ring",
    "carrier_mass",
    "sun_mass",
    "planet_mass",
    "ring_mass",
    "sun_stiffness",
    "ring_stiffness",
    "sun_damping",
    "ring_damping",
    "stiffness_model",
    "stiffness_variation",
    "stiffness_phase",
    "sun_duty",
    "ring_duty",
    "transition_width",
    "sun_teeth",
    "ring_teeth",
    "time_phase",
    "omega_mesh",
    "sun_ring_phase",
    "tooth_separation",
    "backlash",
    "flank",
    "drive_carrier",
    "motor_kind",
    "armature_resistance",
    "armature_inductance",
    "torque_constant",
    "back_emf_constant",
    "input_friction",
    "supply_voltage",
    "input_torque",
    "generator_on",
    "generator_constant",
    "generator_resistance",
    "load_resistance",
    "generator_inductance",
    "generator_reaction",
    "output_friction",
    "load_torque",
    "controller_on",
    "speed_reference",
    "kp",
    "ki",
    "voltage_min",
    "voltage_max",
    "anti_windup",
    "ring_support_stiffness",
    "ring_support_damping",
    "n_defects",
    "offset_sun_phase",
    "offset_ring_phase",
    "offset_defects",
    "offset_series",
    "n_series",
    "planet_teeth",
    "offset_positions",
    # permanent-magnet synchronous generator (epicycle.dynamics.pmsg)
    "generator_kind",
    "pole_pairs",
    "stator_resistance",
    "d_inductance",
    "q_inductance",
    "flux_linkage",
    "current_kp_d",
    "current_kp_q",
    "current_ki_d",
    "current_ki_q",
    "id_strategy",
    # the wind turbine around the stage (dynamics/drivetrain.py)
    "turbine_on",
    "rotor_inertia",
    "shaft_stiffness",
    "shaft_damping",
    "rotor_radius",
    "air_density",
    "modulation_3p",
    "pitch_angle",
    "generator_torque_demand",
    "generator_gear_ratio",
    "offset_cq",
    "offset_wind",
    "n_wind",
    # a compliant high-speed shaft between the stage's output member and the generator (drivetrain.py)
    "hss_on",
    "hss_stiffness",
    "hss_damping",
    "generator_shaft_inertia",
)

# numba reads module-level integers as compile-time constants: one per header entry
(
    P_NSTATE, P_NPAR, P_N, P_RING_FREE, P_RC, P_RBS, P_RBP, P_RBR, P_CS, P_CR, P_MC, P_MS, P_MP, P_MR,
    P_KS, P_KR, P_DS, P_DR, P_KMODEL, P_KVAR, P_KPHASE, P_DUTY_S, P_DUTY_R, P_WIDTH, P_ZS, P_ZR,
    P_TIME_PHASE, P_OMEGA_MESH, P_GAMMA_RS, P_SEPARATION, P_BACKLASH, P_FLANK, P_DRIVE_CARRIER,
    P_MOTOR_KIND, P_RA, P_LA, P_KT, P_KB, P_FRIC_IN, P_V_CONST, P_T_CONST, P_GEN_ON, P_KG, P_RG, P_RL,
    P_LG, P_GEN_REACT, P_FRIC_OUT, P_T_LOAD, P_CTRL_ON, P_WREF, P_KP, P_KI, P_VMIN, P_VMAX, P_KAW,
    P_RING_K, P_RING_C, P_NDEF, P_OFF_GS, P_OFF_GR, P_OFF_DEF, P_OFF_SERIES, P_NSERIES, P_ZP, P_OFF_PSI,
    P_GEN_KIND, P_POLES, P_RS, P_LD, P_LQ, P_PSI_M, P_KP_D, P_KP_Q, P_KI_D, P_KI_Q, P_ID_MTPA,
    P_TURBINE_ON, P_JR, P_K_LSS, P_C_LSS, P_ROTOR_R, P_RHO, P_MOD_3P, P_PITCH, P_GEN_DEMAND,
    P_GEN_RATIO, P_OFF_CQ, P_OFF_WIND, P_NWIND, P_HSS_ON, P_K_HSS, P_C_HSS, P_JG,
) = range(len(PARAMETERS))
P_HEADER = len(PARAMETERS)

MOTOR_DC, MOTOR_TORQUE, MOTOR_SERIES = 0, 1, 2
GEN_DC, GEN_PMSG = 0, 1

#: The energy ledger's integrals, in state order (``energy_<name>`` channels).
LEDGER = (
    "input_work",  # motor electrical input V·i_a, or prescribed input torque × speed
    "armature_loss",  # R_a·i_a² (motor)
    "generator_armature_loss",  # R_g·i_g²
    "load_resistor_energy",  # R_L·i_g², the useful output
    "load_torque_work",  # external load torque × output speed
    "friction_loss",  # viscous friction on input and output shafts
    "mesh_damping_loss",  # Σ c·δ̇²
    "transmission_error_work",  # Σ −f·ė of errors prescribed in time (0 when they follow the angles)
    "stiffness_variation_work",  # Σ ½·k̇·δ² of stiffness prescribed in time (0 when it follows the angles)
    "ring_support_loss",  # ring support damping
    "shaft_damping_loss",  # low-speed shaft damping (a turbine)
    "generator_output",  # the ideal torque-following generator's shaft power (a turbine)
    "stator_copper_loss",  # 1.5·R_s·(i_d² + i_q²) (PMSG)
    "converter_output",  # −1.5·(v_d·i_d + v_q·i_q), into the DC link (PMSG)
)
N_LEDGER = len(LEDGER)

#: Kernel outputs per sample: ``PER_PLANET`` blocks of N values, then ``KERNEL_SCALARS``.
PER_PLANET = (
    "sun_mesh_deflection",
    "ring_mesh_deflection",
    "sun_mesh_force",
    "ring_mesh_force",
    "sun_mesh_stiffness",
    "ring_mesh_stiffness",
    "sun_mesh_error",
    "ring_mesh_error",
)
KERNEL_SCALARS = (
    "motor_voltage",
    "motor_torque",
    "generator_voltage",
    "generator_torque",
    "controller_output",
    "stored_energy",
    "aero_torque",
    "lss_torque",
    "wind_speed",
    "pitch_angle",
    "generator_torque_demand",
    "stator_voltage_d",
    "stator_voltage_q",
    "hss_torque",
)
N_PER_PLANET = len(PER_PLANET)
N_SCALARS = len(KERNEL_SCALARS)

# fixed positions at the head of the state vector
I_THC, I_WC, I_XS, I_VS, I_XP = 0, 1, 2, 3, 4


@njit(cache=True, inline="always")
def ring_index(n: int) -> int:
    """Index of the ring deflection x_r (its velocity follows) for ``n`` planets."""
    return I_XP + 2 * n


@njit(cache=True, inline="always")
def machines_index(n: int) -> int:
    """Index of the armature current i_a; the PI integrator and i_g follow."""
    return I_XP + 2 * n + 2


@njit(cache=True, inline="always")
def pmsg_index(n: int) -> int:
    """Index of the PMSG's d-axis current i_d; i_q and the d and q integrators follow."""
    return I_XP + 2 * n + 5


@njit(cache=True, inline="always")
def ledger_index(n: int) -> int:
    """Index of the first energy-ledger integral."""
    return I_XP + 2 * n + 9


@njit(cache=True, inline="always")
def rotor_index(n: int) -> int:
    """Index of a turbine's shaft twist φ = θ_R − θ_c (the rotor speed ω_R follows; both zero
    without a rotor)."""
    return I_XP + 2 * n + 9 + N_LEDGER


@njit(cache=True, inline="always")
def hss_index(n: int) -> int:
    """Index of a compliant high-speed shaft's twist φ_h = G·θ_out − θ_g (the generator speed ω_g
    and the shaft's damping loss follow; present only with ``hss_on``)."""
    return I_XP + 2 * n + 11 + N_LEDGER


#: States a compliant high-speed shaft adds: its twist, the generator speed, its damping loss.
N_HSS = 3


def state_size(n: int, hss: bool = False) -> int:
    """Length of the state vector for ``n`` planets (``hss``: with a compliant high-speed shaft)."""
    return rotor_index.py_func(n) + 2 + (N_HSS if hss else 0)


@dataclass(frozen=True)
class StateLayout:
    """Where each quantity sits in the state vector of a set of ``n_planets`` planets (the
    offsets of :func:`ring_index`, :func:`machines_index` and :func:`ledger_index`, which the
    kernel uses); ``hss``: with a compliant high-speed shaft's states at the end."""

    n_planets: int
    hss: bool = False

    carrier_angle = I_THC
    carrier_speed = I_WC
    sun_deflection = I_XS
    sun_velocity = I_VS

    @property
    def planet_deflections(self) -> slice:
        return slice(I_XP, I_XP + self.n_planets)

    @property
    def planet_velocities(self) -> slice:
        return slice(I_XP + self.n_planets, I_XP + 2 * self.n_planets)

    @property
    def ring_deflection(self) -> int:
        return ring_index.py_func(self.n_planets)

    @property
    def ring_velocity(self) -> int:
        return self.ring_deflection + 1

    @property
    def armature_current(self) -> int:
        return machines_index.py_func(self.n_planets)

    @property
    def controller_integral(self) -> int:
        return self.armature_current + 1

    @property
    def generator_current(self) -> int:
        return self.armature_current + 2

    @property
    def stator_current_d(self) -> int:
        return pmsg_index.py_func(self.n_planets)

    @property
    def stator_current_q(self) -> int:
        return self.stator_current_d + 1

    @property
    def current_integral_d(self) -> int:
        return self.stator_current_d + 2

    @property
    def current_integral_q(self) -> int:
        return self.stator_current_d + 3

    @property
    def ledger(self) -> slice:
        start = ledger_index.py_func(self.n_planets)
        return slice(start, start + N_LEDGER)

    @property
    def shaft_twist(self) -> int:
        return rotor_index.py_func(self.n_planets)

    @property
    def rotor_speed(self) -> int:
        return self.shaft_twist + 1

    @property
    def hss_twist(self) -> int | None:
        """A compliant high-speed shaft's twist φ_h = G·θ_out − θ_g (None when it is rigid)."""
        return hss_index.py_func(self.n_planets) if self.hss else None

    @property
    def generator_speed(self) -> int | None:
        """The generator's own speed ω_g with a compliant high-speed shaft (None when it is rigid)."""
        return hss_index.py_func(self.n_planets) + 1 if self.hss else None

    @property
    def hss_damping_energy(self) -> int | None:
        """The high-speed shaft's damping loss, J (None when it is rigid)."""
        return hss_index.py_func(self.n_planets) + 2 if self.hss else None

    @property
    def size(self) -> int:
        return state_size(self.n_planets, self.hss)


@dataclass(frozen=True)
class LinearLayout:
    """Positions in the translational coordinates ``q = [u_c, u_s, u_1 … u_N (, u_r)]`` of the
    linear matrices and the modal analysis (:func:`epicycle.dynamics.model.linear_matrices`).

    >>> q = LinearLayout(3, ring_free=True)
    >>> q.carrier, q.sun, q.planets, q.ring, q.size
    (0, 1, slice(2, 5, None), 5, 6)
    """

    n_planets: int
    ring_free: bool = False
    rotor_on: bool = False
    hss_on: bool = False

    carrier = 0
    sun = 1

    @property
    def planets(self) -> slice:
        return slice(2, 2 + self.n_planets)

    def planet(self, j: int) -> int:
        """Position of planet ``j`` (from 0)."""
        return 2 + j

    @property
    def ring(self) -> int | None:
        """Position of the ring (None when it is fixed)."""
        return 2 + self.n_planets if self.ring_free else None

    @property
    def rotor(self) -> int | None:
        """Position of a turbine rotor ``u_R = r_c·θ_R`` on the low-speed shaft (None without one)."""
        return 2 + self.n_planets + int(self.ring_free) if self.rotor_on else None

    @property
    def generator(self) -> int | None:
        """Position of the generator behind a compliant high-speed shaft, ``u_g = r_out·θ_g/G``
        (its angle cast to the stage's output member of radius ``r_out``; None without one)."""
        return 2 + self.n_planets + int(self.ring_free) + int(self.rotor_on) if self.hss_on else None

    @property
    def size(self) -> int:
        return 2 + self.n_planets + int(self.ring_free) + int(self.rotor_on) + int(self.hss_on)

    @property
    def names(self) -> tuple[str, ...]:
        ring = ("ring",) if self.ring_free else ()
        rotor = ("rotor",) if self.rotor_on else ()
        gen = ("generator",) if self.hss_on else ()
        return ("carrier", "sun", *(f"planet_{j + 1}" for j in range(self.n_planets)), *ring, *rotor, *gen)


def output_index(name: str, n: int, planet: int | None = None) -> int:
    """Row of a kernel output in :func:`~epicycle.dynamics.kernel.evaluate_samples`: a
    ``PER_PLANET`` quantity of ``planet`` (from 0), or a kernel scalar, for ``n`` planets.

    >>> output_index("ring_mesh_force", 3, planet=1), output_index("stored_energy", 3)
    (10, 29)
    >>> output_index("lss_torque", 3)
    31
    """
    if planet is not None:
        return PER_PLANET.index(name) * n + planet
    return N_PER_PLANET * n + KERNEL_SCALARS.index(name)
