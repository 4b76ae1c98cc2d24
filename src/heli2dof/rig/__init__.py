"""Running a controller against a rig in real time (``heli2dof rig``, ``heli2dof twin``).

A layer above :mod:`heli2dof.sim`: it reuses the loop's components (the compiled plant, the
sensor, the controllers) and adds the wall clock. :mod:`.runtime` is the real-time runner,
:mod:`.supervisor` its safety supervisor, :mod:`.protocol` the UDP protocol of the digital twin
(:mod:`.twin`, a separate process), :mod:`.io` the rig interfaces (the twin, Quanser's AERO 2).
"""
