"""mcl: Monte Carlo localization with the floor plan (issue 16), an upper reference."""

from gslbench.methods.mcl.classifier import MCLClassifier

__all__ = ["MCLClassifier"]
