"""taskkb's web layer (the FastAPI app, its routes, services and console) and its command line."""

from __future__ import annotations


def __getattr__(name: str) -> str:
    # __version__ is looked up on first use only: every `taskkb` command imports this package.
    if name != "__version__":
        raise AttributeError(f"module 'app' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("taskkb")
    except PackageNotFoundError:  # a source tree that was never installed
        return "0.1.0"
