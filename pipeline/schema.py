"""The FurAPI schema: register its plugin before USD builds its schema registry; regenerate it.

`import furpipe` registers the plugin in schemas/ (codeless: generatedSchema.usda and
plugInfo.json, no library). USD ignores plugins registered after its schema registry exists
(after the first `UsdGeom.Mesh.Define`, or `Usd.SchemaRegistry()`), so registration happens on
import and `require_schema()` explains what went wrong when it did not take.
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tempfile
from importlib import resources
from pathlib import Path

TYPE_NAME = "FurSchemaFurAPI"     # the TfType usdGenSchema gives FurAPI (libraryName furSchema)
SCHEMA_NAME = "FurAPI"
_state = {"registered": False, "error": None}


def schema_dir() -> Path:
    """Folder holding plugInfo.json (also usable in PXR_PLUGINPATH_NAME)."""
    return Path(str(resources.files("furpipe.schemas")))


def register() -> bool:
    """Register the plugin; True if FurAPI is known to USD afterwards."""
    from pxr import Plug, Tf
    try:
        Plug.Registry().RegisterPlugins(str(schema_dir()))
    except Tf.ErrorException as e:  # pragma: no cover - a broken install
        _state["error"] = f"plugin registration failed: {e}"
        return False
    ok = bool(Tf.Type.FindByName(TYPE_NAME))
    if ok:
        from pxr import Usd
        ok = Usd.SchemaRegistry().GetSchemaTypeName(Tf.Type.FindByName(TYPE_NAME)) == SCHEMA_NAME
    _state["registered"] = ok
    if not ok:
        _state["error"] = ("USD's schema registry was built before furpipe registered FurAPI: import "
                           "furpipe before any USD stage or schema is used, or set "
                           f"PXR_PLUGINPATH_NAME={schema_dir()}")
    return ok


def require_schema() -> None:
    """Raise a clear RuntimeError if FurAPI is not registered."""
    if not _state["registered"] and not register():
        raise RuntimeError(f"FurAPI schema is not registered: {_state['error']}")


def regenerate(out_dir: Path, source: Path | None = None) -> list[Path]:
    """Run usd-core's usdGenSchema on schema.usda and resolve plugInfo.json's placeholders.

    Root and ResourcePath are "." and LibraryPath goes (codeless schema), as the traps in
    ARCHITECTURE.md say. Returns the written files.
    """
    src = Path(source) if source else schema_dir() / "schema.usda"
    out_dir = Path(out_dir)
    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run([sys.executable, "-m", "pxr.Usd.usdGenSchema", str(src), tmp],
                           capture_output=True, text=True)
        if r.returncode:
            raise RuntimeError(f"usdGenSchema failed:\n{r.stdout}\n{r.stderr}")
        info = Path(tmp, "plugInfo.json").read_text()
        info = info.replace("@PLUG_INFO_ROOT@", ".").replace("@PLUG_INFO_RESOURCE_PATH@", ".")
        info = re.sub(r'\s*"LibraryPath": "@PLUG_INFO_LIBRARY_PATH@",', "", info)
        json.loads(re.sub(r"^#.*$", "", info, flags=re.M))   # still valid JSON after our edits
        Path(tmp, "plugInfo.json").write_text(info)
        out_dir.mkdir(parents=True, exist_ok=True)
        written = []
        for name in ("generatedSchema.usda", "plugInfo.json"):
            shutil.copyfile(Path(tmp, name), out_dir / name)
            written.append(out_dir / name)
    return written


if __name__ == "__main__":      # python -m furpipe.schema [DIR]: regenerate the generated schema files
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "schemas"
    for p in regenerate(target):
        print("wrote", p)
