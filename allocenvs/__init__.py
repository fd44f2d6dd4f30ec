"""allocenvs: control allocation in the action path of robot simulations.

``import allocenvs`` registers the Gymnasium ids (``DiffDrive-Alloc-v0``,
``ROV-Alloc-v0``, ``Quadrotor-Alloc-v0``, ...); the env modules themselves are
imported only when an id is made.  The allocation layer,
:mod:`allocenvs.allocation`, uses no gymnasium.

Importing it also sets scipy's bundled OpenBLAS (``scipy.libs``, which
``scipy.linalg`` and numba's linear algebra use; not numpy's) to one thread, so
that an env process stays on one core (:mod:`allocenvs.core.threads`): unless
``OPENBLAS_NUM_THREADS``, ``GOTO_NUM_THREADS`` or ``OMP_NUM_THREADS`` is set;
``ALLOCENVS_BLAS_THREADS=keep`` opts out.
"""

from .envs.registration import register_envs

#: the release (PEP 440); the one source of the distribution's version, which
#: pyproject.toml reads from here ([tool.setuptools.dynamic]); CHANGELOG.md lists the releases
__version__ = "0.1.0"

register_envs()

# one core per env process: scipy's bundled OpenBLAS on one thread (allocenvs.core.threads)
from .core.threads import setup_threads  # noqa: E402

setup_threads()
