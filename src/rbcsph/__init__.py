"""rbcsph: 3-D SPH with physical reflective boundary conditions.

Implements Fraga Filho, Peng, Ibne Islam, McCabe, Baig and Prasad, *Physical reflective boundary
conditions applied to Smoothed Particle Hydrodynamics method for solving three-dimensional fluid
dynamics problems*: the 3-D collision detection and response algorithm (walls are planes, particles
are spheres, Newton's restitution law with coefficients CR and CF) and the SPH solver it is used with.
"""

__version__ = "0.1.0"
