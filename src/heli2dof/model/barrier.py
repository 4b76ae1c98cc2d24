"""The adjusted barrier function xi (18) and its partial derivatives (33).

Per axis, with the shifted error ``theta = omega z`` (17)::

    xi = Q_f Q_g z / ((Q_g + theta) (Q_f - theta))                    (18)

finite exactly on the admissible set ``-Q_g < theta < Q_f`` (NOTES 1.2: the sentence
after (18) swaps the two bounds). Its time derivative is (33)::

    xi' = beta z' + epsilon omega' - psi Q_f' + gamma Q_g'

with the partials derived here from (18) rather than copied (NOTES 1.3: the printed
epsilon carries a spurious ``Q_f^2``). With ``den = (Q_g + theta)(Q_f - theta)``::

    beta    = d xi/d z     =  Q_f Q_g (Q_f Q_g + theta^2) / den^2
    epsilon = d xi/d omega = -Q_f Q_g z^2 (Q_f - Q_g - 2 theta) / den^2
    psi     = -d xi/d Q_f  =  Q_g theta z (Q_g + theta) / den^2
    gamma   = d xi/d Q_g   =  Q_f theta z (Q_f - theta) / den^2

They are tested against finite differences in ``tests/test_barrier.py``.
"""

from __future__ import annotations

from .._jit import kernel


@kernel
def barrier_margin(z, omega, q_f, q_g):
    """Signed distance of ``theta = omega z`` to the nearer end of ``(-Q_g, Q_f)``.

    Positive inside the admissible set; ``-margin`` is by how much it is violated.
    """
    theta = omega * z
    return min(q_f - theta, theta + q_g)


@kernel
def barrier(z, omega, q_f, q_g):
    """Barrier function xi of (18) for one axis (finite only where the margin is > 0)."""
    theta = omega * z
    return q_f * q_g * z / ((q_g + theta) * (q_f - theta))


@kernel
def barrier_partials(z, omega, q_f, q_g):
    """Partial derivatives ``(beta, epsilon, psi, gamma)`` of (18), as in (33)."""
    theta = omega * z
    den = (q_g + theta) * (q_f - theta)
    den2 = den * den
    beta = q_f * q_g * (q_f * q_g + theta * theta) / den2
    epsilon = -q_f * q_g * z * z * (q_f - q_g - 2.0 * theta) / den2
    psi = q_g * theta * z * (q_g + theta) / den2
    gamma = q_f * theta * z * (q_f - theta) / den2
    return beta, epsilon, psi, gamma
