"""`furpipe convert`: ingest, clean, parameterize, fins, fur textures, colour, USD."""
from __future__ import annotations

import dataclasses
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..colour import load_albedo
from ..errors import InputError
from .fins import bald_fins
from ..fsutil import require_nameable, staged_dir
from ..furapi import FurParams
from ..furtex import preset, synthesize
from ..mesh.topology import default_tile_size
from .stages import build_geometry
from ..ingest import load, safe_name
from .options import ConvertOptions
from ..params import GeometryParams
from .fallback import fallback_file, layers_kept
from .writer import AssetMesh, package_usdz, write_asset

__all__ = ["ConvertOptions", "ConvertReport", "convert", "bundled_sample"]


@dataclass
class ConvertReport:
    asset: Path
    root_layer: Path
    usdz: Path | None
    meshes: list[dict]
    textures: dict
    timings: dict
    files: list[str]

    def as_dict(self) -> dict:
        return {"asset": str(self.asset), "root_layer": str(self.root_layer),
                "usdz": str(self.usdz) if self.usdz else None, "meshes": self.meshes,
                "textures": self.textures, "timings": self.timings, "files": self.files}


def convert(src: str | Path, out_dir: str | Path, opts: ConvertOptions = ConvertOptions(),
            progress=None) -> ConvertReport:
    """Convert one mesh file or USD layer into a fur asset at out_dir/NAME.

    progress : optional callable(stage: str) called as each stage starts.
    """
    tick = progress or (lambda s: None)
    t: dict = {}
    src = Path(src)
    name = safe_name(opts.name or src.stem)
    require_nameable(out_dir)     # the asset's layers and textures are written by USD and OpenImageIO
    opts.check()              # every option, before the input is read

    def timed(stage, fn, *a, **k):
        tick(stage)
        t0 = time.perf_counter()
        r = fn(*a, **k)
        t[stage] = t.get(stage, 0.0) + time.perf_counter() - t0
        return r

    maps = _read_groom_maps(opts)          # read and checked before the mesh
    meshes = timed("ingest", _read_meshes, src, opts)
    # the levels of detail are built beside the rest, up to the writing of fins.usdc
    with ThreadPoolExecutor(max_workers=1) as lod_pool:
        geos, tile = _build_geometries(src, meshes, opts, tick, t, lod_pool)
        overrides = dict(opts.set)
        if opts.fur_length is not None:
            overrides["height"] = opts.fur_length / tile      # so slant and curl keep their world scale
        params = preset(opts.preset, overrides, [Path(p) for p in opts.presets])
        fur_length = params.height * tile
        tex = timed("fur textures", synthesize, params)
        albedos = [timed("colour", load_albedo, m.albedo, m.albedo_data, opts.albedo_colorspace, opts.working_colorspace,
                         opts.density_map, opts.fur_color or (0.5, 0.4, 0.3)) for m in meshes]
        items, mesh_info, used = [], [], set()
        for m, g, a in zip(meshes, geos, albedos):
            item, info = _asset_mesh(m, g, a, opts, maps, used, timed)
            items.append(item)
            mesh_info.append(info)
        up = (opts.up_axis or meshes[0].up_axis).upper()
        mpu = opts.meters_per_unit if opts.meters_per_unit is not None else meshes[0].meters_per_unit
        provenance = {"version": __version__, "source": src.name, "preset": opts.preset,
                      "hair": params.as_dict(), "tile_size": tile}
        final = Path(out_dir) / name
        tick("usd")
        t0 = time.perf_counter()
        fur = FurParams.defaults(length=fur_length, shell_count=params.shells, hair_radius=params.area_radius * tile,
                                 **opts.fur_values())
        with staged_dir(final, replace_whole=True) as tmp:
            info = write_asset(tmp, name, items, tex, fur, up, mpu, provenance, opts.fallback_shells)
            usdz = None
            if opts.usdz:
                usdz = tmp / f"{name}.usdz"
                package_usdz(info.root, usdz)
            files = sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p.is_file())
            fallback_bytes = sum((tmp / f).stat().st_size for f in files if fallback_file(f))
            total_bytes = sum((tmp / f).stat().st_size for f in files)
        t["usd"] = time.perf_counter() - t0
        for row, g in zip(mesh_info, geos):    # the fur coordinates' measures, made beside the writer
            row["density"] = g.fur_report
        if opts.lod_levels:     # by now built: fins.usdc holds them
            t["levels of detail"] = sum(g.levels_seconds for g in geos)
        return ConvertReport(final, final / info.root.name, final / usdz.name if usdz else None, mesh_info,
                             {"shells": list(tex.shells.shape), "fins": list(tex.fins.shape),
                              "fur_length": fur_length, "tile_size": tile, "preset": opts.preset,
                              "fallback": {"shells": len(layers_kept(params.shells, opts.fallback_shells)),
                                           "bytes": fallback_bytes, "asset_bytes": total_bytes}},
                             t, files)


def _read_meshes(src: Path, opts: ConvertOptions) -> list:
    """The input's meshes, their textures and maps checked against the options, and the memory
    the conversion will need checked against the machine's."""
    meshes = load(src, opts.prims)
    if opts.texture_root is not None:
        from .options import check_texture_root
        for m in meshes:
            if m.albedo:
                check_texture_root(m.albedo, opts.texture_root)
    if opts.density_map and not opts.xatlas:
        from .maps import require_st
        for m in meshes:
            require_st(m, opts.density_map, "density map")
    from ..limits import check_memory
    check_memory(sum(m.n_faces for m in meshes), preset(opts.preset, dict(opts.set),
                                                        [Path(p) for p in opts.presets]))
    return meshes


def _build_geometries(src: Path, meshes: list, opts: ConvertOptions, tick, t: dict, lod_pool=None):
    """(GeometryResult per mesh, the asset's one tile size): the geometry stages, their timings
    added to t; the levels of detail in lod_pool, where given (build_geometry)."""
    gp = GeometryParams(clean=opts.clean, tile_size=opts.tile_size, force_xatlas=opts.xatlas,
                        fur_on_st=opts.fur_coords == "st", lod_levels=opts.lod_levels)
    # one tile size for the whole asset, so the fur has one world scale on every mesh
    if gp.tile_size is None:
        gp = dataclasses.replace(gp, tile_size=max(default_tile_size(m.points) for m in meshes))
    geos = []
    for i in range(len(meshes)):
        # The input's arrays go once clean has copied them (70 MB of a 1M-face OBJ): convert keeps
        # its names, albedo and time samples, and build_geometry holds the only reference.
        raw = [meshes[i]]
        meshes[i] = raw[0].without_geometry()
        g = build_geometry(raw.pop(), gp, progress=tick, pool=lod_pool)
        for k, v in g.timings.items():
            t[k] = t.get(k, 0.0) + v
        geos.append(g)
    tile = gp.tile_size
    if not (tile > 0 and np.isfinite(tile)):
        raise InputError(src, f"tile size must be a positive number, got {tile}")   # a point-sized mesh
    return geos, tile


def _asset_mesh(m, g, a, opts: ConvertOptions, maps: dict, used: set, timed):
    """(AssetMesh, its report row) of one mesh: bald fins dropped, a unique prim name (added to
    used), its motion, stiffness and groom."""
    if opts.drop_bald_fins:
        bald = bald_fins(g.fins, a.rgba[..., 3])
        g = dataclasses.replace(g, fins=g.fins.subset(~bald))
    nm = safe_name(m.name)
    while nm in used or nm == "Looks":
        nm += "_"
    used.add(nm)
    samples = m.points_samples if opts.animation else None
    if samples is not None and g.mesh.vertex_source is not None:
        samples = (samples[0], samples[1][:, g.mesh.vertex_source])
    if samples is not None and samples[1].shape[1:] != g.mesh.points.shape:
        samples = None
    stiff = _stiffness(g.mesh, opts.stiffness_map) if opts.stiffness_map else None
    comb, length_scale, comb_info = timed("groom", groom_mesh, g, opts, maps)
    info = {"name": nm, "source": m.source, "points": g.mesh.n_points, "faces": g.mesh.n_faces,
            "fins": g.fins.count, "tiling": g.tiling, "fin_tiling": g.fin_tiling,
            "uv": dataclasses.asdict(g.uv_report), "cleaning": g.clean_report.as_dict(),
            "albedo": a.source, "notes": list(m.notes), "density": None,    # (after the writer: convert)
            "comb": comb_info,
            "length_scale": None if length_scale is None else
            {"min": float(length_scale.min()), "max": float(length_scale.max())}}
    return AssetMesh(g, a, nm, samples, stiff, comb, length_scale), info


def _read_groom_maps(opts: ConvertOptions) -> dict:
    """The grooming inputs, read and checked before any mesh is: {'comb': flow map, 'length':
    map, 'guides': GuideArrays} (only those given)."""
    from .guides import read_guides
    from .maps import check_map, read_map
    out = {}
    if opts.comb_map:
        out["comb"] = read_map(opts.comb_map, "comb map")
        check_map(out["comb"], opts.comb_map, "comb map", 2)
    if opts.length_map:
        out["length"] = read_map(opts.length_map, "length map")
        check_map(out["length"], opts.length_map, "length map", 1)
    if opts.comb_guides:
        out["guides"] = read_guides(opts.comb_guides)
    return out


def groom_mesh(g, opts: ConvertOptions, maps: dict):
    """(comb (n, 3) or None, lengthScale (n,) or None, the comb's report (mesh.tangent.comb_summary and
    its source) or None) of one mesh."""
    from ..mesh.tangent import comb_summary
    from . import groom
    from .maps import length_from_map, require_st
    m, n = g.mesh, g.normals
    comb = None
    if opts.comb is not None:
        comb = groom.comb_from_direction(n, opts.comb, opts.comb_strength)
    elif "comb" in maps:
        require_st(m, opts.comb_map, "comb map")
        comb = groom.comb_from_map(m, n, maps["comb"], opts.comb_strength)
    elif "guides" in maps:
        gc = groom.comb_from_guides(m.points, m.faces, n, maps["guides"], opts.comb_strength)
        comb = gc.comb
    length = None
    if "length" in maps:
        require_st(m, opts.length_map, "length map")
        length = length_from_map(m, maps["length"])
    info = None
    if comb is not None:
        source = "direction" if opts.comb is not None else "map" if "comb" in maps else "guides"
        info = {"source": source, **comb_summary(m.points, m.faces, n, comb)}
    return comb, length, info


def _stiffness(mesh, path) -> np.ndarray:
    """(n,) stiffness per point from a greyscale map, sampled (nearest) at each point's st."""
    from .maps import read_map, require_st, sample_at_points
    require_st(mesh, path, "stiffness map")
    return np.clip(sample_at_points(mesh, read_map(path, "stiffness map"))[:, 0], 0.0, 1.0)


def bundled_sample() -> Path:
    """The spot sample shipped with furpipe (samples/spot, installed as furpipe.samples)."""
    from importlib import resources
    p = Path(str(resources.files("furpipe.samples"))) / "spot" / "spot_triangulated.obj"
    if not p.is_file():
        raise InputError(p, "the bundled sample is missing from this installation")
    return p
