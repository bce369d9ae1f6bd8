"""The paper's region- and feature-based neural network (§3-4): classifier, network, greedy adaptive rates."""

from gslbench.methods.rfnn.classifier import RFNNClassifier

__all__ = ["RFNNClassifier"]
