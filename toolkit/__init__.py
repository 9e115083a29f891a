"""Model-based analysis of the two-link Scorbot of Han, Cheong & Lee (2013).

Pinocchio model of the bundled URDF, the paper's closed form (eq. 40) and a general planar
2R closed form, and the consistency checks between them. SI units throughout.
"""

from .errors import InputError, ModelStructureError, ToolkitError, UrdfError

__version__ = "0.1.0"

_LAZY = {"RobotModel", "bundled_urdf", "load_model", "require_planar_2r"}  # from .model (imports Pinocchio)


def __getattr__(name):  # PEP 562: ``import toolkit`` stays light (``scorbot --version``, Ctrl-C at start-up)
    if name in _LAZY:
        from . import model

        return getattr(model, name)
    raise AttributeError(f"module 'toolkit' has no attribute {name!r}")


__all__ = [
    "__version__",
    "InputError",
    "ModelStructureError",
    "RobotModel",
    "ToolkitError",
    "UrdfError",
    "bundled_urdf",
    "load_model",
    "require_planar_2r",
]
