"""Regenerate schemas/generatedSchema.usda and plugInfo.json: python -m furpipe.schemagen [DIR]."""
import sys
from pathlib import Path

from .schema import regenerate

if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "schemas"
    for p in regenerate(target):
        print("wrote", p)
