"""Team demonstrations: the :class:`JointDemos` data, its files and converters, recording and corruption."""

from sb3_decairl.demos.joint_demos import JointDemos, Trajectory, TransitionBatch

__all__ = ["JointDemos", "Trajectory", "TransitionBatch"]
