"""The physics of one SPH step: kernels, the equation of state, the terms of the rates and the gather loop
that sums them (rates.py), the kernel-gradient correction and filters, the rate modifiers (the held free
surface, the tension limit) and particle shifting. Each module is one concept; the maths are small @njit
functions of scalars."""
