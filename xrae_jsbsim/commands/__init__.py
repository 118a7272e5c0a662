"""Subcommands of the ``xrae-jsbsim`` CLI, one module each (see :mod:`xrae_jsbsim.cli`)."""
