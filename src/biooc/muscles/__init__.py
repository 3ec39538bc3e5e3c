"""Muscles: Hill-type models, muscle paths and their geometry on a chain, Maas (2014) ch. 6."""
