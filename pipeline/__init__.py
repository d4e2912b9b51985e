"""furpipe: studio meshes into fur-ready USD assets for shell-and-fin real-time fur.

Importing furpipe registers the FurAPI USD schema (see furpipe.schema): do it before any USD
stage is opened in the process. Where usd-core registers validators written in Python (26.05 and
later), it also registers furpipe's rules (furpipe.validate.plugin). A checker built on USD's
validation framework imports furpipe for them when `plugin_path()` is on PXR_PLUGINPATH_NAME.
"""
__version__ = "0.1.0"

from . import schema as _schema  # noqa: E402

_schema.register()


def plugin_path() -> str:
    """The folder to put on PXR_PLUGINPATH_NAME: furpipe's validators and the FurAPI schema."""
    from .validate.plugin import plugin_path as path
    return str(path())


def _register_validators() -> None:
    from .validate import plugin
    if plugin.can_register():
        plugin.register()


_register_validators()
