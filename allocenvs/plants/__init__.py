"""Pure physics of the robots: frozen parameter dataclasses and pure functions.

Each module has a ``...Params`` frozen dataclass with the dissertation's values
as defaults, ``effectiveness(...)`` (the matrix ``B`` with ``nu = B u``) and
``dynamics(...)`` (the state derivative), plus a compiled integrator step where
an environment needs speed.  Nothing here holds state or imports gymnasium;
the environments in :mod:`allocenvs.envs` own state, RNG and integration.
"""
