"""Adapters from other recording formats to ``tracks/1``."""
