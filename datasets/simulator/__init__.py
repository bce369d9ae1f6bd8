"""The simulator: room geometry, sonar ring, 6-sigma corruption, robot motion, dataset generation.

Ground truth lives here (true poses, room geometry); methods never import this package.
"""
