"""The enumerated codes shared by the scenario configuration and the compiled laws.

The configuration (``scenario``) validates ``controller.law``, ``controller.basis``,
``controller.barrier`` and ``controller.do_input`` against these tables, and the laws
(``controllers``) encode the same choices into their parameter vectors. Both layers read
them here, at the bottom of the stack, so that validating a scenario loads no compiled law.
"""

from __future__ import annotations

import numpy as np

#: The two axes, in the order of every per-axis array: pitch (Theta, x_11) and yaw (Psi, x_12).
AXES = ("pitch", "yaw")

#: ``controller.law``: the compiled laws of :data:`heli2dof.controllers.registry.LAWS`, in
#: registry order (a test checks the registry has exactly these keys).
LAW_NAMES = ("backstepping", "pid", "lqr", "smc", "mpc", "rl")

#: ``controller.basis``: the approximator of the uncertainty, RBF network (12) or FLS, coded in p.
BASIS_CODES = {"rbf": 0, "fls": 1}
#: ``controller.barrier``: the time-shifted barrier (28), the ATVBLF barrier, or none, coded in p.
BARRIER_CODES = {"time_shift": 0, "atvblf": 1, "none": 2}
#: ``controller.do_input``: the disturbance observer (14) driven by the commanded or the applied input.
DO_INPUT_CODES = {"commanded": 0, "applied": 1}

#: Dimension of the network input X = [x1, x2, x_d, x_d'] (two axes each).
INPUT_DIM = 8


def diagonal_centres(nodes: int, low: float = -1.0, high: float = 1.0, dim: int = INPUT_DIM) -> np.ndarray:
    """Centres ``c_q = v_q (1, ..., 1)``, ``v_q = linspace(low, high, nodes)``; shape ``(nodes, dim)``.

    The RBF centres of (12) along the diagonal of the input space (NOTES: the paper gives
    their range, not their layout).
    """
    if nodes < 2:
        raise ValueError(f"network.nodes must be >= 2 (j > 1 in Lemma 1), got {nodes}")
    if not high > low:
        raise ValueError(f"network.centre_max ({high}) must exceed network.centre_min ({low})")
    v = np.linspace(low, high, nodes)
    return np.ascontiguousarray(np.repeat(v[:, None], dim, axis=1))
