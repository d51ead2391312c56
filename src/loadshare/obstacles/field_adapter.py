"""The ``field`` obstacle model (the default) behind :class:`loadshare.obstacles.model.ObstacleModel`.

A thin adapter: :class:`loadshare.obstacles.field_model.FieldObstacleModel` (memory, human mask,
footprint field, direction proposal; ``docs/field.md``) takes the fused scans, with the partner
located from the arm's kinematics. The field does not read the costmap; the adapter keeps one
updated from the raw scans only so that a ROS node has a local costmap to publish in either model
(not when the controller is built with ``display_costmap=False``, as the simulator builds it: the
map then stays empty, and nothing else changes).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from loadshare._blas_kernels import planar_pose_of_product
from loadshare.costmap import Costmap
from loadshare.costmap.updater import CostmapUpdater
from loadshare.io_types import FloatArray
from loadshare.obstacles.field_model import FieldObstacleModel
from loadshare.obstacles.model import ModelContext, ObstacleStep, ScanObservation


class FieldModel:
    """The footprint-aware field, with the board when ``field_model.include_board``.

    Args:
        context: the controller's parameters and geometry.
    """

    def __init__(self, context: ModelContext) -> None:
        p = context.params
        self.field = FieldObstacleModel(
            p.field_model, context.half_extents_m, p.robot.board_length_m
        )
        self._include_board = p.field_model.include_board
        self._T_grasp_board = context.T_grasp_board
        self._T_grasp_board_end = context.T_grasp_board_end
        self._costmap = CostmapUpdater(p.costmap)  # shown, not read
        self._display_costmap = context.display_costmap  # False: never updated (nobody reads it)
        # the update submitted before this cycle, published when the map is first read (or the
        # next scans are submitted): the field never waits for the map it does not read
        self._publish_due = False

    @property
    def costmap(self) -> Costmap:
        """The published costmap of the raw scans (for display; the field does not read it).

        The same map as with the thesis model's timing: the update of the scans submitted before
        the current cycle (``costmap.map_latency_cycles``), waited for here, on the first read after
        the cycle started, instead of at the cycle's start. Should its thread have died, the map
        stays the previous one and the next scans' submission raises inside the control cycle (a
        fault, as before, one scan later).
        """
        if self._publish_due:
            try:
                self._costmap.collect()
                self._publish_due = False
            except RuntimeError:  # the update thread died: the next submit() raises in the cycle
                pass
        return self._costmap.costmap

    @property
    def points_odom(self) -> FloatArray:
        """(N, 2) [m] the field's remembered points with the partner masked."""
        return self.field.points_odom

    def start_cycle(self) -> None:
        """The costmap of the previous cycles' scans becomes due (published on the first read)."""
        self._publish_due = self._display_costmap and self._costmap.pending

    def _board_pose_base(self, T_base_grasp: FloatArray) -> FloatArray | None:
        if not self._include_board:
            return None
        # planar_pose_of(T_base_grasp @ T_grasp_board), to the bit, compiled
        return np.array(planar_pose_of_product(T_base_grasp, self._T_grasp_board))

    def ingest_scans(
        self,
        scans: Sequence[ScanObservation],
        pose_odom: FloatArray,
        T_base_grasp: FloatArray | None,
    ) -> None:
        """The fused scans go to the field's memory; the partner is masked only with kinematics."""
        # (the due update is published first, then the one of these scans is started)
        if self._display_costmap:
            self._costmap.submit([(o.scan, o.laser_pose_odom) for o in scans], pose_odom)
        self._publish_due = False
        T_board_end = board_pose = None
        if T_base_grasp is not None:  # no kinematics, no human mask (fail-safe)
            T_board_end = T_base_grasp @ self._T_grasp_board_end
            board_pose = self._board_pose_base(T_base_grasp)
        self.field.ingest_scans(
            [(o.fused, o.laser_pose_base) for o in scans], pose_odom, T_board_end, board_pose
        )

    def step(
        self, pose_odom: FloatArray, wrench_ext: FloatArray, dt_s: float, T_base_grasp: FloatArray
    ) -> ObstacleStep:
        """The field's F_obs with the direction proposal's push, the dead end and the clearance."""
        f = self.field.step(pose_odom, wrench_ext, dt_s, self._board_pose_base(T_base_grasp))
        return ObstacleStep(f.wrench_obs, f.blocked, f.clearance_m)

    def speed_cap_mps(
        self, pose_odom: FloatArray, twist_base: FloatArray, t_s: float, max_speed_mps: float
    ) -> float:
        """Slow toward never-seen space (the memory's unknown-space cap)."""
        return self.field.speed_cap_mps(pose_odom, twist_base, t_s, max_speed_mps)

    def yaw_rate_cap_radps(
        self, pose_odom: FloatArray, yaw_rate_radps: float, t_s: float, max_yaw_rate_radps: float
    ) -> float:
        """Turn slowly where a corner of the footprint would sweep never-seen space."""
        return self.field.yaw_rate_cap_radps(pose_odom, yaw_rate_radps, t_s, max_yaw_rate_radps)

    def reset(self) -> None:
        """Forget the costmap, the memory and the field's filters."""
        self._costmap.reset()
        self._publish_due = False
        self.field.reset()

    def close(self) -> None:
        """Stop the costmap's update thread."""
        self._costmap.close()
