"""xrae-jsbsim: a flight testbed for distributed LQR control of X-RAE1 formations.

Every module logs on ``logging.getLogger(__name__)``, a child of its layer's
logger (``xrae_jsbsim.sim``, ``xrae_jsbsim.mavlink``, ``xrae_jsbsim.plants``,
``xrae_jsbsim.campaigns``, ``xrae_jsbsim.analysis``, ...) under the package's
``xrae_jsbsim``. As a library it configures no handler: only a
:class:`logging.NullHandler` here, so that an application decides where the
records go (the ``xrae-jsbsim`` command line does: ``--log-level``).
"""

import logging

__all__ = ["__version__"]

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())
