"""robust_impedance: robust impedance control (VSMRC) of robot arms, on Pinocchio.

Implements Chan, Yao, Gao and Cheng, "Robust Impedance Control of Robot Manipulators":
a dynamic compensator z shapes the switching function s = ė + F1 e + F2 z so that the
sliding mode s = 0 is the desired impedance M_m ë + B_m ė + K_m e = -K_f (F - F_d), and a
switching term sized by element-wise bounds on the modelling errors drives s to zero in
finite time.

Start with :func:`load_robot` (any URDF arm) or :func:`paper_arm` (the paper's two-link),
state what is unknown with :class:`Uncertainty`, attach a :class:`VSMRCController`, and
:func:`simulate` it against an :class:`ElasticWall` or a :class:`RigidWall`; or run a shipped
scenario with :func:`run_scenario` (``robust-impedance list``).
"""

# The public names live in robust_impedance.api (docs/architecture.md lists the layers); they are
# loaded on first use, so that a bare import, the CLI's --help and --version stay light.
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from robust_impedance import compat as _compat
from robust_impedance._version import __version__ as __version__

if TYPE_CHECKING:  # what the names are, for type checkers and IDEs
    from robust_impedance.api import *  # noqa: F403
    from robust_impedance.api import __all__ as __all__

_compat.install()


def _api():
    """The public names' module, imported once (every layer with it, as the package always did)."""
    return importlib.import_module("robust_impedance.api")


def __getattr__(name: str) -> object:
    """The public names (:mod:`robust_impedance.api`), loaded on first use; 0.1's submodules as
    attributes (``ri.bounds``, ...): deprecated, see :mod:`robust_impedance.compat`.
    """
    if name.startswith("__") and name != "__all__":
        raise AttributeError(f"module 'robust_impedance' has no attribute {name!r}")
    api = _api()
    if name == "__all__" or name in api.__all__:
        value = getattr(api, name)
        globals()[name] = value
        return value
    if name in globals():  # a subpackage the api's imports brought in (ri.loop, ri.arm, ...)
        return globals()[name]
    return _compat.old_attribute(name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_api().__all__))
