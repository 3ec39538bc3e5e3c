"""Scenario files: the schema (:mod:`biooc.scenario.schema`) and the YAML loader
(:mod:`biooc.scenario.load`)."""
