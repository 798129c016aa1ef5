"""Orchard LiDAR simulator: sequences with exact ground truth (see docs/simulator.md)."""

from legofn.sim.realism import Realism
from legofn.sim.scene import LABEL_NAMES
from legofn.sim.simulator import Sequence, simulate
from legofn.sim.writer import write_kitti

__all__ = ["LABEL_NAMES", "Realism", "Sequence", "simulate", "write_kitti"]
