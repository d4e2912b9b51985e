"""A CPU-only render delegate that records what it is asked to do (for contract tests)."""
from __future__ import annotations

from dataclasses import asdict

from .index import FurMeshPrim


class NullPrim(FurMeshPrim):
    def __init__(self, path, log):
        super().__init__(path)
        self.log = log

    def _rec(self, what, **sizes):
        self.log.append((self.path, what, sizes))

    def upload_topology(self, st, fur_st, jacobian, tris): self._rec("upload_topology", vertices=len(st), triangles=len(tris))
    def upload_points(self, positions, normals, tangents, per_point): self._rec("upload_points", vertices=len(positions))
    def upload_fins(self, static): self._rec("upload_fins", vertices=len(static["fin_uv"]))
    def upload_fin_points(self, arrays): self._rec("upload_fin_points", vertices=len(arrays["position"]))
    def upload_textures(self, textures): self._rec("upload_textures", layers=len(textures["shells"]))
    def upload_levels(self, levels): self._rec("upload_levels", levels=len(levels))
    def set_params(self, params): self._rec("set_params", **asdict(params))
    def set_transform(self, m): self._rec("set_transform")


class NullRenderDelegate:
    def __init__(self):
        self.log: list = []

    def create_rprim(self, path):
        self.log.append((path, "create_rprim", {}))
        return NullPrim(path, self.log)

    def commit_resources(self):
        self.log.append(("", "commit_resources", {}))
