"""scikit-learn's handwritten digits (§5.2's open question) as a data source."""
