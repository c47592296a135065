"""Importers: real recording formats -> ``tracks/1`` (``kth``: the KTH OptiTrack handovers)."""
