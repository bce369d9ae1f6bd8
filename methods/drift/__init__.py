"""driftmatch, beyond the paper: per-room likelihood fields and a rotation x translation search."""

from gslbench.methods.drift.classifier import DriftMatchClassifier
from gslbench.methods.drift.frontier import FrontierMatchClassifier

__all__ = ["DriftMatchClassifier", "FrontierMatchClassifier"]
