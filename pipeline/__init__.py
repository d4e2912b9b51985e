"""furpipe: studio meshes into fur-ready USD assets for shell-and-fin real-time fur."""
__version__ = "0.1.0"
