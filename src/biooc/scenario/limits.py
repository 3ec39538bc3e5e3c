"""Size limits of a scenario, checked before anything is built.

A scenario is a document a researcher writes by hand or shares; these limits keep a typo
(``steps: 1000000``) or a hostile file (an alias bomb, a gigabyte of YAML) from exhausting
memory before a clear message can be printed. They are far above every thesis scenario.
"""

from __future__ import annotations

MAX_FILE_BYTES = 1_000_000
"""Largest scenario file read (bytes); the shipped ones are under 10 kB."""

MAX_YAML_NODES = 100_000
"""Most YAML nodes in the document with every alias expanded (refuses alias bombs)."""

MAX_STEPS = 5_000
"""Most time steps N of an optimal control problem (``problem.steps``, ``--nodes``)."""

MAX_SIMULATION_STEPS = 10_000_000
"""Most time steps of a forward simulation (duration / dt)."""

MAX_BODIES = 50
"""Most rigid bodies in a model."""

MAX_MUSCLES = 200
"""Most muscles in a model."""
