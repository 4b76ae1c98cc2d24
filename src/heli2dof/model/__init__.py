"""The physics and the constraint: plant (1)-(8), reference x_d, time shift (16), barrier (18).

Everything here is a pure function over numpy arrays (numba kernels), shared by the
simulator, the feasibility checks, the optimal control and the interop layer.
"""
