"""Control design for X-RAE1 formations: graphs, LQR, distributed LQR, integral action.

This package depends on numpy, scipy, python-control and networkx only; it
never imports :mod:`xrae_jsbsim`.
"""
