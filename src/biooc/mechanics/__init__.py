"""Constrained rigid multibody mechanics in the director formulation, Maas (2014) ch. 3-5.

Knows numpy and casadi only, never the scenario schema.
"""
