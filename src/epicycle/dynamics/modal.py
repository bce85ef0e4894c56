"""Modal analysis of the torsional planetary model: modes, classification, sensitivities, resonances.

The matrices are those of the time-domain model (:func:`epicycle.dynamics.model.linear_matrices`): same
coordinates ``q = [u_c, u_s, u_1 … u_N (, u_r)]`` (a turbine's rotor ``u_R`` and, behind a compliant
high-speed shaft, its generator ``u_g`` after them: :mod:`epicycle.dynamics.shafts`), same
parameters, mean mesh stiffness (the model linearised about its operating point: in contact, no
separation). Undamped modes solve ``K·φ = ω²·M·φ`` (mass-normalised φ); damped modes are the
eigenvalues of the first-order system with the mesh damping model C.

Mode types (Lin & Parker 1999, torsional reduction; physics-notes §4): *rigid body* (ω = 0, sun and
carrier free, ring fixed: the kinematic ratio), *rotational* (all planets move alike; three with a
fixed ring), *planet* (``u_c = u_s = u_r = 0``, ``Σ u_n = 0``; multiplicity N − 1 at
``sqrt((k_sp + k_rp)/(I_p/r_bp²))/2π``, independent of N).

Examples
--------
>>> from epicycle.config import load_preset
>>> res = modes(load_preset("dtu-5mw"))
>>> [(m.type, m.multiplicity) for m in res.groups()]
[('rigid body', 1), ('rotational', 1), ('planet', 2), ('rotational', 1)]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from epicycle.config import Config, validate_config
from epicycle.dynamics.layout import LinearLayout
from epicycle.dynamics.mode import CampbellResult, Mode, check_campbell
from epicycle.dynamics.model import build_model, linear_inputs, linear_matrices, mesh_rows, without_excitation
from epicycle.dynamics.shafts import shaft_energies
from epicycle.plotting import new_figure
from epicycle.results import Result

_RIGID_TOL = 1e-12  # λ/λ_max below which a mode is a rigid-body mode (numerical zeros: ~1e-16)
_DEGENERATE_TOL = 1e-7  # relative spacing of eigenvalues treated as repeated


@dataclass(frozen=True)
class Sensitivity:
    """``df_i/dp`` (Hz per unit of p) and the relative ``(p/f_i)·df_i/dp`` for each parameter."""

    parameters: dict[str, float]  # name -> nominal value
    derivatives: dict[str, np.ndarray]  # name -> df/dp per mode (NaN for rigid-body modes)

    def relative(self, name: str, frequencies: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.parameters[name] * self.derivatives[name] / frequencies

    def as_dict(self, frequencies: np.ndarray) -> dict:
        return {
            name: {
                "value": self.parameters[name],
                "df_dp_hz": [None if not np.isfinite(x) else float(x) for x in self.derivatives[name]],
                "relative": [
                    None if not np.isfinite(x) else float(x) for x in self.relative(name, frequencies)
                ],
            }
            for name in self.parameters
        }


@dataclass(frozen=True, eq=False)
class ModalResult(Result):
    """Modes of a configuration with the matrices they came from.

    ``b_sun`` and ``b_ring`` are the mesh-deflection rows (:func:`epicycle.dynamics.model.mesh_rows`),
    ``ratio`` the model's speed ratio and ``radii`` the radii of the translational coordinates.
    """

    kind = "modes"

    modes: tuple[Mode, ...]
    coordinates: tuple[str, ...]
    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    config: Config
    b_sun: np.ndarray = field(repr=False)
    b_ring: np.ndarray = field(repr=False)
    ratio: float = 1.0
    radii: dict[str, float] = field(default_factory=dict)

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.array([m.frequency_hz for m in self.modes])

    def groups(self) -> list[Mode]:
        """The first mode of each group of repeated modes."""
        seen, out = set(), []
        for m in self.modes:
            if m.group not in seen:
                seen.add(m.group)
                out.append(m)
        return out

    def sensitivity(self) -> Sensitivity:
        """Derivatives of every natural frequency with respect to mesh stiffnesses and inertias.

        For a simple mode ``dλ/dp = φᵀ(∂K/∂p − λ·∂M/∂p)φ``; for a repeated mode the derivatives are
        the eigenvalues of that matrix projected on the mode's subspace (a perturbation that breaks
        the symmetry, such as one planet's mesh, splits them). ``df = dλ/(8π²·f)``.
        """
        b_s, b_r, radii = self.b_sun, self.b_ring, self.radii
        n = b_s.shape[0]
        size = self.M.shape[0]
        dk, dm, values = {}, {}, {}
        gs, mesh = self.config.gear_set, self.config.mesh
        values["sun_stiffness"], dk["sun_stiffness"] = mesh.sun_stiffness, b_s.T @ b_s
        values["ring_stiffness"], dk["ring_stiffness"] = mesh.ring_stiffness, b_r.T @ b_r
        for j in range(n):
            values[f"sun_mesh_{j + 1}"] = mesh.sun_stiffness
            dk[f"sun_mesh_{j + 1}"] = np.outer(b_s[j], b_s[j])
            values[f"ring_mesh_{j + 1}"] = mesh.ring_stiffness
            dk[f"ring_mesh_{j + 1}"] = np.outer(b_r[j], b_r[j])

        def unit(idx: list[int], r: float) -> np.ndarray:
            a = np.zeros((size, size))
            a[idx, idx] = 1.0 / r**2
            return a

        dt = self.config.drivetrain
        hss = dt is not None and dt.hss_stiffness is not None
        ring_free = self.config.gear_set.ring_support == "torsional"
        q = LinearLayout(n, ring_free, self.config.rotor is not None, hss)
        values["sun_inertia"], dm["sun_inertia"] = gs.sun_inertia, unit([q.sun], radii["sun"])
        values["carrier_inertia"] = gs.carrier_inertia
        dm["carrier_inertia"] = unit([q.carrier], radii["carrier"])
        values["planet_inertia"], dm["planet_inertia"] = (
            gs.planet_inertia,
            unit(list(range(size))[q.planets], radii["planet"]),
        )
        if q.ring_free:
            values["ring_inertia"], dm["ring_inertia"] = gs.ring_inertia, unit([q.ring], radii["ring"])
            values["ring_support_stiffness"] = gs.ring_support_stiffness
            dk["ring_support_stiffness"] = unit([q.ring], radii["ring"])
        freqs = self.frequencies_hz
        out = {}
        for name in values:
            d_k = dk.get(name, np.zeros((size, size)))
            d_m = dm.get(name, np.zeros((size, size)))
            deriv = np.full(len(self.modes), np.nan)
            for g in {m.group for m in self.modes}:
                members = [m for m in self.modes if m.group == g]
                if members[0].type == "rigid body":
                    continue
                lam = (2 * math.pi * members[0].frequency_hz) ** 2
                phi = np.column_stack([m.shape for m in members])
                dl = np.linalg.eigvalsh(phi.T @ (d_k - lam * d_m) @ phi)
                for m, d in zip(members, np.sort(dl), strict=True):
                    deriv[m.index] = d / (8 * math.pi**2 * freqs[m.index])
            out[name] = deriv
        return Sensitivity(values, out)

    def campbell(
        self, speed_range_rpm: tuple[float, float], harmonics: int = 6, points: int = 200
    ) -> CampbellResult:
        """Mesh-harmonic excitation lines against input speed and their crossings with the modes."""
        gs = self.config.gear_set
        lo, hi = check_campbell(speed_range_rpm, harmonics)
        drive_carrier = self.config.model.drive == "carrier"
        ratio = self.ratio
        # mesh frequency per input rpm: f_m = Z_r·f_c
        per_rpm = gs.ring_teeth / 60.0 * (1.0 if drive_carrier else 1.0 / ratio)
        in_phase = self.config.mesh.phasing == "in_phase"
        rot = (
            set(range(1, harmonics + 1))
            if in_phase
            else {h for h in range(1, harmonics + 1) if (h * gs.sun_teeth) % gs.n_planets == 0}
        )
        crossings = []
        groups = self.groups()
        for h in range(1, harmonics + 1):
            for m in groups:
                if m.type == "rigid body":
                    continue
                speed = m.frequency_hz / (h * per_rpm)
                if lo <= speed <= hi:
                    excited = (h in rot) if m.type == "rotational" else (m.type == "planet" and h not in rot)
                    crossings.append(
                        {
                            "harmonic": h,
                            "mode_group": m.group,
                            "type": m.type,
                            "frequency_hz": m.frequency_hz,
                            "multiplicity": m.multiplicity,
                            "speed_rpm": speed,
                            "excited": bool(excited),
                        }
                    )
        crossings.sort(key=lambda c: c["speed_rpm"])
        return CampbellResult(
            np.linspace(lo, hi, points),
            per_rpm,
            harmonics,
            sorted(rot),
            self.groups(),
            crossings,
            self.config.name,
        )

    def as_dict(self) -> dict:
        return {
            "frequencies_hz": self.frequencies_hz.tolist(),
            "coordinates": list(self.coordinates),
            "modes": [m.as_dict() for m in self.modes],
            "matrices": {"M": self.M.tolist(), "K": self.K.tolist(), "C": self.C.tolist()},
            "mesh_rows": {"sun": self.b_sun.tolist(), "ring": self.b_ring.tolist()},
            "ratio": self.ratio,
            "radii": self.radii,
            "config": self.config.model_dump(mode="json"),
        }

    @classmethod
    def from_dict(cls, data: dict) -> ModalResult:
        mats = data["matrices"]
        return cls(
            modes=tuple(Mode.from_dict(m) for m in data["modes"]),
            coordinates=tuple(data["coordinates"]),
            M=np.asarray(mats["M"], dtype=float),
            K=np.asarray(mats["K"], dtype=float),
            C=np.asarray(mats["C"], dtype=float),
            config=validate_config(data["config"]),
            b_sun=np.asarray(data["mesh_rows"]["sun"], dtype=float),
            b_ring=np.asarray(data["mesh_rows"]["ring"], dtype=float),
            ratio=float(data["ratio"]),
            radii={k: float(v) for k, v in data["radii"].items()},
        )

    def plot(self, groups: int | None = None):
        """Mode shapes, one panel per group of repeated modes (its first mode), as bars over the
        translational coordinates; returns a Figure."""
        shown = [m for m in self.groups() if m.type != "rigid body"][:groups]
        fig = new_figure(9, 1.8 * max(len(shown), 1) + 0.6)
        axes = fig.subplots(max(len(shown), 1), 1, sharex=True, squeeze=False)[:, 0]
        x = np.arange(len(self.coordinates))
        for ax, m in zip(axes, shown, strict=False):
            shape = m.shape / max(np.abs(m.shape).max(), 1e-300)
            ax.bar(x, shape, color="C3" if m.type == "planet" else "C0")
            ax.axhline(0.0, color="0.5", lw=0.5)
            mult = f" (×{m.multiplicity})" if m.multiplicity > 1 else ""
            ax.set_ylabel(f"{m.frequency_hz:.4g} Hz\n{m.type}{mult}", fontsize=8)
        axes[-1].set_xticks(x, self.coordinates, fontsize=8)
        fig.suptitle(f"{self.config.name or 'configuration'}: mode shapes (normalised)", fontsize=10)
        fig.tight_layout()
        return fig


def _classify(phi: np.ndarray, q: LinearLayout, lam: float, lam_max: float) -> str:
    if lam < _RIGID_TOL * lam_max:
        return "rigid body"
    n = q.n_planets
    planets = phi[q.planets]
    others = np.delete(phi, np.arange(phi.size)[q.planets])
    scale = np.abs(phi).max()
    if np.abs(others).max() < 1e-6 * scale and abs(planets.sum()) < 1e-6 * scale * n:
        return "planet"
    if np.ptp(planets) < 1e-6 * scale:
        return "rotational"
    return "mixed"


def modes(config: Config) -> ModalResult:
    """Natural frequencies, mode shapes, types, strain energies and damping of ``config``.

    Parameters
    ----------
    config : Config

    Returns
    -------
    ModalResult
    """
    inputs = linear_inputs(config)
    model = build_model(without_excitation(config), inputs)
    n = model.n_planets
    rotor = model.turbine is not None
    q = LinearLayout(n, model.ring_free, rotor, model.hss_on)
    geo = model.geometry
    M, K, C = linear_matrices(config, inputs)
    cos_s, cos_r = math.cos(geo.alpha_sun), math.cos(geo.alpha_ring)
    b_s, b_r = mesh_rows(n, cos_s, cos_r, model.ring_free, rotor, model.hss_on)
    (k_s, k_r), (k_support, _) = model.mesh_stiffness, model.ring_support
    lam, phi = scipy.linalg.eigh(K, M)
    lam_max = max(abs(lam).max(), 1e-300)
    lam = np.where(np.abs(lam) < _RIGID_TOL * lam_max, 0.0, lam)
    freqs = np.sqrt(np.maximum(lam, 0.0)) / (2 * math.pi)
    # groups of repeated eigenvalues
    groups = np.zeros(lam.size, dtype=int)
    for i in range(1, lam.size):
        close = abs(lam[i] - lam[i - 1]) <= _DEGENERATE_TOL * max(abs(lam[i]), _RIGID_TOL * lam_max)
        groups[i] = groups[i - 1] if close else groups[i - 1] + 1
    # damped modes: eigenvalues of the first-order system, matched by frequency
    size = M.shape[0]
    minv = np.linalg.inv(M)
    a = np.block([[np.zeros((size, size)), np.eye(size)], [-minv @ K, -minv @ C]])
    ev = np.linalg.eigvals(a)
    osc = ev[ev.imag > 1e-9 * math.sqrt(lam_max)]
    mesh_k = {f"sun_mesh_{j + 1}": (k_s, b_s[j]) for j in range(n)}
    mesh_k.update({f"ring_mesh_{j + 1}": (k_r, b_r[j]) for j in range(n)})
    out = []
    for g in np.unique(groups):
        idx = np.flatnonzero(groups == g)
        energies: dict[str, float] = {}
        for i in idx:
            # a rigid-body mode stores no strain energy: its K-norm is rounding noise
            total = phi[:, i] @ K @ phi[:, i] if lam[i] > 0 else 0.0
            for name, (k, b) in mesh_k.items():
                energies[name] = energies.get(name, 0.0) + (
                    k * (b @ phi[:, i]) ** 2 / total if total > 0 else 0.0
                )
            if model.ring_free:
                e_ring = k_support / geo.r_br**2 * phi[q.ring, i] ** 2
                energies["ring_support"] = energies.get("ring_support", 0.0) + (
                    e_ring / total if total > 0 else 0.0
                )
            if rotor:  # the shafts' shares (dynamics/shafts.py)
                for name, e_shaft in shaft_energies(model, q, phi[:, i], total).items():
                    energies[name] = energies.get(name, 0.0) + e_shaft
        energies = {k: float(v / idx.size) for k, v in energies.items()}  # basis-independent for repeats
        for i in idx:
            w = 2 * math.pi * freqs[i]
            if w > 0 and osc.size:
                j = int(np.argmin(np.abs(np.abs(osc) - w)))
                lam_d = osc[j]
                fd, zeta = abs(lam_d.imag) / (2 * math.pi), -lam_d.real / abs(lam_d)
            else:
                fd, zeta = 0.0, math.nan
            out.append(
                Mode(
                    int(i),
                    float(freqs[i]),
                    _classify(phi[:, i], q, lam[i], lam_max),
                    int(idx.size),
                    int(g),
                    phi[:, i].copy(),
                    energies,
                    float(fd),
                    float(zeta),
                )
            )
    radii = {"carrier": geo.r_c, "sun": geo.r_bs, "planet": geo.r_bp, "ring": geo.r_br}
    radii |= {"rotor": geo.r_c} if rotor else {}
    if model.hss_on:  # u_g = r_out·θ_g/G: the generator's radius in these coordinates
        radii["generator"] = (geo.r_bs if model.drive_carrier else geo.r_c) / model.turbine.gear_ratio
    return ModalResult(tuple(out), q.names, M, K, C, config, b_s, b_r, geo.ratio, radii)
