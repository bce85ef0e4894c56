"""The energy ledger: the time integrals of every power flow, integrated with the state.

The kernel integrates, beside the state, the work of the input, the losses (armature and generator
resistances, the load, friction, mesh and ring-support damping, a PMSG's stator copper loss, a
compliant high-speed shaft's damping, integrated with the shaft's states), the
useful outputs (the load resistor, a PMSG converter's output into its DC link) and the work of excitations
prescribed in time (:data:`epicycle.dynamics.layout.LEDGER`). :class:`EnergyLedger` closes the
balance over a run: a consistent model stores exactly what flows in, to the integrator's tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from epicycle.dynamics.layout import (
    LEDGER,
    MOTOR_DC,
    P_FRIC_IN,
    P_FRIC_OUT,
    P_GEN_ON,
    P_MOTOR_KIND,
    P_RA,
    P_RG,
    P_RL,
    P_T_LOAD,
)


@njit(cache=True, inline="always")
def ledger_rates(
    p, dy, il: int, pw_in, ia, ig, w_in, w_out, pw_damp, pw_te, pw_par, pw_ring, pw_cu, pw_conv
) -> None:
    """Write the power flows (W) into ``dy[il:il + N_LEDGER]``, in :data:`LEDGER` order."""
    gen_on = p[P_GEN_ON] > 0.5
    dy[il + 0] = pw_in
    dy[il + 1] = p[P_RA] * ia * ia if int(p[P_MOTOR_KIND]) == MOTOR_DC else 0.0
    dy[il + 2] = p[P_RG] * ig * ig if gen_on else 0.0
    dy[il + 3] = p[P_RL] * ig * ig if gen_on else 0.0
    dy[il + 4] = p[P_T_LOAD] * w_out
    dy[il + 5] = p[P_FRIC_IN] * w_in * w_in + p[P_FRIC_OUT] * w_out * w_out
    dy[il + 6] = pw_damp
    dy[il + 7] = pw_te
    dy[il + 8] = pw_par
    dy[il + 9] = pw_ring
    dy[il + 12] = pw_cu  # il + 10, il + 11: the turbine's shaft damping and ideal generator (kernel)
    dy[il + 13] = pw_conv


@dataclass(frozen=True)
class EnergyLedger:
    """Energy balance over the run, J (time integrals of every power flow).

    ``residual = ΔE_stored − (input − outputs − losses + excitation work)``; a consistent model gives
    a residual at the integrator's tolerance. A positive residual is energy the equations created.
    """

    input_work: float
    armature_loss: float
    generator_armature_loss: float
    load_resistor_energy: float
    load_torque_work: float
    friction_loss: float
    mesh_damping_loss: float
    transmission_error_work: float
    stiffness_variation_work: float
    ring_support_loss: float
    stored_energy_change: float
    # a turbine's and a PMSG's (results saved before them have none)
    shaft_damping_loss: float = 0.0
    generator_output: float = 0.0
    stator_copper_loss: float = 0.0
    converter_output: float = 0.0
    # a compliant high-speed shaft's damping, and its spring's energy change: a part of
    # stored_energy_change (with the generator's kinetic energy), shown apart, not added again
    hss_damping_loss: float = 0.0
    hss_spring_energy_change: float = 0.0

    @classmethod
    def from_channels(cls, ch: dict[str, np.ndarray]) -> EnergyLedger:
        values = {name: float(ch[f"energy_{name}"][-1]) for name in LEDGER}
        if "energy_hss_damping_loss" in ch:
            values["hss_damping_loss"] = float(ch["energy_hss_damping_loss"][-1])
            spring = ch["hss_spring_energy"]
            values["hss_spring_energy_change"] = float(spring[-1] - spring[0])
        return cls(**values, stored_energy_change=float(ch["energy_stored"][-1]))

    @property
    def net_inflow(self) -> float:
        """Energy that entered minus energy that left or was dissipated, J."""
        return (
            self.input_work
            - self.armature_loss
            - self.generator_armature_loss
            - self.load_resistor_energy
            - self.load_torque_work
            - self.friction_loss
            - self.mesh_damping_loss
            - self.ring_support_loss
            - self.shaft_damping_loss
            - self.generator_output
            - self.stator_copper_loss
            - self.converter_output
            - self.hss_damping_loss
            + self.transmission_error_work
            + self.stiffness_variation_work
        )

    @property
    def residual(self) -> float:
        """ΔE_stored − net inflow, J."""
        return self.stored_energy_change - self.net_inflow

    @property
    def relative_residual(self) -> float:
        """Residual over the input work (or over the largest flow when there is no input)."""
        scale = max(
            abs(self.input_work),
            abs(self.stored_energy_change),
            abs(self.transmission_error_work),
            abs(self.stiffness_variation_work),
            1e-300,
        )
        return self.residual / scale

    def as_dict(self) -> dict[str, float]:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d.update(net_inflow=self.net_inflow, residual=self.residual, relative_residual=self.relative_residual)
        return d
