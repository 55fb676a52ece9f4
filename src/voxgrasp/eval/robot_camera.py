"""The robot's own camera: views of an object that the Katana on its mobile base can take, each pose from FK.

A camera is fixed to the hand (``cam2hand``: by default looking along the approach axis from behind the palm,
as the paper's hand camera).  For each wanted view (``world2cam`` in the object frame, e.g. a ring around
the object) the whole robot — base pose η = (x, y, yaw) and the arm's joints — is solved by inverse
kinematics for the hand pose that puts the camera there; the view actually taken is the camera at
``FK(q)``, not the wanted one, so a depth or RGB view fused from it carries the pose the robot knows from its
joints and its base.  Views whose reached camera is too far from the wanted one, or whose base pose meets the
map's obstacles, are not reachable and are left out.

Frames: views are in the object frame (z = 0 the desk top, as the perception loop's scenes); the robot works
in the map's desk frame (:mod:`voxgrasp.eval.pick`), the object at ``obj2world``; a camera pose is converted
at this module's edge only (``cam2obj = inv(obj2world) · hand2world(q) · cam2hand``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voxgrasp.core.errors import VoxgraspError

__all__ = ["WristCamera", "ReachedView", "reach_views"]


def _default_cam2hand() -> tuple:
    # CV camera axes in the hand frame: optical axis z = the approach (hand x), image x = the closing axis
    # (hand y), image y = hand z; 9 cm behind the pad centre (past the palm) and 4 cm off the jaw's plane
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    T[:3, 3] = (-0.09, 0.0, 0.04)
    return tuple(T.ravel().tolist())


@dataclass(frozen=True)
class WristCamera:
    """A camera fixed to the hand, and how close a reached view must come to the wanted one.

    Attributes
    ----------
    cam2hand : tuple of 16 float
        The camera's pose in the hand frame (row-major 4 × 4; CV axes: z forward, y down in the image).
    max_position_error : float
        Largest distance between the reached and the wanted camera centre, m.
    max_view_error_deg : float
        Largest angle between the reached and the wanted optical axes, degrees (the roll about the axis is free:
        a 5-DOF arm cannot choose it).
    """

    cam2hand: tuple = _default_cam2hand()
    max_position_error: float = 0.03
    max_view_error_deg: float = 10.0

    def __post_init__(self) -> None:
        T = np.asarray(self.cam2hand, dtype=float)
        if T.size != 16 or not np.isfinite(T).all():
            raise VoxgraspError("WristCamera.cam2hand must be 16 finite numbers (a 4x4 transform)")
        R = T.reshape(4, 4)[:3, :3]
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise VoxgraspError("WristCamera.cam2hand is not a rigid transform")
        if not (self.max_position_error > 0 and 0 < self.max_view_error_deg <= 180):
            raise VoxgraspError("WristCamera: max_position_error > 0 m and max_view_error_deg in (0, 180]")

    @property
    def cam2hand_matrix(self) -> np.ndarray:
        """``cam2hand`` as a 4 × 4 array."""
        return np.asarray(self.cam2hand, dtype=float).reshape(4, 4)


@dataclass(frozen=True, eq=False)
class ReachedView:
    """One wanted view and the view the robot takes.

    Attributes
    ----------
    wanted_world2cam, world2cam : ndarray, shape (4, 4)
        The wanted camera pose and the reached one (FK of ``q`` and the base pose), object frame.
    q : ndarray
        The robot's configuration (base x, y, yaw first).
    position_error : float
        m, between the camera centres.
    view_error_deg : float
        Between the optical axes.
    reachable : bool
    reason : str
        "ok", or why the view is left out.
    """

    wanted_world2cam: np.ndarray
    world2cam: np.ndarray
    q: np.ndarray
    position_error: float
    view_error_deg: float
    reachable: bool
    reason: str

    def to_dict(self) -> dict:
        return {"base_pose": [round(float(v), 6) for v in self.q[:3]], "position_error_m": round(self.position_error, 6),
                "view_error_deg": round(self.view_error_deg, 3), "reachable": self.reachable, "reason": self.reason}


def reach_views(world2cams, *, obj2world: np.ndarray, camera: WristCamera = WristCamera(), robot=None, grid=None,
                footprint=None, base_distance: float = 0.3) -> list[ReachedView]:
    """The views the robot can take of the wanted ``world2cams`` (object frame), each from forward kinematics.

    Parameters
    ----------
    world2cams : sequence of ndarray, shape (4, 4)
        Wanted camera poses, object frame (CV axes).
    obj2world : ndarray, shape (4, 4)
        The object on the desk, in the robot's desk frame.
    camera : WristCamera
    robot : voxgrasp.robot.model.Robot, optional
        A mobile robot (default: the Katana on its base, ``katana-mobile``).
    grid, footprint : OccupancyMap, Footprint, optional
        When given, a view whose base pose meets an obstacle is not reachable.
    base_distance : float
        The first IK start puts the base this much farther from the object than the camera, facing it, m.

    Returns
    -------
    list of ReachedView
        One per wanted view, in order.
    """
    from voxgrasp.robot.inverse_kinematics import solve_ik
    from voxgrasp.robot.model import load_robot

    robot = load_robot("katana-mobile") if robot is None else robot
    if not robot.n_base:
        raise VoxgraspError("reach_views needs a robot on a mobile base (katana-mobile)")
    obj2world = np.asarray(obj2world, dtype=float)
    world2obj = np.linalg.inv(obj2world)
    cam2hand = camera.cam2hand_matrix
    hand2cam = np.linalg.inv(cam2hand)
    target_xy = obj2world[:2, 3]
    out = []
    for w2c in world2cams:
        w2c = np.asarray(w2c, dtype=float)
        cam2room = obj2world @ np.linalg.inv(w2c)
        hand2room = cam2room @ hand2cam
        away = cam2room[:2, 3] - target_xy
        n = np.linalg.norm(away)
        away = away / n if n > 1e-9 else np.array([1.0, 0.0])
        base_xy = cam2room[:2, 3] + base_distance * away
        yaw = float(np.arctan2(-away[1], -away[0]))
        q0 = robot.configuration(np.array([base_xy[0], base_xy[1], yaw]), robot.neutral()[robot.n_base:])
        res = solve_ik(robot, hand2room @ robot.tool2hand, q0=q0, accept="approximate", aim=True,
                       rng=np.random.default_rng(0))
        reached_cam2room = robot.hand_pose(res.q) @ cam2hand
        reached_w2c = np.linalg.inv(world2obj @ reached_cam2room)
        pos_err = float(np.linalg.norm(reached_cam2room[:3, 3] - cam2room[:3, 3]))
        cosang = float(np.clip(reached_cam2room[:3, 2] @ cam2room[:3, 2], -1.0, 1.0))
        view_err = float(np.degrees(np.arccos(cosang)))
        reason = "ok"
        if pos_err > camera.max_position_error or view_err > camera.max_view_error_deg:
            reason = f"the camera reaches {1000 * pos_err:.0f} mm, {view_err:.1f} deg from the wanted view"
        elif grid is not None and footprint is not None:
            from voxgrasp.robot.footprint import footprint_clear

            if not footprint_clear(grid, res.q[None, :3], footprint)[0]:
                reason = "the base pose meets an obstacle of the map"
        out.append(ReachedView(w2c, reached_w2c, res.q.copy(), pos_err, view_err, reason == "ok", reason))
    return out
