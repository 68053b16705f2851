"""The generator version, recorded in every generated header."""
__version__ = "0.2.0"
