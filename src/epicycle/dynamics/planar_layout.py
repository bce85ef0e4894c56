"""Named layouts of the planar model (:mod:`epicycle.dynamics.planar`): :class:`PlanarLayout` (its
named coordinates) and :class:`ResponseLayout` (the state and parameter vector of its response
kernel, :mod:`epicycle.dynamics.planar_response`). :mod:`epicycle.dynamics.layout` re-exports them.
"""

from __future__ import annotations

from dataclasses import dataclass

#: The central members of the planar model, in coordinate order, and each body's coordinates.
CENTRAL = ("carrier", "ring", "sun")
PLANET_DOF = ("radial", "tangential", "u")
CENTRAL_DOF = ("x", "y", "u")


@dataclass(frozen=True)
class PlanarLayout:
    """Positions of the named coordinates of the planar model: carrier, ring, sun, then planets.

    ``ring_free``: the ring has its rotation ``u_r`` (torsional support); otherwise only ``x_r, y_r``.
    """

    n_planets: int
    ring_free: bool = True

    def _start(self, member: str) -> int:
        ring = 3 if self.ring_free else 2
        if member == "carrier":
            return 0
        if member == "ring":
            return 3
        if member == "sun":
            return 3 + ring
        j = int(member.removeprefix("planet_")) - 1
        if not (member.startswith("planet_") and 0 <= j < self.n_planets):
            raise KeyError(f"no member {member!r} in a planar model of {self.n_planets} planets")
        return 6 + ring + 3 * j

    def index(self, member: str, dof: str) -> int:
        """Position of ``dof`` ("x", "y", "u"; planets: "radial", "tangential", "u") of ``member``
        ("carrier", "ring", "sun", "planet_1" …)."""
        dofs = CENTRAL_DOF if member in CENTRAL else PLANET_DOF
        if dof not in dofs or (member == "ring" and dof == "u" and not self.ring_free):
            raise KeyError(f"{member} has no coordinate {dof!r}")
        return self._start(member) + dofs.index(dof)

    def member(self, name: str) -> list[int]:
        """The positions of every coordinate of ``name``."""
        dofs = CENTRAL_DOF if name in CENTRAL else PLANET_DOF
        if name == "ring" and not self.ring_free:
            dofs = dofs[:2]
        return [self.index(name, d) for d in dofs]

    @property
    def planets(self) -> list[str]:
        return [f"planet_{j + 1}" for j in range(self.n_planets)]

    @property
    def size(self) -> int:
        return 3 * (3 + self.n_planets) - (0 if self.ring_free else 1)

    @property
    def names(self) -> tuple[str, ...]:
        out = []
        for m in (*CENTRAL, *self.planets):
            dofs = CENTRAL_DOF if m in CENTRAL else PLANET_DOF
            out += [f"{m}_{d}" for d in dofs if not (m == "ring" and d == "u" and not self.ring_free)]
        return tuple(out)


#: Header of the planar response kernel's parameter vector, in order (``R_<NAME>`` is each index).
RESPONSE_HEADER = (
    "n_state",
    "n_par",
    "n_q",
    "n_meshes",
    "mesh_rate",
    "stiffness_model",
    "stiffness_variation",
    "stiffness_phase",
    "transition_width",
    "n_bearing_defects",
)
R_NSTATE, R_NPAR, R_NQ, R_NMESH, R_RATE, R_KMODEL, R_KVAR, R_KPHASE, R_WIDTH, R_NDEFECT = range(10)
#: The ledger's integrals, in state order.
RESPONSE_LEDGER = ("external_work", "damping_loss", "stiffness_variation_work", "transmission_error_work",
                   "bearing_defect_work")  # the last: ∂ΔV/∂t of dynamics/bearing_defects.py
#: per mesh: k_mean, cycle offset, duty, transmission error (amplitude m, order, phase rad); then
#: its row b (n_q numbers)
MESH_WIDTH = 6
DEFECT_WIDTH = 10  #: per bearing defect, then its two rows: dynamics/bearing_defects.py


@dataclass(frozen=True)
class ResponseLayout:
    """Positions in the response state ``[q, q̇, ledger]`` for ``n_q`` coordinates, and the parameter
    vector's blocks: header, masses, forces, ``K_c``, ``C``, ``Ω·G`` (dense, row-major), meshes."""

    n_q: int

    @property
    def displacements(self) -> slice:
        return slice(0, self.n_q)

    @property
    def velocities(self) -> slice:
        return slice(self.n_q, 2 * self.n_q)

    @property
    def ledger(self) -> slice:
        return slice(2 * self.n_q, 2 * self.n_q + len(RESPONSE_LEDGER))

    @property
    def size(self) -> int:
        return 2 * self.n_q + len(RESPONSE_LEDGER)

    def blocks(self, n_meshes: int, n_defects: int = 0) -> dict[str, int]:
        """Offsets of the parameter blocks (the bearing defects' after the meshes'; each
        ``DEFECT_WIDTH + 2·n_q`` numbers, :mod:`epicycle.dynamics.bearing_defects`)."""
        n = self.n_q
        mass = len(RESPONSE_HEADER)
        out = {"mass": mass, "force": mass + n, "stiffness": mass + 2 * n}
        out["damping"] = out["stiffness"] + n * n
        out["gyroscopic"] = out["damping"] + n * n
        out["meshes"] = out["gyroscopic"] + n * n
        out["bearing_defects"] = out["meshes"] + n_meshes * (MESH_WIDTH + n)
        out["end"] = out["bearing_defects"] + n_defects * (DEFECT_WIDTH + 2 * n)
        return out
