"""Analyses of runs and of the plant: metrics, the paper's claims, controller-free
feasibility (certificate, optimal control), PID/LQR tuning, multi-controller comparison."""
