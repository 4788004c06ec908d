"""A geometrically exact hub–beam model (planar ANCF cable elements in the floating frame).

- `ExactHubBeamModel` — the model: constant mass matrix, internal forces and consistent tangent,
  the rotating-frame inertial terms, the prescribed-motion and torque-driven equations, tip
  read-outs named as `hubbeam.HubBeamModel.tip`;
- `natural_frequencies` (also as `exact_natural_frequencies`) — frequencies linearised about the
  steady rotating state;
- `simulate_prescribed_exact`, `simulate_torque_exact` — time histories through hubbeam's
  integrator layer (`PrescribedExactProblem`, `TorqueExactProblem` are its residuals);
- `ANCFCable` — the element layer (strains, f_int, K_t in full ANCF coordinates); its element sweep
  runs compiled (`ancf_kernel`, numba) when the compiled loops are on.
"""

from .ancf import AXIAL_RULES, ANCFCable
from .model import ExactHubBeamModel
from .modal import ExactModalResult, natural_frequencies
from .dynamics import PrescribedExactProblem, TorqueExactProblem, simulate_prescribed_exact, simulate_torque_exact

exact_natural_frequencies = natural_frequencies

__all__ = ["AXIAL_RULES", "ANCFCable", "ExactHubBeamModel", "ExactModalResult", "natural_frequencies",
           "exact_natural_frequencies", "PrescribedExactProblem", "TorqueExactProblem", "simulate_prescribed_exact",
           "simulate_torque_exact"]
