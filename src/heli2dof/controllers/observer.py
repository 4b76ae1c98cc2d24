"""Nonlinear disturbance observer (25)-(26) for the compound disturbance D(t) of (21).

Reading adopted (NOTES 1.4): (25) is algebraic,::

    D_hat = varrho + M_D x2                                   (25)
    varrho' = -M_D (B + N u_obs + D_hat) - W_hat^T H(X) + e2  (26)

so (26) is the only ODE and (27) follows. ``varrho(0)`` is chosen so that
``D_hat(0) = D_hat0`` (default 0).

``u_obs`` is the input the observer sees (NOTES 1.9):

* ``"commanded"`` (the paper as printed): the unsaturated ``u``. Then ``D`` contains
  ``N delta(u) = N (S(u) - u)`` (21) and ``D_hat`` learns it.
* ``"applied"``: the saturated ``S(u)``; ``D_hat`` then estimates the disturbance and
  model error only.
"""

from __future__ import annotations

from .._jit import kernel

#: Codes of the ``do_input`` option in the compiled kernels.
from ..codes import DO_INPUT_CODES  # noqa: F401 - re-exported: the observer input codes


@kernel
def observer_estimate(varrho, md, x2):
    """D_hat = varrho + M_D x2 (25) for one axis."""
    return varrho + md * x2


@kernel
def observer_rate(md, b, nu_obs, d_hat, wh, e2):
    """varrho' of (26) for one axis: ``-M_D (B + N u_obs + D_hat) - (W^T H) + e2``."""
    return -md * (b + nu_obs + d_hat) - wh + e2
