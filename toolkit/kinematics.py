"""Forward kinematics through yourdfpy, an URDF library independent of Pinocchio.

The URDF is parsed by :func:`toolkit.model.parse_urdf_xml` (safe lxml options) and the
parsed tree handed to yourdfpy, so yourdfpy never opens the file or a mesh itself.
"""

from __future__ import annotations

import numpy as np
import yourdfpy

from .closed_form import as_states
from .errors import InputError
from .model import RobotModel, parse_urdf_xml

__all__ = ["YourdfpyKinematics"]


class YourdfpyKinematics:
    """Frame positions by yourdfpy's scene graph. Joint order: yourdfpy's actuated joints,
    matched by name to the Pinocchio model's order."""

    def __init__(self, robot: RobotModel):
        root, _ = parse_urdf_xml(robot.urdf_path)
        self.urdf = yourdfpy.URDF(
            robot=yourdfpy.URDF._parse_robot(xml_element=root), build_scene_graph=True, load_meshes=False
        )
        names = list(self.urdf.actuated_joint_names)
        if sorted(names) != sorted(robot.joint_names):
            raise InputError(f"yourdfpy joints {names} differ from Pinocchio's {list(robot.joint_names)}")
        self._order = [names.index(n) for n in robot.joint_names]
        self.base = self.urdf.base_link
        self.tip_frame = robot.tip_frame

    def frame_position(self, q, frame: str | None = None) -> np.ndarray:
        """World position [m] of a link frame's origin, (3,) or (N, 3); q [rad] in model order;
        frame: a link name, default the model's tip frame."""
        q, single = as_states(q)
        frame = frame or self.tip_frame
        x = np.empty((q.shape[0], 3))
        cfg = np.empty(q.shape[1])
        for k in range(q.shape[0]):
            cfg[self._order] = q[k]
            self.urdf.update_cfg(cfg)
            x[k] = self.urdf.get_transform(frame, self.base)[:3, 3]
        return x[0] if single else x
