"""HLP pipeline: human-like planning for reaching in clutter, from VR recordings to a robot."""

__version__ = "0.1.0"
