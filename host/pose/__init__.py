"""3D pose from the identified LEDs (mode 3; the paper's Sect. III-C, Fig. 8; issue 6).

- ``layout``: LED layout files (LED id -> body-frame xyz in metres), validated with file:line errors;
- ``camera``: intrinsics and distortion (a camera JSON/YAML or the simulator's truth JSON);
- ``solve``: PnP with OpenCV (IPPE for coplanar layouts, both solutions kept and picked by
  reprojection error and continuity), one pose per time;
- ``track``: LED id -> image positions over time from a mode-3 receiver run;
- ``estimate``: the pose track of an event file; ``evaluate``: against the simulator's truth;
- ``plot``: a top view in the spirit of the paper's Fig. 8.
"""

from .errors import LayoutError, PoseError

__all__ = ["LayoutError", "PoseError"]
