"""DMOCC transcription of optimal control problems, Maas (2014) ch. 7."""
