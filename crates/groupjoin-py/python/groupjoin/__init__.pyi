"""Type stubs of the groupjoin bindings."""

from os import PathLike
from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

Vertex = Sequence[float]
Obstacle = Union[Tuple[float, float, float], Sequence[Vertex]]

class JoinGoal:
    """The answer to one query."""

    @property
    def group(self) -> list[int]:
        """The grounded group's member ids."""
    @property
    def topology(self) -> Optional[str]:
        """"queue", "conversation" or "audience"."""
    @property
    def topology_probs(self) -> Optional[npt.NDArray[np.float32]]:
        """Probabilities of queue, conversation, audience."""
    @property
    def hypotheses(self) -> list[Tuple[list[int], float]]:
        """Every ranked candidate as (members, score), best first."""
    @property
    def poses(self) -> npt.NDArray[np.float64]:
        """(K, 4): x, y, yaw, energy per pose, lowest energy first."""
    @property
    def checks(self) -> list[str]:
        """Per pose of poses: "valid", the rule it breaks ("heading", "occluded", ...),
        or "unchecked" when the topology is unknown."""
    @property
    def energy_map(self) -> npt.NDArray[np.float32]:
        """(size, size): energy per cell [iy, ix], NaN outside free space."""
    @property
    def extent(self) -> npt.NDArray[np.float64]:
        """(4, 2): the map's world corners, cells (0,0), (size,0), (size,size), (0,size)."""
    @property
    def timings(self) -> dict[str, float]:
        """Wall time per stage, milliseconds."""
    @property
    def grounding(self) -> Optional[Tuple[float, str]]:
        """(probability, status): the calibrated probability that group is exactly the
        group asked for, and "ok" or "no_group_fits" (then group and poses are empty)."""
    def to_dict(self) -> dict[str, Any]:
        """The groupjoin.result/1 record."""
    def save_picture(self, path: Union[str, PathLike[str]]) -> None:
        """Draws the answer over the whole scene: SVG for a .svg path, PNG otherwise.

        Shows the instruction, the grounded group and the best other candidates with
        their scores, the energy map with a colour bar, the numbered modes, the samples,
        the robot, a legend and a metre scale bar. Raises OSError when the file cannot
        be written.
        """

class Pipeline:
    """The models, loaded once; threads may share one (the GIL is released per query)."""

    def __init__(self, weights: Optional[Union[str, PathLike[str]]] = None) -> None:
        """Load from a weights folder; None finds the default weights."""
    def join_scene(
        self, scene: Union[str, PathLike[str], dict[str, Any]], samples: int = 0, seed: int = 0
    ) -> dict[str, Any]:
        """Answer a groupjoin.scene/1 file or dict with its groupjoin.result/1 record."""
    def join_goal(
        self,
        people: npt.ArrayLike,
        instruction: str,
        robot: Tuple[float, float, float] = (0.0, 0.0, 0.0),
        obstacles: Optional[Sequence[Obstacle]] = None,
        landmarks: Optional[Sequence[Tuple[str, Sequence[Vertex]]]] = None,
        samples: int = 0,
        seed: int = 0,
        ids: Optional[Sequence[int]] = None,
        robot_radius: float = 0.3,
    ) -> JoinGoal:
        """Ground the group `instruction` names among `people` ((N, 3) x, y, yaw with NaN
        for an unknown facing, or (N, 2)) and predict where to join it."""
    def join_rgbd(
        self,
        depth: npt.ArrayLike,
        boxes: npt.ArrayLike,
        instruction: str,
        camera: dict[str, Any],
        robot: Tuple[float, float, float] = (0.0, 0.0, 0.0),
        rgb: Optional[npt.ArrayLike] = None,
        depth_scale: float = 0.001,
        ids: Optional[Sequence[int]] = None,
        obstacles: Optional[Sequence[Obstacle]] = None,
        landmarks: Optional[Sequence[Tuple[str, Sequence[Vertex]]]] = None,
        samples: int = 0,
        seed: int = 0,
        robot_radius: float = 0.3,
    ) -> JoinGoal:
        """As join_goal, with people seen by an RGB-D camera: `depth` uint16 (H, W)
        (metres = value * depth_scale, 0 = no reading), `boxes` (N, 4) u0, v0, u1, v1
        pixels or (N, 5) with the facing (world frame, NaN = unknown), `camera` as a scene
        file writes it (fx, fy, cx, cy, mount; width and height default to the depth
        image's), `rgb` uint8 (H, W, 3) for instructions naming clothing colours."""

class Session:
    """The online rule (keep the goal while the group holds, adopt a new membership after
    3 frames) around the people-aware DWA planner."""

    def __init__(self, pipeline: Pipeline, instruction: str) -> None: ...
    def observe(
        self,
        t: float,
        people: npt.ArrayLike,
        robot: Tuple[float, float, float] = (0.0, 0.0, 0.0),
        obstacles: Optional[Sequence[Obstacle]] = None,
        landmarks: Optional[Sequence[Tuple[str, Sequence[Vertex]]]] = None,
        ids: Optional[Sequence[int]] = None,
        robot_radius: float = 0.3,
    ) -> Optional[dict[str, Any]]:
        """Ground a frame taken at time t; the goal switch it caused, if any."""
    def track(self, t: float, people: npt.ArrayLike, ids: Optional[Sequence[int]] = None) -> None:
        """Update the people tracks from a tracker's frame."""
    def command(
        self, x: float, y: float, yaw: float, v: float = 0.0, w: float = 0.0
    ) -> Optional[Tuple[float, float, str]]:
        """(v, w, mode) for the robot's state; None before the first goal."""
    @property
    def goal(self) -> Optional[Tuple[float, float, float]]: ...
    @property
    def group(self) -> list[int]: ...
    @property
    def switch_count(self) -> int: ...
    @property
    def switches(self) -> list[dict[str, Any]]: ...
