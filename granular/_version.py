"""The package version, in a module of its own: the modules that print it import nothing else of the package."""

__version__ = "0.1.0"
