"""xrae-jsbsim: a flight testbed for distributed LQR control of X-RAE1 formations."""

__all__ = ["__version__"]

__version__ = "0.1.0"
