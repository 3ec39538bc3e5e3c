"""Schema of the muscles' activation dynamics (``model.activation_dynamics``, issue 17)."""

from __future__ import annotations

from pydantic import Field

from biooc.scenario._base import Name, Positive, Spec


class MuscleActivationSpec(Spec):
    """Per-muscle overrides of ``model.activation_dynamics``; unset entries take the model's."""

    tau_act: Positive | None = Field(None, description="Activation time constant, s.")
    tau_deact: Positive | None = Field(None, description="Deactivation time constant, s.")
    initial: float | None = Field(None, ge=0, le=1, description="Activation at t = 0 (1).")


class ActivationDynamicsSpec(Spec):
    """First-order activation dynamics (:mod:`biooc.muscles.activation`): the neural
    excitations become the controls and the activations states at the nodes,
    ``da/dt = (e - a) / tau(e, a)`` with tau between ``tau_act`` (e > a) and ``tau_deact``."""

    tau_act: Positive = Field(0.015, description="Activation time constant, s.")
    tau_deact: Positive = Field(0.060, description="Deactivation time constant, s.")
    initial: float | None = Field(
        None, ge=0, le=1, description="Activation at t = 0 (1); default the lower activation bound."
    )
    muscles: dict[Name, MuscleActivationSpec] = Field(
        default_factory=dict, description="Muscle name -> overrides."
    )

    def resolved(self, name: str) -> tuple[float, float, float | None]:
        """(tau_act, tau_deact, initial or None) of one muscle, overrides applied."""
        o = self.muscles.get(name, MuscleActivationSpec())
        pick = [getattr(o, k) if getattr(o, k) is not None else getattr(self, k) for k in
                ("tau_act", "tau_deact", "initial")]  # fmt: skip
        return pick[0], pick[1], pick[2]
