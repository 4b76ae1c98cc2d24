"""The simulation loop: the compiled closed loop (``loop``), the entry point
:func:`heli2dof.simulate` (``simulate``) and the result files of a run (``results``)."""
