"""``gslbench tune``: one tuning rule and budget for every method (issue 26).

``rules`` (what a tuning config may be: tuning seeds only, the config's own test condition),
``space`` (a method's search space as the sampler's distributions), ``study`` (the trials,
resumable through the results store), ``report`` (the tuning report).
"""
