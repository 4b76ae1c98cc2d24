"""Controllers: one module per law and a registry.

``backstepping`` is the paper's design (virtual control (38), DSC filter (40), law (45))
with its approximators (``approximators``: RBF network (12), adaptive law (46)) and
disturbance observer (``observer``: (25)-(26)); ``atvblf`` the Tee-Ren-Ge comparison
barrier; ``linear`` the PID and LQR baselines; ``mpc`` the preview controller; ``user`` the
interface of your own; ``registry`` maps ``controller.law`` to them. The named configurations
that ``heli2dof compare`` runs are in :mod:`heli2dof.analysis.named_controllers`.
"""
