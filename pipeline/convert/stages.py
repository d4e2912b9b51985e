"""The geometry half of the pipeline: ingest -> clean -> fur coordinates -> the st report
(parameterize), normals and fins, with the levels of detail beside them, and on large meshes
the first charts grown beside clean, on its guess that it changes nothing (_Guess)."""
from __future__ import annotations

import threading
import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from functools import partial
from dataclasses import dataclass, field, replace

import numpy as np

from ..alloc import release_free
from .clean import CleanReport, clean, unchanged
from ..errors import InputError
from .fins import FinData, build_fins
from .lod import LOD_RATIOS, build_levels
from ..mesh.quality import coordinate_quality, signed_areas
from .furcoords import FurCoords, first_charts, flatten_first_charts, seam_labels
from ..mesh.data import MeshData
from ..mesh.normals import vertex_normals
from ..params import TOL, FurCoordParams, GeometryParams
from .parameterize import UVReport, parameterize, st_tiling
from ..mesh.topology import default_tile_size, face_areas_doubled, is_renumbering, sorted_edges


# The levels start on the first charts from this many faces. Below it they take little (0.17 s
# at the skull's 100k faces), and the density rounds split charts on every shared mesh but the
# vierbein, so the first build would be thrown away (the skull's convert took 4% longer).
GUESS_FACES = 200_000
# The first charts grow beside clean, on its guess that it changes nothing, from this many faces
# (below, clean and the charts together take a fraction of a second).
EARLY_CHARTS_FACES = 200_000


@dataclass
class GeometryResult:
    """A fur-ready mesh: cleaned, with st, extrusion normals and fins."""

    mesh: MeshData
    normals: np.ndarray          # (n, 3) float64 unit
    fins: FinData
    tiling: float                # fur:tiling, repeats per unit of fur:st (or of st, where fur_st is None)
    fin_tiling: float            # fur:finTiling, repeats per stage unit
    tile_size: float             # stage units
    clean_report: CleanReport
    uv_report: UVReport
    fur_st: FurCoords | None     # the fur's own coordinates; None: the input st already is even
    report: dict = field(default_factory=dict)    # the st's density, and the fur's where it is st's
    timings: dict = field(default_factory=dict)
    pending_levels: Future | None = field(default=None, repr=False)   # (levels, seconds), convert.lod's

    @property
    def fur_report(self) -> dict:
        """The density of st and of the fur's coordinates: where the fur has its own, their
        measures wait where the pool still makes them (build_geometry)."""
        if self.fur_st is None:
            return self.report
        return {**self.report, "fur_st": {"source": "fur coordinates", **self.fur_st.report()}}

    @property
    def levels(self) -> list:
        """furapi.LodLevel, coarsest last (convert.lod): waits for them where they are still
        being built (build_geometry's pool), and raises what building them raised."""
        return self.pending_levels.result()[0] if self.pending_levels is not None else []

    @property
    def levels_seconds(self) -> float:
        """How long building the levels took (waits for them, as `levels` does)."""
        return self.pending_levels.result()[1] if self.pending_levels is not None else 0.0


def build_geometry(mesh: MeshData, params: GeometryParams = GeometryParams(), progress=None,
                   pool: Executor | None = None) -> GeometryResult:
    """Run clean, parameterize, fur coordinates, normals, fins and levels of detail on one mesh.

    A second thread (pool's) takes what does not wait for this one: from EARLY_CHARTS_FACES, the
    st's quality and the first charts while clean runs (_Guess, used where clean left the mesh as
    guessed); the levels of detail, beside the st report, normals and fins where the fur uses st
    (else see _fur_coordinates_beside). meshoptimizer, SuperLU and numpy's large operations
    release the GIL; neither side reads what the other makes. progress : optional
    callable(stage_name), called as each stage starts in this thread or as its result comes
    back from the other. pool : where given, the levels are built there and not waited for: the
    result's `levels` and `levels_seconds` wait (convert writes the rest meanwhile), and its
    timings lack them. Otherwise in a thread of their own, waited for here, and timed in timings.
    """
    tick = progress or (lambda name: None)
    t = {}
    timed = partial(_timed, t, tick)

    if mesh.n_faces == 0:
        raise InputError(mesh.source, "the mesh has no faces")
    own = pool is None
    pool = ThreadPoolExecutor(max_workers=1) if own else pool
    try:
        guessed, early = _guess_beside_clean(pool, mesh, params)
        if params.clean:
            mesh, rep = timed("clean", clean, mesh, params.weld_relative)
        else:
            rep = CleanReport()
        if mesh.n_faces == 0:
            raise InputError(mesh.source, "no faces are left after cleaning (all degenerate)")
        uvrep = None
        if params.force_xatlas:                        # the one parameterization that changes the mesh
            mesh, uvrep = timed("parameterize", parameterize, mesh, params.force_xatlas, params.clean)
        tile = params.tile_size if params.tile_size else default_tile_size(mesh.points)
        if not (tile > 0 and np.isfinite(tile)):
            raise InputError(mesh.source, f"tile size must be a positive number, got {tile}")
        g, early = _taken_guess(guessed, early)
        st_q = g.st_quality(mesh) if g is not None else st_quality(mesh)
        report = {"st": st_q.as_dict() if st_q else None}
        if params.fur_on_st and not mesh.has_st:
            raise InputError(mesh.source, "--fur-coords st needs the mesh's own texture coordinates, and it has none")
        fin_tiling = 1.0 / tile
        ratios = LOD_RATIOS[:params.lod_levels]
        lod = side = None
        if fur_on_st(st_q, params):
            if early is not None:
                early.cancel()
                early = None              # (a running one's charts are let go as it ends)
            fc, tiling = None, st_tiling(mesh, tile)       # the input st already spreads the fur evenly
            report["fur_st"] = {"source": "st", **st_q.as_dict()}
            if ratios:
                tick("levels of detail")
                lod = pool.submit(_timed_levels, mesh, None, fin_tiling, ratios)
        else:
            fc, side, guess = timed("fur coordinates", _fur_coordinates_beside, mesh, params, fin_tiling, ratios, pool,
                                    uvrep is None, early, g)
            tiling = 1.0 / tile                           # fur:st is in stage units
            if ratios:
                tick("levels of detail")
                lod = pool.submit(_confirmed_levels, guess, mesh, fc, fin_tiling, ratios)
            pool.submit(_trimmed, fc.measures)            # after the levels: the writer waits for those
            # the pool still on the levels (the writer will wait for them): the measures here; the
            # confirmation after the guessed levels is quick, and alone it leaves the pool free
            if lod is not None and not (guess.done() if guess is not None else lod.done()):
                fc.measures()
        if side is not None and side.cancel():
            side = None                # still queued behind another mesh's levels: run here instead
        if side is not None:
            mesh, uvrep, nrm, fins, side_t = side.result()
            for k in side_t:                           # as their results come back
                tick(k)
        else:
            mesh, uvrep, nrm, fins, side_t = _side_stages(mesh, params.clean, fin_tiling, uvrep, tick)
        t.update(side_t)
        if own and lod is not None:
            t["levels of detail"] = lod.result()[1]      # raises here what building them raised
    finally:
        if own:
            pool.shutdown(wait=True)
    return GeometryResult(mesh, nrm, fins, tiling, fin_tiling, tile, rep, uvrep, fc, report, t, lod)


def _fur_coordinates_beside(mesh, params: GeometryParams, fin_tiling, ratios, pool, side_stages: bool,
                            early: Future | None = None, g: "_Guess | None" = None):
    """(fur coordinates, the side stages' future or None, the guessed levels' future or None).

    The fur coordinates take most of the time here, mostly in one thread. So the st report, the
    normals and the fins (which do not read them) run beside them in pool, where side_stages,
    and then the levels of detail, over the first charts' seams: where the density rounds split
    no chart (the dense meshes measured: the 1M torus, the 1.31M blob) those are fur:st's seams
    and the levels stand (_confirmed_levels); otherwise they are built again. Only from
    GUESS_FACES up: below, the levels are quick and the charts of most meshes split. The fins
    and the face graph share one sort of the edges (72 MB at 1M faces).

    early : _grow_on_guess's future, where the first charts grew beside clean (g: its _Guess).
    Then the guessed levels follow them in pool (_levels_on_early_charts), at once where clean
    left the mesh as they guessed, and the fins follow the levels there (fins first kept their
    170 MB through the levels: the 1.31M blob's peak rose by 100 MB, for no time measured); the
    st report and the normals run here meanwhile, then the fins too where the charts still grow
    (over their sorted edges) or where the fins are still queued when the flattening ends."""
    side = guess = fins = None
    guessing = ratios and mesh.n_faces >= GUESS_FACES
    if early is not None:
        if guessing:
            guess = pool.submit(_trimmed, _levels_on_early_charts, early, mesh, fin_tiling, ratios)
        if side_stages:
            fins = pool.submit(_trimmed, _fins_on_early_charts, early, mesh, fin_tiling)
            side = _side_stages(mesh, params.clean, fin_tiling, fins=False)
            edges = g.edges_for(mesh) if g is not None and not early.done() else None
            if edges is not None and fins.cancel():
                # the charts still grow: the fins here meanwhile, over their sorted edges, and
                # the pool goes from the charts to the levels (the 1M torus waited 0.1-0.2 s here)
                fins = _done(_timed_fins(mesh, fin_tiling, edges))
            del edges
    charts = _early_charts(early, mesh)
    if charts is None:
        edges = sorted_edges(mesh.faces, mesh.n_points)
        if side_stages and side is None:
            side = pool.submit(_trimmed, _side_stages, mesh, params.clean, fin_tiling, None, None, edges)
        charts = first_charts(mesh.points, mesh.faces, params.fur_coords, edges)
        del edges
        guess = pool.submit(_trimmed, _guessed_levels, mesh, charts.chart, fin_tiling, ratios) if guessing else None
    fc = flatten_first_charts(charts, params.fur_coords, later=True)
    if fins is not None:                     # the early charts' side stages, with their fins
        m, uvrep, nrm, _, t = side
        f, t["fins"] = _fins_on_early_charts(early, mesh, fin_tiling) if fins.cancel() else fins.result()
        side = _done((m, uvrep, nrm, f, t))
    return fc, side, guess


class _Guess:
    """clean's output as clean.unchanged guesses it (the points and faces of a mesh it finds
    nothing to change in), and what the pool measures and grows on it while clean runs: the st's
    quality, then the first charts and their sorted edges (_grow_on_guess; the edges as soon as
    they are sorted, for fins made while the charts grow). Checked once against clean's output; the
    guessed points (24 MB at 1M faces) and the input's st are let go once checked and grown on."""

    def __init__(self, mesh: MeshData):
        self._points, self._faces = unchanged(mesh)
        self._st = (mesh.st, mesh.st_indices) if mesh.has_st else None
        self.st_q = self._measures = None
        if self._st:        # MeshData's own formulas: a matching mesh takes them (st_quality)
            self._measures = (0.5 * face_areas_doubled(self._points, self._faces), signed_areas(*self._st))
            self.st_q = coordinate_quality(self._points, self._faces, *self._st, areas=self._measures[0],
                                           signed=self._measures[1])
        self._charts = self._edges = None
        self._same = self._taken = None
        self._lock = threading.Lock()

    def sorted(self, edges) -> None:
        """The guessed faces' sorted_edges, as the charts start to grow on them."""
        with self._lock:
            self._edges = edges if self._same is not False else None

    def edges_for(self, mesh: MeshData):
        """The guessed faces' sorted_edges where clean returned the guessed mesh and the charts
        have started on them; else None. Does not wait for the charts."""
        return self._edges if self.matches(mesh) else None

    def take(self):
        """(points, faces) for the charts (_grow_on_guess), once."""
        with self._lock:
            got, self._taken = (self._points, self._faces), True
            if self._same is not None:
                self._points = self._faces = None
            return got

    def grown(self, charts) -> None:
        with self._lock:           # (charts on a guess already found wrong are not kept)
            self._charts = charts if self._same is not False else None

    def matches(self, mesh: MeshData) -> bool:
        """Whether clean returned the guessed points and faces; where not, the charts grown on
        them (250 MB at 1M faces) go at once, not when the stages end."""
        with self._lock:
            if self._same is None:
                self._same = np.array_equal(self._points, mesh.points) and np.array_equal(self._faces, mesh.faces)
                if self._taken:
                    self._points = self._faces = None
                if not self._same:
                    self._charts = self._edges = None
            return self._same

    def charts_for(self, mesh: MeshData):
        """The charts grown on the guess (once grown), over clean's own faces array, where clean
        returned the guessed mesh; else None."""
        if not self.matches(mesh):
            return None
        with self._lock:
            if self._charts is not None and self._charts.faces is not mesh.faces:
                self._charts = replace(self._charts, faces=mesh.faces)      # equal: one array, not two
            return self._charts

    def st_quality(self, mesh: MeshData):
        """st_quality(mesh): the one measured beside clean where clean changed neither the points,
        the faces nor any corner's st (the same numbers from the same arrays); the mesh then
        takes the face and st areas measured for it (MeshData.take_measures: the UV report and
        the st tiling read them)."""
        (st, self._st), (measures, self._measures) = (self._st, None), (self._measures, None)
        same_st = st is not None and mesh.has_st and np.array_equal(st[1], mesh.st_indices) \
            and np.array_equal(st[0], mesh.st)
        if not (same_st and self.matches(mesh)):
            return st_quality(mesh)
        mesh.take_measures(*measures)
        return self.st_q


def _guess_beside_clean(pool, mesh: MeshData, params: GeometryParams):
    """(the _Guess job, its charts job), submitted to pool before clean runs, from
    EARLY_CHARTS_FACES where clean runs and no xatlas unwrap changes the mesh; else (None, None)."""
    if not (params.clean and not params.force_xatlas and mesh.n_faces >= EARLY_CHARTS_FACES):
        return None, None
    guessed = pool.submit(_trimmed, _Guess, mesh)
    return guessed, pool.submit(_trimmed, _grow_on_guess, guessed, params)


def _taken_guess(guessed: Future | None, early: Future | None):
    """After clean: (the _Guess or None, its charts job or None). Jobs still queued behind
    another mesh's levels are taken back; a failed guess is None (its work is done again)."""
    if guessed is not None and guessed.cancel():
        early.cancel()
        return None, None
    g = _guess_of(guessed)
    return g, early if g is not None else None


def _grow_on_guess(guessed: Future, params: GeometryParams) -> _Guess:
    """The first charts on clean's guessed output, where its st does not already look even
    enough for the fur (then the fur needs no coordinates of its own)."""
    g = guessed.result()
    if not fur_on_st(g.st_q, params):
        pts, faces = g.take()
        edges = sorted_edges(faces, len(pts))
        g.sorted(edges)
        g.grown(first_charts(pts, faces, params.fur_coords, edges))
    return g


def _fins_on_early_charts(early: Future, mesh, fin_tiling) -> tuple[FinData, float]:
    """The fins (and their seconds), over the sorted edges of the charts grown beside clean where
    clean left the mesh as they guessed."""
    charts = _early_charts(early, mesh)
    return _timed_fins(mesh, fin_tiling, charts.edges if charts is not None else None)


def _timed_fins(mesh, fin_tiling, edges) -> tuple[FinData, float]:
    """The mesh's fins and their seconds; edges : sorted_edges of its faces, or None."""
    t = {}
    fins = _timed(t, None, "fins", build_fins, mesh.points, mesh.faces, mesh.st, mesh.st_indices, fin_tiling, edges)
    return fins, t["fins"]


def _levels_on_early_charts(early: Future, mesh, fin_tiling, ratios):
    """_guessed_levels over the charts grown beside clean, where clean left the mesh as they
    guessed; else no levels ([], 0.0, None: _confirmed_levels builds them)."""
    charts = _early_charts(early, mesh)
    return _guessed_levels(mesh, charts.chart, fin_tiling, ratios) if charts is not None else ([], 0.0, None)


def _early_charts(early: Future | None, mesh: MeshData):
    """The charts grown beside clean where clean returned the mesh they were grown on, else None
    (then the work is lost). Waits for them while they grow."""
    g = _guess_of(early)
    return g.charts_for(mesh) if g is not None else None


def _guess_of(job: Future | None):
    """A _Guess job's result; None where there is none or it failed. The guess is work done
    ahead on the input as it came, before clean: whatever stops it there, the stages after clean
    do that work again on the cleaned mesh, and say what is wrong themselves."""
    try:
        return job.result() if job is not None else None
    except Exception:                  # noqa: BLE001 (see the docstring)
        return None


def _timed_levels(mesh, fur_st_indices, fin_tiling, ratios) -> tuple[list, float]:
    t0 = time.perf_counter()
    levels = build_levels(mesh, fur_st_indices, fin_tiling, ratios)
    return levels, time.perf_counter() - t0


def _guessed_levels(mesh, chart, fin_tiling, ratios) -> tuple[list, float, np.ndarray]:
    """The levels over the first charts' seams (furcoords.seam_labels), and those charts."""
    return (*_timed_levels(mesh, seam_labels(chart), fin_tiling, ratios), chart)


def _confirmed_levels(guess: Future | None, mesh, fc: FurCoords, fin_tiling, ratios) -> tuple[list, float]:
    """The guessed levels where fur:st's charts are the first charts (relabelled in order, as
    the flattening does), else (or with no guess) built over fur:st's own seams; the seconds are
    both builds'."""
    levels, seconds, first = guess.result() if guess is not None else ([], 0.0, None)
    if first is not None and is_renumbering(first, fc.chart):
        return levels, seconds
    del levels
    levels, again = _timed_levels(mesh, fc.st_indices, fin_tiling, ratios)
    return levels, seconds + again


def _side_stages(mesh, welded: bool, fin_tiling: float, uvrep=None, tick=None, edges=None, fins: bool = True):
    """The stages that read only the cleaned mesh: (mesh, the st report (parameterize's, where
    uvrep is None), normals, fins (None where not fins), {stage: seconds}). tick(stage) as each
    starts, where given; edges : sorted_edges of its faces, where the caller has them."""
    t = {}
    timed = partial(_timed, t, tick)
    if uvrep is None:
        mesh, uvrep = timed("parameterize", parameterize, mesh, False, welded)
    nrm = timed("normals", vertex_normals, mesh.points, mesh.faces, mesh.up_axis)
    f = timed("fins", build_fins, mesh.points, mesh.faces, mesh.st, mesh.st_indices, fin_tiling, edges) \
        if fins else None
    return mesh, uvrep, nrm, f, t


def _timed(t: dict, tick, name: str, fn, *a, **k):
    """fn(*a, **k), its seconds in t[name]; tick(name) first, where tick is given."""
    if tick is not None:
        tick(name)
    t0 = time.perf_counter()
    r = fn(*a, **k)
    t[name] = time.perf_counter() - t0
    return r


def _done(value) -> Future:
    """A Future that already holds value: work done here, where the callers expect a job's."""
    f = Future()
    f.set_result(value)
    return f


def _trimmed(fn, *a):
    """fn(*a) in a pool's thread, then release_free: glibc gave that thread an arena of its own,
    which keeps what fn freed for that thread's use alone."""
    r = fn(*a)
    release_free()
    return r


def st_quality(mesh: MeshData):
    """quality.CoordQuality of the mesh's st, or None without st."""
    return coordinate_quality(mesh.points, mesh.faces, mesh.st, mesh.st_indices, areas=mesh.face_areas,
                              signed=mesh.st_areas) if mesh.has_st else None


def fur_on_st(st_q, params: GeometryParams) -> bool:
    """Whether the fur uses the mesh's st (its quality st_q, None without st): where asked to, or
    where it already spreads the fur evenly."""
    return st_q is not None and (params.fur_on_st or even_enough(st_q, params.fur_coords))


def even_enough(q, p: FurCoordParams) -> bool:
    """Coordinates that already meet the fur coordinates' own bounds (density, angles, winding)."""
    return q.off_2x <= p.accept_off_2x and q.spread <= p.accept_spread and q.angle_deg <= p.accept_angle_deg \
        and q.flipped <= TOL.uv_bad_share
