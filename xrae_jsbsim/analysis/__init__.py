"""Analysis on any plant through its derivative model.

:mod:`.trim` (straight and level trim), :mod:`.linearize` (central finite
differences about an operating point), :mod:`.identify` (the aircraft's
coefficients from model (3)) and :mod:`.crosscheck` (JSBSim against the
native plant). Imports plants and the ground floor only.
"""
