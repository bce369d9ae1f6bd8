"""The Kohonen method the paper compares against (§5.1): per-room maps, fine shifting, dormant-node pruning."""

from gslbench.methods.kohonen.classifier import KohonenClassifier

__all__ = ["KohonenClassifier"]
