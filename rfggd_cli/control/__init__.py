"""Dynamics, certificates (barriers, Lyapunov functions) and the CBF-CLF-QP builder."""
