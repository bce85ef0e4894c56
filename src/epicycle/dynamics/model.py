"""The model of a configuration: the kernel's parameter vector and the linear matrices.

:func:`build_model` turns a validated :class:`~epicycle.config.Config` (and the data files it
names, read beforehand by :func:`epicycle.io.read_model_inputs`) into the flat parameter vector
the compiled right-hand side reads (:mod:`epicycle.dynamics.layout`, :mod:`epicycle.dynamics.kernel`);
:func:`linear_matrices` gives the mass, stiffness and damping matrices of the same model for the
modal analysis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from epicycle.config import Config
from epicycle.dynamics.layout import (
    MOTOR_DC,
    MOTOR_SERIES,
    MOTOR_TORQUE,
    P_HEADER,
    PARAMETERS,
    LinearLayout,
    StateLayout,
    state_size,
)
from epicycle.dynamics.pmsg import pmsg_header
from epicycle.dynamics.shafts import add_shaft_terms, turbine_parameters
from epicycle.dynamics.turbine import TurbineValues, turbine_values
from epicycle.gears.defects import (
    ALL_PLANETS,
    CHIPPED,
    CRACK,
    DEFECT_WIDTH,
    GEAR_PLANET,
    GEAR_RING,
    GEAR_SUN,
    MAX_STIFFNESS_LOSS,
    MESH_BOTH,
    MESH_RING,
    MESH_SUN,
    PROFILE_ANGLE,
    PROFILE_TIME,
    SINUSOIDAL,
    SPALL,
)
from epicycle.gears.geometry import Geometry, contact_ratios, derive_geometry, mesh_phases
from epicycle.gears.stiffness import STIFFNESS_MODELS
from epicycle.io import ModelInputs

_MESHES = {"sun": MESH_SUN, "ring": MESH_RING, "both": MESH_BOTH}


@dataclass(frozen=True, eq=False)
class Model:
    """The assembled model: the kernel's parameter vector and the quantities derived on the way.

    Attributes
    ----------
    params : ndarray
        The parameter vector (layout in :mod:`epicycle.dynamics.layout`).
    n_planets : int
    geometry : Geometry
        Radii and operating pressure angles used.
    ring_free, drive_carrier : bool
        The ring is torsionally supported; the carrier is the input member.
    mesh_frequency_nominal : float
        Mesh frequency at the nominal input speed, Hz (0 if none is defined; with a set-point
        series and no nominal speed, at its highest set point).
    masses : tuple of float
        Translational masses m_c, m_s, m_p, m_r, kg (m_r = 1 for a fixed ring).
    mesh_stiffness, mesh_damping : tuple of float
        Mean stiffness (N/m) and damping (N·s/m) of the sun and ring meshes.
    ring_support : tuple of float
        Torsional stiffness (N·m/rad) and damping (N·m·s/rad) of the ring support.
    torque_series : tuple of ndarray or None
        The prescribed input torque (time, torque), when the configuration names one.
    set_point_series : tuple of ndarray or None
        The speed controller's set-point profile (time, input-member speed in rad/s), when given.
    turbine : TurbineValues or None
        A wind turbine's values (:mod:`epicycle.dynamics.turbine`), when ``[rotor]`` is set.
    wind_series : tuple of ndarray or None
        The rotor-effective wind the model was built with (time, m/s), when given.
    """

    params: np.ndarray
    n_planets: int
    geometry: Geometry
    ring_free: bool
    drive_carrier: bool
    mesh_frequency_nominal: float
    masses: tuple[float, float, float, float]
    mesh_stiffness: tuple[float, float]
    mesh_damping: tuple[float, float]
    ring_support: tuple[float, float]
    torque_series: tuple[np.ndarray, np.ndarray] | None = None
    set_point_series: tuple[np.ndarray, np.ndarray] | None = None
    turbine: TurbineValues | None = None
    wind_series: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def hss_on(self) -> bool:
        """A turbine with a compliant high-speed shaft (the generator its own degree of freedom)."""
        return self.turbine is not None and self.turbine.hss_stiffness is not None

    @property
    def n_state(self) -> int:
        return state_size(self.n_planets, self.hss_on)

    @property
    def state(self) -> StateLayout:
        """Where each quantity sits in the state vector."""
        return StateLayout(self.n_planets, self.hss_on)

    def parameter(self, name: str) -> float:
        """A header entry of the parameter vector by name (:data:`~epicycle.dynamics.layout.PARAMETERS`).

        >>> from epicycle.config import load_preset
        >>> build_model(load_preset("nrel-5mw")).parameter("sun_teeth")
        19.0
        """
        try:
            return float(self.params[PARAMETERS.index(name)])
        except ValueError:
            raise KeyError(f"no model parameter {name!r}; available: {', '.join(PARAMETERS)}") from None


def pack_defects(config: Config, inputs: ModelInputs, tables_offset: int) -> tuple[list[float], list[float]]:
    """The defect table of the kernel (``DEFECT_WIDTH`` numbers per defect, see
    :func:`epicycle.gears.defects.defect_errors`) and the tabulated profiles it refers to, placed
    from ``tables_offset`` on."""
    gs = config.gear_set
    teeth = {"sun": gs.sun_teeth, "planet": gs.planet_teeth, "ring": gs.ring_teeth}
    gears = {"sun": GEAR_SUN, "planet": GEAR_PLANET, "ring": GEAR_RING}
    rows: list[float] = []
    tables: list[float] = []
    for i, d in enumerate(config.defects):
        if d.kind == "sinusoidal":
            mesh, phase = _MESHES[d.mesh], math.radians(d.phase_deg)
            rows += [SINUSOIDAL, d.planet - 1, mesh, GEAR_PLANET, d.amplitude, d.order, phase, 0, 0]
            continue
        if d.gear == "planet" or (d.kind == "profile" and d.domain == "time"):
            planet = d.planet - 1
        else:
            planet = ALL_PLANETS
        z = teeth[d.gear]
        gear = gears[d.gear]
        mesh = {"sun": MESH_SUN, "ring": MESH_RING}.get(d.gear, _MESHES[d.flank or "both"])
        if d.kind == "profile":
            x, v = inputs.profile(i)
            if d.domain == "angle":
                x = np.mod(x, 360.0) * z / 360.0  # degrees of the gear → mesh periods
                order = np.argsort(x)
                x, v, kind = x[order], v[order], PROFILE_ANGLE
            else:
                mesh, gear, z, kind = _MESHES[d.mesh], GEAR_PLANET, 0, PROFILE_TIME
            rows += [kind, planet, mesh, gear, d.scale, x.size, tables_offset + len(tables), z, 0.0]
            tables += [*x.tolist(), *v.tolist()]
            continue
        width_deg = d.width_deg
        if width_deg is None:  # crack: the tooth is loaded for ε_α mesh periods
            ring = gear == GEAR_RING
            eps = config.mesh.ring_contact_ratio if ring else config.mesh.sun_contact_ratio
            eps = eps or contact_ratios(gs)[1 if ring else 0]
            width_deg = eps * 360.0 / z
        depth = getattr(d, "depth", 0.0)
        loss = min(getattr(d, "stiffness_loss", 0.0), MAX_STIFFNESS_LOSS)
        kind = {"spall": SPALL, "crack": CRACK, "chipped": CHIPPED}[d.kind]
        rows += [kind, planet, mesh, gear, depth, width_deg / 360.0 * z, d.tooth - 1, z, loss]
    return rows, tables


def _masses(config: Config, g: Geometry, turbine=None) -> tuple[float, float, float, float]:
    """Translational masses m_c, m_s, m_p, m_r (kg) with the machines' inertias on their shafts
    (a turbine's generator cast through ``generator.gear_ratio``, unless a compliant high-speed
    shaft makes it its own degree of freedom, and the gearbox's later stages,
    ``drivetrain.gearbox_inertia``, cast the same way on either side) and the planets' mass on the
    carrier (m_r = 1 for a fixed ring, never used)."""
    gs, motor, gen = config.gear_set, config.motor, config.generator
    i_in, i_out = motor.inertia, gen.inertia if gen.enabled else 0.0
    if gen.kind == "pmsg":  # the rotor's inertia about its own shaft, seen through the ratio
        i_out *= gen.gear_ratio**2
    if turbine is not None and turbine.hss_stiffness is None:
        i_out += turbine.generator_inertia * turbine.gear_ratio**2
    elif turbine is not None:  # behind a compliant high-speed shaft: its own (shafts.generator_shaft_inertia)
        i_out = 0.0
    if turbine is not None:  # the gearbox's later stages turn with the output member, before the HSS
        i_out += turbine.gearbox_inertia * turbine.gear_ratio**2
    i_c = gs.carrier_inertia + gs.n_planets * gs.planet_mass * g.r_c**2
    i_s = gs.sun_inertia
    if config.model.drive == "carrier":
        i_c, i_s = i_c + i_in, i_s + i_out
    else:
        i_c, i_s = i_c + i_out, i_s + i_in
    ring_free = gs.ring_support == "torsional"
    m_r = gs.ring_inertia / g.r_br**2 if ring_free else 1.0
    return i_c / g.r_c**2, i_s / g.r_bs**2, gs.planet_inertia / g.r_bp**2, m_r


def _mesh_damping(config: Config, masses: tuple[float, float, float, float]) -> tuple[float, float]:
    """Sun and ring mesh damping, N·s/m: as given, or ``c = 2ζ·sqrt(k·m_e)`` with m_e the mesh's
    equivalent mass (the ring's own mass only when it is free)."""
    mesh = config.mesh
    _, m_s, m_p, m_r = masses
    m_e_sun = 1.0 / (1.0 / m_s + 1.0 / m_p)
    m_e_ring = 1.0 / (1.0 / m_r + 1.0 / m_p) if config.gear_set.ring_support == "torsional" else m_p
    c_s, c_r = mesh.sun_damping, mesh.ring_damping
    if c_s is None:
        c_s = 2 * mesh.damping_ratio * math.sqrt(mesh.sun_stiffness * m_e_sun)
    if c_r is None:
        c_r = 2 * mesh.damping_ratio * math.sqrt(mesh.ring_stiffness * m_e_ring)
    return c_s, c_r


def _header(config: Config, g: Geometry, masses, damping, f_mesh: float, motor_kind: int) -> dict:
    """The scalar parameters by name (every entry of :data:`PARAMETERS` but sizes and offsets)."""
    gs, mesh, motor, gen = config.gear_set, config.mesh, config.motor, config.generator
    ctrl = config.controller
    eps = (mesh.sun_contact_ratio, mesh.ring_contact_ratio)
    if None in eps:
        eps = tuple(e or d for e, d in zip(eps, contact_ratios(gs), strict=True))
    drive_carrier = config.model.drive == "carrier"
    return {
        "n_planets": gs.n_planets,
        "ring_free": gs.ring_support == "torsional",
        "carrier_radius": g.r_c,
        "sun_base_radius": g.r_bs,
        "planet_base_radius": g.r_bp,
        "ring_base_radius": g.r_br,
        "cos_alpha_sun": math.cos(g.alpha_sun),
        "cos_alpha_ring": math.cos(g.alpha_ring),
        **dict(zip(("carrier_mass", "sun_mass", "planet_mass", "ring_mass"), masses, strict=True)),
        "sun_stiffness": mesh.sun_stiffness,
        "ring_stiffness": mesh.ring_stiffness,
        "sun_damping": damping[0],
        "ring_damping": damping[1],
        "stiffness_model": STIFFNESS_MODELS[mesh.stiffness_model],
        "stiffness_variation": mesh.stiffness_variation,
        "stiffness_phase": math.radians(mesh.stiffness_phase_deg),
        "sun_duty": eps[0] - 1.0,
        "ring_duty": eps[1] - 1.0,
        "transition_width": mesh.transition_width,
        "sun_teeth": gs.sun_teeth,
        "ring_teeth": gs.ring_teeth,
        "planet_teeth": gs.planet_teeth,
        "time_phase": config.model.mesh_phase == "time",
        "omega_mesh": 2 * math.pi * f_mesh,
        "sun_ring_phase": mesh.sun_ring_phase,
        "tooth_separation": mesh.tooth_separation,
        "backlash": mesh.backlash,
        "flank": -1.0 if drive_carrier else 1.0,
        "drive_carrier": drive_carrier,
        "motor_kind": motor_kind,
        "armature_resistance": motor.resistance,
        "armature_inductance": motor.inductance,
        "torque_constant": motor.torque_constant,
        "back_emf_constant": motor.back_emf_constant,
        "input_friction": motor.friction,
        "supply_voltage": motor.voltage,
        "input_torque": motor.torque,
        "generator_on": gen.enabled and gen.kind == "dc",
        "generator_constant": gen.back_emf_constant,
        "generator_resistance": gen.armature_resistance,
        "load_resistance": gen.load_resistance,
        "generator_inductance": gen.inductance,
        "generator_reaction": gen.reaction_torque and gen.enabled and gen.kind == "dc",
        "output_friction": gen.friction if gen.enabled else 0.0,
        "load_torque": config.load.torque,
        "controller_on": ctrl.enabled,
        "speed_reference": ctrl.set_point,
        "kp": ctrl.kp,
        "ki": ctrl.ki,
        "voltage_min": -math.inf if ctrl.voltage_min is None else ctrl.voltage_min,
        "voltage_max": math.inf if ctrl.voltage_max is None else ctrl.voltage_max,
        "anti_windup": ctrl.anti_windup,
        "ring_support_stiffness": gs.ring_support_stiffness,
        "ring_support_damping": gs.ring_support_damping,
        "n_defects": len(config.defects),
        **pmsg_header(gen),
    }


def build_model(config: Config, inputs: ModelInputs | None = None) -> Model:
    """Assemble the parameter vector of the compiled kernel from a :class:`~epicycle.config.Config`.

    Parameters
    ----------
    config : Config
    inputs : ModelInputs, optional
        The data files the configuration names (an input-torque or set-point series, measured
        profiles), read beforehand with :func:`epicycle.io.read_model_inputs`, or series given in
        memory (they replace the constant torque or set point). Needed only when there are any.

    Raises
    ------
    ConfigError
        When the configuration names data files and ``inputs`` does not hold them.
    """
    inputs = inputs or ModelInputs()
    inputs.check(config)
    gs, motor = config.gear_set, config.motor
    g = derive_geometry(gs, literal=config.model.paper_literal)
    n = gs.n_planets
    drive_carrier = config.model.drive == "carrier"
    turbine = None if config.rotor is None else turbine_values(config, inputs.turbine)
    masses = _masses(config, g, turbine)
    damping = _mesh_damping(config, masses)
    set_points = inputs.set_point_series  # checked: only with an enabled controller
    w_in = config.nominal_input_speed
    if w_in is None and set_points is not None:  # max_step (an eighth of a mesh period) holds
        w_in = float(set_points[1].max())
    w_c = None if w_in is None else (w_in if drive_carrier else w_in / g.ratio)
    f_mesh = 0.0 if w_c is None else gs.ring_teeth * w_c / (2 * math.pi)
    # one input series, at offset_series: the torque of a series drive, or the controller's set point
    series = inputs.torque_series if motor.kind == "torque" else set_points
    if motor.kind == "dc_motor":
        kind = MOTOR_DC
    else:
        kind = MOTOR_SERIES if series is not None else MOTOR_TORQUE
    gam_s, gam_r = mesh_phases(gs, in_phase=config.mesh.phasing == "in_phase")

    # variable part: per-planet tables, the defect table, its profiles, the input series
    off_gs = P_HEADER
    off_def = off_gs + 3 * n
    off_tables = off_def + DEFECT_WIDTH * len(config.defects)
    defects, tables = pack_defects(config, inputs, off_tables)
    off_series = off_tables + len(tables)
    series_t, series_v = (np.empty(0), np.empty(0)) if series is None else series
    rotor_part, rotor_header = turbine_parameters(config, inputs, turbine, off_series + 2 * series_t.size)
    header = _header(config, g, masses, damping, f_mesh, kind) | rotor_header
    header.update(
        n_state=state_size(n, turbine is not None and turbine.hss_stiffness is not None),
        n_par=off_series + 2 * series_t.size + rotor_part.size,
        offset_sun_phase=off_gs,
        offset_ring_phase=off_gs + n,
        offset_positions=off_gs + 2 * n,
        offset_defects=off_def,
        offset_series=off_series,
        n_series=series_t.size,
    )
    scalars = [float(header[name]) for name in PARAMETERS]
    p = np.concatenate([scalars, gam_s, gam_r, g.psi, defects, tables, series_t, series_v, rotor_part])
    return Model(
        params=p,
        n_planets=n,
        geometry=g,
        ring_free=gs.ring_support == "torsional",
        drive_carrier=drive_carrier,
        mesh_frequency_nominal=f_mesh,
        masses=masses,
        mesh_stiffness=(config.mesh.sun_stiffness, config.mesh.ring_stiffness),
        mesh_damping=damping,
        ring_support=(gs.ring_support_stiffness, gs.ring_support_damping),
        torque_series=series if motor.kind == "torque" else None,
        set_point_series=set_points,
        turbine=turbine,
        wind_series=inputs.wind_series,
    )


def without_excitation(config: Config) -> Config:
    """The configuration without its defects and without a prescribed torque or set-point series:
    what the linear matrices depend on (no data file is needed to build it).
    """
    ctrl, wind = config.controller, config.wind
    moving_wind = wind is not None and (wind.file is not None or wind.turbulence_intensity > 0)
    files = config.motor.torque_file is not None or ctrl.set_point_file is not None
    if not config.defects and not files and not moving_wind:
        return config
    changes = {
        "defects": (),
        "motor": config.motor.model_dump() | {"torque_file": None},
        "controller": ctrl.model_dump() | {"set_point_file": None},
    }
    if moving_wind:  # the linear model has no aerodynamics: any steady wind
        changes["wind"] = {"mean_speed": wind.mean_speed or 10.0}
    return config.replace(**changes)


def mesh_rows(
    n: int, cs: float, cr: float, ring_free: bool, rotor_on: bool = False, hss_on: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Coefficient rows b of the mesh deflections, ``δ = b·q − e``, in ``q = [u_c, u_s, u_1 … u_N (, u_r)]``.

    ``δ_sn = u_s + u_n − c_s·u_c`` and ``δ_rn = u_r − u_n − c_r·u_c`` (physics-notes §2).

    Returns
    -------
    B_sun, B_ring : ndarray, shape (n, size)
    """
    q = LinearLayout(n, ring_free, rotor_on, hss_on)
    b_sun = np.zeros((n, q.size))
    b_ring = np.zeros((n, q.size))
    for j in range(n):
        b_sun[j, q.carrier], b_sun[j, q.sun], b_sun[j, q.planet(j)] = -cs, 1.0, 1.0
        b_ring[j, q.carrier], b_ring[j, q.planet(j)] = -cr, -1.0
        if ring_free:
            b_ring[j, q.ring] = 1.0
    return b_sun, b_ring


def assemble(b_sun: np.ndarray, b_ring: np.ndarray, k_sun, k_ring, ring_term: float = 0.0) -> np.ndarray:
    """``Σ k·bᵀb`` over the meshes (per-mesh values allowed) plus a ring-support term on u_r.

    Examples
    --------
    >>> b_s, b_r = mesh_rows(3, 1.0, 1.0, False)
    >>> K = assemble(b_s, b_r, 7.0, 11.0)
    >>> float(K[0, 0]), float(K[1, 1]), float(K[2, 2])   # c²·Σ(k_s + k_r), Σ k_s, k_s + k_r
    (54.0, 21.0, 18.0)
    """
    k_s = np.broadcast_to(np.asarray(k_sun, dtype=float), (b_sun.shape[0],))
    k_r = np.broadcast_to(np.asarray(k_ring, dtype=float), (b_ring.shape[0],))
    out = b_sun.T @ (k_s[:, None] * b_sun) + b_ring.T @ (k_r[:, None] * b_ring)
    if ring_term:
        out[-1, -1] += ring_term
    return out


def linear_inputs(config: Config) -> ModelInputs | None:
    """What :func:`build_model` needs for the linear matrices: a turbine's data files (read now),
    nothing otherwise."""
    if config.rotor is None:
        return None
    from epicycle.io import read_turbine_files

    return ModelInputs(turbine=read_turbine_files(config))


def linear_matrices(
    config: Config, inputs: ModelInputs | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, mean-stiffness and damping matrices of the mechanical model in translational coordinates.

    Coordinates ``q = [u_c, u_s, u_1 … u_N]`` (plus ``u_r`` for a torsionally supported ring, and
    ``u_R = r_c·θ_R`` for a turbine's rotor on its low-speed shaft, ``u_g = r_out·θ_g/G`` for a
    generator behind a compliant high-speed shaft: :mod:`epicycle.dynamics.shafts`), the same
    parameters as the time-domain kernel (:func:`build_model`), mean mesh stiffness, no machines' electrical
    dynamics (their inertias are included), no aerodynamic damping (``∂Q/∂ω`` is left out).
    ``inputs``: a turbine's data (default: read with :func:`linear_inputs`).

    Returns
    -------
    M, K, C : ndarray
        ``M·q̈ + C·q̇ + K·q = F``.

    Examples
    --------
    The rigid-body mode of a fixed-ring set is the kinematic ratio:

    >>> from epicycle.config import load_preset
    >>> cfg = load_preset("nrel-5mw")
    >>> M, K, C = linear_matrices(cfg)
    >>> w, v = np.linalg.eigh(K)
    >>> null = v[:, 0] / v[0, 0]
    >>> g = build_model(cfg).geometry
    >>> round(float((null[1] / g.r_bs) / (null[0] / g.r_c)), 10) == round(1 + 56 / 19, 10)
    True
    """
    m = build_model(without_excitation(config), inputs or linear_inputs(config))
    g, n = m.geometry, m.n_planets
    rotor = m.turbine is not None
    b_s, b_r = mesh_rows(n, math.cos(g.alpha_sun), math.cos(g.alpha_ring), m.ring_free, rotor, m.hss_on)
    mc, ms, mp, mr = m.masses
    q = LinearLayout(n, m.ring_free, rotor, m.hss_on)
    mass = np.zeros(q.size)
    mass[q.carrier], mass[q.sun], mass[q.planets] = mc, ms, mp
    if m.ring_free:
        mass[q.ring] = mr
    rbr2 = g.r_br**2
    (k_s, k_r), (c_s, c_r), (k_support, c_support) = m.mesh_stiffness, m.mesh_damping, m.ring_support
    K = assemble(b_s, b_r, k_s, k_r, 0.0)
    C = assemble(b_s, b_r, c_s, c_r, 0.0)
    if m.ring_free:
        K[q.ring, q.ring] += k_support / rbr2
        C[q.ring, q.ring] += c_support / rbr2
    if rotor:  # the shafts (dynamics/shafts.py)
        add_shaft_terms(config, m, q, mass, K, C)
    return np.diag(mass), K, C
