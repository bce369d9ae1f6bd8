"""The seed paper's published figures, as constants the report compares our measurements with.

Janét et al., "Global Self-Localization for Autonomous Mobile Robots Using Region- and
Feature-Based Neural Networks". Every constant cites the section it comes from.
"""

from __future__ import annotations

#: §2.1: the paper's 180 test sets (10 rooms); one test set is 100 / 180 = 0.56 points.
PAPER_TEST_SETS = 180

#: §5: "all four candidate architectures yielded classification rates better than 96.67%"
#: (174 / 180): the floor of RFNN 1-4 features, in percent.
RFNN_FLOOR_PCT = 96.67

#: §5: the single-region, 3-feature, 10-output RFNN "yielded the highest classification rate, 98.89%"
#: (178 / 180).
RFNN_BEST_FEATURES = 3
RFNN_BEST_PCT = 98.89

#: §4: the four architectures examined (1, 2, 3 and 4 features; 5 x 5 patch, overlap 4).
RFNN_FEATURES = (1, 2, 3, 4)

#: §5.1: the Kohonen network of [23] reached 98.89 % with gross shifting, fine shifting and
#: dormant node pruning.
KOHONEN_PCT = 98.89

#: §5.2: the 4-feature RFNN "was comprised of 100 input-to-hidden synapses and 25,000 FEM
#: element-to-output synapses".
RFNN4_INPUT_TO_HIDDEN = 100
RFNN4_FEM_TO_OUTPUT = 25_000
RFNN4_CONNECTIONS = RFNN4_INPUT_TO_HIDDEN + RFNN4_FEM_TO_OUTPUT

#: §5.2: Säckinger's OCR network: "more than 130,000 hidden layer synaptic connections and more
#: than 3,000 output synaptic connections" (lower bounds).
OCR_HIDDEN = 130_000
OCR_OUTPUT = 3_000
OCR_CONNECTIONS = OCR_HIDDEN + OCR_OUTPUT

#: §2.2, figure 4d: the largest corruption of the paper's example characters (C_s 15 %, C_r 18°,
#: C_t 10 %). The paper states neither its training nor its test corruption (§4 says only that the
#: test ranges are larger than the training ones): testing at this level is *our reading*.
FIGURE_4D = (0.15, 18.0, 0.10)
