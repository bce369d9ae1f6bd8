"""scancontext, today's place recognition: a 2-D Scan Context (Kim & Kim 2018) per training run."""

from gslbench.methods.scancontext.classifier import ScanContextClassifier

__all__ = ["ScanContextClassifier"]
