"""Model-based analysis of the two-link Scorbot of Han, Cheong & Lee (2013).

Pinocchio model of the bundled URDF, the paper's closed form (eq. 40) and a general planar
2R closed form, and the consistency checks between them. SI units throughout.
"""

from .errors import InputError, ModelStructureError, ToolkitError, UrdfError
from .model import RobotModel, bundled_urdf, load_model, require_planar_2r

__version__ = "0.1.0"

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
