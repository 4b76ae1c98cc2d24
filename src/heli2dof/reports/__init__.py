"""Figures and generated documents: ``plots``, docs/REPRODUCTION.md (``reproduction``),
docs/COMPARISON.md (``comparison``) and ``reproduce``, which runs them all."""
