"""biooc: predictive simulation and optimal control of human arm and finger motion.

Implements the discrete mechanics and optimal control of R. Maas (2014): rigid bodies in the
director formulation, the variational (symplectic-momentum) integrator with the discrete null
space method, Hill-type muscles and DMOCC. Importing biooc does not import casadi.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
