"""The walls: their shapes and distances (geometry.py), the reflective-boundary collision engine (collisions.py,
paper section 2), the analytic wall integrals of the kernel (integrals.py) and the prescribed motion of the
walls (motion.py). No wall particles: walls are geometry."""
