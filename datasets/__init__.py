"""gslbench's shared dataset generator: rooms, sonar, robot motion, corruption and room characters.

The lowest floor of the project: it imports neither ``gslbench.methods`` nor ``gslbench.benchmark``.
"""
