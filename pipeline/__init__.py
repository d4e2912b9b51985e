"""furpipe: studio meshes into fur-ready USD assets for shell-and-fin real-time fur.

Importing furpipe registers the FurAPI USD schema (see furpipe.schema): do it before any USD
stage is opened in the process.
"""
__version__ = "0.1.0"

from . import schema as _schema  # noqa: E402

_schema.register()
