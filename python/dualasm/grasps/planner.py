"""Antipodal grasp planning for a parallel-jaw hand (section 2.1 of the paper).

Pipeline (every stage array-vectorised, seeded, deterministic):

1. **facets** -- faces grouped into near-planar facets (:func:`facets.segment_facets`).
2. **pairs** -- facet pairs with opposite normals (``n_a . n_b <= -pair_cos``) facing away
   from each other, close enough for the jaw and overlapping sideways.
3. **contacts**, from two sources:

   - *facets* (the paper's): points sampled on the paired facets (``clip(samples_per_vertex
     * V, min_samples, max_samples)`` per part, area-weighted), dropped within
     ``border_margin`` of a facet border, thinned to ``spacing``; each point's ray along the
     pair axis must hit the paired facet, also away from its border, at a distance the jaw
     can span;
   - *surface* (:mod:`.antipodal`, for curved and finely tessellated surfaces): on the faces
     of every facet that got no facet contact and of every facet of a curved surface,
     ``antipodal_samples`` points (0: off), each with three closing lines within half the
     friction cone of its normal, paired with the exits of those lines when the exit's
     normal lies in the friction cone (``friction``) of the closing line, both
     ``border_margin`` off sharp edges;
   - *edges* (:mod:`.edges`, for what has no face to pinch: a cone's rim and apex): on the
     sharp convex edges and vertices whose faces all lie on facets the two face sources
     left without a contact, contacts accepted when the closing line lies within
     ``atan(friction)`` of the edge's (vertex's) normal cone, the span of its faces'
     normals. Where face contacts exist they are the better grasp (a pad on a face, not on a
     line), so a part whose faces are pinched gets no edge contacts.

4. **poses** -- at each contact pair the closing axis y runs from the -y contact to the +y
   contact, the approach z is turned about y in ``rotation_steps`` equal steps (turned by
   at most half a step so that one of them approaches straight down in the part's most
   probable stable placement, :func:`table_down`: a part lying on the table is picked from
   above; its fingers tilted by up to half a step would reach into the table), and the
   contacts sit on the fingers at ``depth_steps`` depths along z: from the pad centre (the
   paper's grasp, TCP at the contacts' midpoint) to ``tip_margin`` (1.5 mm) short of the
   end of the fingers' inner faces (for the 2F-85 the fingertip, so small parts and thin
   plates are pinched by the fingertips, clear of the table they lie on). The
   2F-85 is symmetric under 180 deg about z (turning it swaps the fingers and nothing
   else), so a grasp with the fingers swapped is the same pose and is not emitted; for an
   asymmetric hand both finger orders are.
5. **collision** -- the hand-only check against the part (C++, FCL): the whole hand open at
   ``min(width + open_clearance, max_width)`` must clear the part; then the fingers at the
   grasp, backed off ``penetration_tol`` each (jaw ``width + 2 penetration_tol``), must
   clear it: the pads touch the part by design, a finger that sinks deeper or touches it
   elsewhere does not. The funnel in ``stats`` says which piece hit (``hit_open_<piece>``,
   ``hit_grasp_<piece>``).
   Contact pairs within half the thinning scale of one another (step 6) are checked once.
6. **thinning** -- of the collision-free poses, best centre-of-mass and jaw-margin terms
   first, one within ``spacing`` (TCP position) and ``pose_angle`` (closing and approach
   axes) of a kept one is dropped (:func:`thin_poses`): the same rule for both contact
   sources, so the count measures the part, not its tessellation. Checked lazily: only
   the poses the thinning would keep are checked for collisions.
7. **score** -- see :class:`GraspPlannerSettings`; grasps are sorted best first.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .._core import InputError, Termination
from ..hand import Hand, HandPiece, as_hand
from .antipodal import (
    antipodal_contacts,
    cone_cos,
    inside_other_shell,
    interior_faces,
    sharp_edges,
)
from .edges import edge_contacts
from .facets import (
    Facets,
    cast_along,
    lines_hit,
    segment_distance,
    segment_facets,
    small_convex_hull,
    thin_points,
)
from .part import Part, load_part

#: Bumped whenever the planner's output for the same inputs changes (invalidates DB sets).
#: 3: contacts at several pad depths, surface (antipodal) contacts, a penetration tolerance,
#: the per-piece funnel (2 was an unreleased development state of the same).
#: 4: surface contacts keep off edges sharper than ``sharp_cos`` (not ``facet_cos``), so a
#: 16-sided pin is sampled like a round one.
#: 5: the deepest contact sits ``tip_margin`` from the fingertip (was the pad's tip end);
#: surface contacts with closing lines tilted within the friction cone, on curved facets
#: too; grasps of both sources thinned in pose space (``pose_angle``); facet centres sampled.
#: 6: edge and vertex contacts (:mod:`.edges`) on the edges and vertices of facets without
#: a face contact; the rotation steps turned so that one approaches straight down in the
#: part's most probable stable placement (:func:`table_down`).
PLANNER_VERSION = 6

STAGES = ("load", "facets", "pairs", "contacts", "poses", "collision", "score")

ProgressFn = Callable[[str, float], None]


@dataclass(frozen=True)
class GraspPlannerSettings:
    """Every parameter of the grasp planner (lengths in m, angles as cosines).

    Facets and pairs: ``facet_cos`` a face joins a facet when its normal is within
    ``acos(facet_cos)`` of the seed face's (0.95: about 18 deg); two facets pair when
    ``n_a . n_b <= -pair_cos``.

    Contacts: ``n = clip(samples_per_vertex * vertices, min_samples, max_samples)`` points
    per part on the paired facets (the paper's ``min(1000, 5 V)``, with a floor so that an
    8-vertex box gets more than 40 points), each paired facet's centre first, none within
    ``border_margin`` of a facet border, no two closer than ``spacing``.

    Surface contacts (curved and finely tessellated surfaces, see :mod:`.antipodal`) keep
    ``border_margin`` off the edges whose faces' normals differ by more than
    ``acos(sharp_cos)`` (0.75: about 41 deg; a 16-sided pin's 22.5 deg edges are
    tessellation, a box's 90 deg edges are real). At most ``antipodal_samples`` points (0
    turns the source off; 4 per ``(spacing / 4)^2`` of area; on a fine mesh fewer, down to
    1000, so that rays x triangles stay within RAY_BUDGET; none on faces inside another
    shell of a mesh whose shells overlap) on the faces of the facets the
    facet method left without contacts and of the facets of curved surfaces (facets that
    meet a neighbour at an edge that is not sharp), each with three closing lines within
    half the friction cone of its normal, paired with the exits of those lines. Every
    contact pair, of either source, is kept only when both face normals lie in the friction
    cone of the closing line, half-angle ``atan(friction)`` (0.5: 26.6 deg). Edge and vertex
    contacts (:mod:`.edges`) on the sharp convex edges (``sharp_cos``) and vertices of the
    facets left without a contact are kept when the closing line lies within
    ``atan(friction)`` of the edge's (vertex's) normal cone.

    Poses and jaw: ``rotation_steps`` approach directions about the closing axis
    (8: every 45 deg, one of them the closest to straight down in the part's most probable
    stable placement), each at ``depth_steps`` contact depths along the pad: the contacts sit
    at ``z = deepest * k / (depth_steps - 1)``, k = 0 .. depth_steps - 1, in the TCP frame,
    ``deepest`` ``tip_margin`` short of the end of the fingers' inner faces (at least the
    pad's tip end, see :func:`pad_depths`; 3: the pad centre, halfway, 1.5 mm from the
    fingertip, so a 5 mm part lying on the table is pinched with the fingertips clear of
    it; 1: the centre only, the paper's grasp). A contact pair fits when ``hand.min_width
    <= width <= max_width - min_open_slack`` (the fingers must open wider than the part to
    slide over it). The whole
    hand is checked open at ``min(width + open_clearance, max_width)``; the fingers at the
    grasp are checked backed off by ``penetration_tol`` each (jaw ``width + 2 *
    penetration_tol``): the pads touch the part by design, a grasp whose fingers sink more
    than ``penetration_tol`` into it (a flat pad on a tilted or concave face) or touch it
    away from the pad plane is rejected.

    Score, in [0, 1], best first: ``(w_area * area + w_com * com + w_margin * margin) /
    (w_area + w_com + w_margin)`` with

    - ``area``: the fraction of a ``pad_grid`` x ``pad_grid`` grid on the pad rectangle
      (``pad_width`` along x by ``pad_length`` along z, centred on the TCP) whose lines
      along y hit both contact facets -- the contact-area overlap;
    - ``com``: ``1 - d / R`` clipped to [0, 1], d the distance (m) of the centre of mass from
      the grasp axis (the line through the contacts), R the part's radius about its centre
      of mass (a grasp far from the centre of mass twists out of the fingers under gravity);
    - ``margin``: ``(max_width - width) / (max_width - min_width)``, the margin to the jaw
      limit.

    Thinning (:func:`thin_poses`, one rule for the grasps of both sources, so that their
    number measures the part, not its tessellation or the sampling): of the collision-free
    grasps, best ``(com, margin)`` first, one is dropped when a kept one lies within
    ``spacing`` of its TCP position and ``pose_angle`` rad (22.5 deg, half the 45 deg
    rotation step) of its closing and approach axes (one ellipsoid in pose space).

    ``max_grasps`` keeps the best N after scoring (0 = all). ``seed`` seeds every random
    choice (facet seeds, sample points, thinning order).
    """

    seed: int = 0
    facet_cos: float = 0.95
    sharp_cos: float = 0.75
    pair_cos: float = 0.95
    samples_per_vertex: float = 5.0
    min_samples: int = 200
    max_samples: int = 1000
    border_margin: float = 0.002
    spacing: float = 0.010
    rotation_steps: int = 8
    open_clearance: float = 0.010
    min_open_slack: float = 0.002
    penetration_tol: float = 0.001
    depth_steps: int = 3
    tip_margin: float = 0.0015
    friction: float = 0.5
    antipodal_samples: int = 2000
    pose_angle: float = 0.3927
    pad_grid: int = 5
    w_area: float = 0.4
    w_com: float = 0.4
    w_margin: float = 0.2
    max_grasps: int = 0

    def __post_init__(self) -> None:
        def need(ok: bool, name: str, what: str) -> None:
            if not ok:
                raise InputError(
                    f"GraspPlannerSettings.{name} must be {what}, got {getattr(self, name)!r}"
                )

        ints = ("seed", "min_samples", "max_samples", "rotation_steps", "pad_grid")
        for name in (*ints, "depth_steps", "antipodal_samples", "max_grasps"):
            need(isinstance(getattr(self, name), (int, np.integer)), name, "an integer")
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            need(np.isfinite(v), f.name, "finite")
        need(0 <= self.seed <= 2**63 - 1, "seed", "in [0, 2**63 - 1]")
        need(0.0 < self.facet_cos <= 1.0, "facet_cos", "in (0, 1]")
        need(-1.0 <= self.sharp_cos < 1.0, "sharp_cos", "in [-1, 1)")
        need(0.0 < self.pair_cos <= 1.0, "pair_cos", "in (0, 1]")
        need(self.samples_per_vertex > 0, "samples_per_vertex", "> 0")
        need(self.min_samples >= 1, "min_samples", ">= 1")
        need(self.max_samples >= self.min_samples, "max_samples", ">= min_samples")
        lengths = ("border_margin", "spacing", "open_clearance", "min_open_slack", "tip_margin")
        for name in (*lengths, "penetration_tol"):
            need(getattr(self, name) >= 0, name, ">= 0 m")
        need(self.rotation_steps >= 1, "rotation_steps", ">= 1")
        need(self.depth_steps >= 1, "depth_steps", ">= 1")
        need(self.friction > 0, "friction", "> 0 (a friction coefficient)")
        need(self.antipodal_samples >= 0, "antipodal_samples", ">= 0")
        need(self.pad_grid >= 1, "pad_grid", ">= 1")
        need(0 <= self.pose_angle <= np.pi, "pose_angle", "in [0, pi] rad")
        need(self.max_grasps >= 0, "max_grasps", ">= 0 (0 = all)")
        for name in ("w_area", "w_com", "w_margin"):
            need(getattr(self, name) >= 0, name, ">= 0")
        need(
            self.w_area + self.w_com + self.w_margin > 0, "w_area", "such that the weights sum > 0"
        )

    @property
    def grasp_gap(self) -> float:
        """``2 * penetration_tol`` (m): how much wider than the contact width the jaw is when
        the fingers are checked at the grasp (derived, not a setting of its own)."""
        return 2.0 * self.penetration_tol

    def to_dict(self) -> dict:
        """The settings as a JSON-able dict (field name -> value)."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, d: dict) -> GraspPlannerSettings:
        """Settings from :meth:`to_dict` output; unknown keys are an :class:`InputError`."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise InputError(f"unknown grasp planner settings {unknown}; known: {sorted(names)}")
        return cls(**d)

    @property
    def sha256(self) -> str:
        """sha256 (hex) of the settings and :data:`PLANNER_VERSION` as canonical JSON: the
        grasp DB key for these settings."""
        blob = json.dumps(
            {"planner_version": PLANNER_VERSION, **self.to_dict()},
            sort_keys=True,
            separators=(",", ":"),
        )
        return hashlib.sha256(blob.encode()).hexdigest()


def _plain(v):
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    return v


class GraspStatus(enum.Enum):
    """Outcome of planning one part. Only ``FOUND`` has grasps; the others say why not."""

    FOUND = "found"
    NO_FACET_PAIRS = "no_facet_pairs"  #: no opposite facets facing apart, no surface pair
    TOO_WIDE = "too_wide"  #: opposite facets exist, none close enough for the jaw
    NO_CONTACTS = "no_contacts"  #: pairs fit, but no contact survived border/overlap tests
    ALL_COLLIDE = "all_collide"  #: every hand pose hit the part
    TIMEOUT = "timeout"  #: the termination's time budget ran out (not stored in a grasp DB)
    CANCELLED = "cancelled"  #: the termination was cancelled (not stored in a grasp DB)


@dataclass(eq=False)
class GraspSet:
    """The grasps of one part for one hand and one set of settings, best first.

    Arrays (N grasps, all in the part frame, metres):
    ``poses`` (N, 4, 4) ``T_part_tcp``; ``widths`` (N,) jaw width at the grasp (contact
    distance); ``contacts`` (N, 2, 3) the contact points of the +y and -y finger;
    ``normals`` (N, 2, 3) the outward surface normals there; ``scores`` (N,) in [0, 1];
    ``score_terms`` (N, 3) the ``(area, com, margin)`` terms; ``facets`` (N, 2) the facet
    indices of the two contacts.

    ``status`` / ``message`` say what happened; ``stats`` is the funnel (counts in and out
    of each stage) and ``timings`` the seconds per stage. ``cached`` is True when the set
    was read from a :class:`GraspDB` (``set_id`` its row there).
    """

    part_name: str
    mesh_sha256: str
    unit: float
    hand_name: str
    hand_sha256: str
    settings: GraspPlannerSettings
    status: GraspStatus
    message: str
    poses: np.ndarray
    widths: np.ndarray
    contacts: np.ndarray
    normals: np.ndarray
    scores: np.ndarray
    score_terms: np.ndarray
    facets: np.ndarray
    part_bounds: np.ndarray
    center_mass: np.ndarray
    volume: float
    stats: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    created_at: float = 0.0
    cached: bool = False
    set_id: int | None = None

    def __len__(self) -> int:
        return len(self.widths)

    def __repr__(self) -> str:
        src = f", cached (set {self.set_id})" if self.cached else ""
        return (
            f"GraspSet({self.part_name!r}, {len(self)} grasps, {self.status.value}, "
            f"hand {self.hand_name}{src})"
        )

    @property
    def settings_sha256(self) -> str:
        """sha256 (hex) of :attr:`settings` (see :attr:`GraspPlannerSettings.sha256`)."""
        return self.settings.sha256

    ARRAYS = ("poses", "widths", "contacts", "normals", "scores", "score_terms", "facets")

    def best(self, n: int) -> GraspSet:
        """A copy holding only the ``n`` best grasps."""
        return self.subset(np.arange(min(n, len(self))))

    def subset(self, index) -> GraspSet:
        """A copy holding the grasps ``index`` (an index array or boolean mask (N,))."""
        arrays = {k: getattr(self, k)[index] for k in self.ARRAYS}
        return dataclasses.replace(self, **arrays)

    def to_dict(self) -> dict:
        """A JSON-able dict: metadata plus arrays as nested lists (poses row-major)."""
        return {
            "part_name": self.part_name,
            "mesh_sha256": self.mesh_sha256,
            "unit": self.unit,
            "hand_name": self.hand_name,
            "hand_sha256": self.hand_sha256,
            "settings": self.settings.to_dict(),
            "settings_sha256": self.settings_sha256,
            "planner_version": PLANNER_VERSION,
            "status": self.status.value,
            "message": self.message,
            "part_bounds": self.part_bounds.tolist(),
            "center_mass": self.center_mass.tolist(),
            "volume": self.volume,
            "stats": self.stats,
            "timings": self.timings,
            "created_at": self.created_at,
            "frame": "poses are T_part_tcp: TCP (z approach, y closing) in the part frame, m",
            **{k: getattr(self, k).tolist() for k in self.ARRAYS},
        }


# ---------------------------------------------------------------------------- planning
def plan_grasps(
    mesh,
    *,
    hand: Hand | None = None,
    settings: GraspPlannerSettings | None = None,
    unit: float = 1.0,
    name: str | None = None,
    workers: int = 1,
    progress: ProgressFn | None = None,
    termination: Termination | None = None,
) -> GraspSet:
    """Plan the antipodal grasps of one part for a parallel-jaw hand.

    ``mesh``: a mesh file path, a :class:`trimesh.Trimesh` or ``(vertices (V, 3), faces
    (F, 3))``, in mesh units; ``unit`` is metres per mesh unit (0.001 for millimetres).
    ``hand`` (a :class:`dualasm.Hand`, the class Scene and the assembly search take too)
    defaults to the bundled Robotiq 2F-85, ``settings`` to
    :class:`GraspPlannerSettings` ``()``. ``workers`` threads run the collision filter.
    ``progress(stage, fraction)`` is called as the stages in :data:`STAGES` finish.
    ``termination`` (a :class:`dualasm.Termination`, default none) is checked as each stage
    ends: when it fires, the set is empty with status ``TIMEOUT`` or ``CANCELLED`` and a
    message naming the stage.

    Returns a :class:`GraspSet` whose poses ``T_part_tcp`` (N, 4, 4) are in the part frame
    (m), sorted best first. A part with no feasible grasp is not an error: the set is empty
    and its ``status`` and ``message`` say why. Bad input raises :class:`dualasm.MeshError`
    / :class:`dualasm.InputError`.
    """
    settings = GraspPlannerSettings() if settings is None else settings
    if not isinstance(settings, GraspPlannerSettings):
        raise InputError(f"settings must be a GraspPlannerSettings, got {type(settings).__name__}")
    timings: dict[str, float] = {}
    clock = [time.perf_counter()]

    def done(stage: str) -> None:
        now = time.perf_counter()
        timings[stage] = now - clock[0]
        clock[0] = now
        if progress is not None:
            progress(stage, (STAGES.index(stage) + 1) / len(STAGES))
        if termination is not None and termination.should_stop():
            raise _Stopped(stage, termination.reason)

    part = load_part(mesh, unit=unit, name=name)
    hand = Hand.robotiq_2f85() if hand is None else as_hand(hand)
    try:
        done("load")
        return _plan(part, hand, settings, workers, done, timings)
    except _Stopped as stop:
        return _stopped_set(part, hand, settings, stop, timings)


class _Stopped(Exception):
    """The termination fired as ``stage`` ended (``reason``: Status.timeout / cancelled)."""

    def __init__(self, stage: str, reason):
        super().__init__(stage)
        self.stage, self.reason = stage, reason


def _grasp_set(part, hand, s, status, message, stats, timings, g=None) -> GraspSet:
    g = g if g is not None else _empty_arrays()
    return GraspSet(
        part_name=part.name,
        mesh_sha256=part.mesh_sha256,
        unit=part.unit,
        hand_name=hand.name,
        hand_sha256=hand.params_sha256,
        settings=s,
        status=status,
        message=message,
        part_bounds=part.bounds,
        center_mass=part.center_mass,
        volume=part.volume,
        stats=stats,
        timings=timings,
        created_at=time.time(),
        **g,
    )


def _stopped_set(part, hand, s, stop: _Stopped, timings) -> GraspSet:
    timeout = str(stop.reason) == "timeout"
    status = GraspStatus.TIMEOUT if timeout else GraspStatus.CANCELLED
    why = "the time budget ran out" if timeout else "cancelled"
    spent = sum(timings.values())
    message = (
        f"{part.name}: grasp planning stopped after stage '{stop.stage}' ({spent:.2f} s): {why}"
    )
    return _grasp_set(part, hand, s, status, message, {"stopped_after": stop.stage}, timings)


def _plan(part: Part, hand: Hand, s: GraspPlannerSettings, workers: int, done, timings):
    rng = np.random.default_rng(s.seed)
    mesh = part.mesh
    stats: dict[str, int | float | str] = {"faces": int(len(mesh.faces))}
    max_fit = hand.max_width - s.min_open_slack

    def result(status: GraspStatus, message: str, g: dict | None = None) -> GraspSet:
        return _grasp_set(part, hand, s, status, message, stats, timings, g)

    facets = segment_facets(mesh, s.facet_cos, rng)
    stats["facets"] = len(facets)
    done("facets")

    # The facet method (the paper's). ``facet_why`` says why it found nothing.
    facet_why: tuple[GraspStatus, str] | None = None
    pairs = find_facet_pairs(part, facets, s.pair_cos)
    stats["pairs_opposite"] = int(pairs["n_opposite"])
    stats["pairs_facing_apart"] = int(len(pairs["a"]))
    stats["pairs_fit_jaw"] = 0
    if len(pairs["a"]) == 0:
        facet_why = (
            GraspStatus.NO_FACET_PAIRS,
            f"no two facets have opposite normals (within acos({s.pair_cos:g})) and face away "
            "from each other",
        )
    else:
        lower = pairs["lower"]
        fit = (lower <= max_fit) & pairs["side_overlap"]
        stats["pairs_fit_jaw"] = int(fit.sum())
        if not fit.any():
            narrow = float(lower.min())
            facet_why = (
                GraspStatus.TOO_WIDE,
                f"the narrowest pair of opposite facets is {narrow * 1000:.1f} mm apart, wider "
                f"than the {hand.name} jaw can take ({max_fit * 1000:.1f} mm: max_width "
                f"{hand.max_width * 1000:.1f} mm - min_open_slack {s.min_open_slack * 1000:.1f} "
                "mm)",
            )
    done("pairs")

    for k in ("samples", "samples_off_border", "samples_thinned", "contact_hits"):
        stats[k] = 0
    stats["contacts_in_jaw"] = 0
    if facet_why is None:
        c = find_contacts(
            part, facets, pairs["a"][fit], pairs["b"][fit], pairs["axis"][fit], s, hand,
            max_fit, rng, stats,
        )  # fmt: skip
        if len(c["p"]) == 0:
            facet_why = (
                GraspStatus.NO_CONTACTS,
                f"no contact point {s.border_margin * 1000:g} mm inside a facet has its ray "
                "along the pair axis hit the paired facet (facets too small or not overlapping)",
            )
            if stats["contacts_in_jaw"] == 0 and stats["contact_hits"] > 0:
                facet_why = (
                    GraspStatus.TOO_WIDE,
                    f"all {stats['contact_hits']} contact pairs are wider than the {hand.name} "
                    f"jaw can take ({max_fit * 1000:.1f} mm)",
                )
            elif stats["contacts_in_jaw"] > 0:
                facet_why = (
                    GraspStatus.NO_CONTACTS,
                    f"all {stats['contacts_in_jaw']} contact pairs that fit the jaw land within "
                    f"{s.border_margin * 1000:g} mm of the paired facet's border",
                )
    else:
        c = _empty_contacts()
    # Both contact normals in the friction cone of the closing line (faces of a curved
    # facet can lean further than the facet's mean normal).
    cc = cone_cos(s.friction)
    in_cone = (np.einsum("ij,ij->i", c["n_p"], c["y"]) >= cc) & (
        np.einsum("ij,ij->i", c["n_q"], c["y"]) <= -cc
    )
    stats["contacts_friction"] = int((~in_cone).sum())
    if not in_cone.all():
        c = {k: v[in_cone] for k, v in c.items()}
        if len(c["p"]) == 0:
            facet_why = (
                GraspStatus.NO_CONTACTS,
                f"all {stats['contacts_friction']} facet contact pairs have a normal outside "
                f"the friction cone (mu {s.friction:g})",
            )
    stats["contacts_over_stroke"] = int(stats["contact_hits"] - stats["contacts_in_jaw"])
    stats["contacts_facet"] = int(len(c["p"]))

    # Surface (antipodal) contacts on the facets the facet method left without contacts and
    # on the facets of curved surfaces (see :func:`curved_facets`), paired or not: a
    # 16-sided pin's faces are pinched at every azimuth like a round pin's, not only along
    # its face pairs (the pose-space thinning merges what both sources found).
    covered = np.unique(np.concatenate([c["fa"], c["fb"]]).astype(np.int64))
    plain = np.setdiff1d(covered, curved_facets(mesh, facets, s.sharp_cos))
    source = np.flatnonzero(~np.isin(facets.labels, plain))
    a_stats: dict = {}
    # Overlapping shells: no contact inside the solid. (The hand check would reject such a
    # grasp, but only after the pose-space thinning may have kept it over a valid neighbour.)
    interior = interior_faces(mesh)
    stats["faces_interior"] = int(interior.sum())
    if interior.any() and len(c["p"]):
        inside = _facet_contacts_inside(mesh, facets, c)
        stats["contacts_inside"] = int(inside.sum())
        c = {k: v[~inside] for k, v in c.items()}
        stats["contacts_facet"] = int(len(c["p"]))
    sharp = sharp_edges(mesh, s.sharp_cos)
    if s.antipodal_samples > 0 and len(source):
        a = antipodal_contacts(
            mesh, source, _antipodal_budget(s, len(mesh.faces)), rng, friction=s.friction,
            spacing=s.spacing,
            edge_margin=s.border_margin, edges=sharp,
            min_width=hand.min_width, max_width=max_fit, stats=a_stats, interior=interior,
        )  # fmt: skip
        a["fa"] = facets.labels[a.pop("face_p")]
        a["fb"] = facets.labels[a.pop("face_q")]
        c = {k: np.concatenate([c[k], a[k]]) for k in c}
    narrowest = a_stats.pop("antipodal_narrowest", float("inf"))
    stats.update(a_stats)
    stats["contacts_antipodal"] = int(len(c["p"]) - stats["contacts_facet"])
    # Edge and vertex contacts (:mod:`.edges`) only where the face sources found none: on
    # edges and vertices whose faces all lie on facets without a contact. Their own
    # generator: parts without such edges keep every other draw.
    covered = np.unique(np.concatenate([c["fa"], c["fb"]]).astype(np.int64))
    e_stats: dict = {}
    e = edge_contacts(
        mesh, ~np.isin(facets.labels, covered), np.random.default_rng([s.seed, EDGE_STREAM]),
        friction=s.friction, spacing=s.spacing, sharp_cos=s.sharp_cos,
        edge_margin=s.border_margin, edges_to_avoid=sharp, min_width=hand.min_width,
        max_width=max_fit, stats=e_stats, interior=interior,
    )  # fmt: skip
    e["fa"] = facets.labels[e.pop("face_p")]
    e["fb"] = facets.labels[e.pop("face_q")]
    c = {k: np.concatenate([c[k], e[k]]) for k in c}
    stats.update(e_stats)
    stats["contacts_edge"] = int(len(e["p"]))
    stats["contacts"] = int(len(c["p"]))
    done("contacts")
    if len(c["p"]) == 0:
        done("poses")
        status, why = facet_why if facet_why is not None else (GraspStatus.NO_CONTACTS, "")
        if a_stats.get("antipodal_thinned", 0):
            if status is GraspStatus.NO_FACET_PAIRS and a_stats["antipodal_too_wide"] > 0:
                status = GraspStatus.TOO_WIDE
                why += (
                    f"; the narrowest antipodal surface pair is {narrowest * 1000:.1f} mm apart, "
                    f"wider than the {hand.name} jaw can take ({max_fit * 1000:.1f} mm)"
                )
            else:
                why += f"; surface points: {_antipodal_summary(a_stats, s)}"
        if e_stats.get("edge_points", 0):
            why += (
                f"; {e_stats['edge_points']} points on sharp edges: no closing line within "
                f"the jaw inside an edge's normal cone widened by the friction cone"
            )
        what = {
            GraspStatus.NO_FACET_PAIRS: "nothing for a parallel jaw to pinch",
        }.get(status)
        return result(status, f"{part.name}: no grasps: {why}" + (f": {what}" if what else ""))

    # Near-duplicate contact pairs (midpoint and closing line within half the final
    # thinning scale, :func:`thin_poses`) give near-duplicate poses: no need to check them.
    n_all = len(c["p"])
    F = np.zeros((n_all, 4, 4))
    F[:, :3, 1], F[:, :3, 3] = c["y"], (c["p"] + c["q"]) / 2
    pre = np.sort(thin_poses(F, s.spacing / 2, s.pose_angle / 2, hand))
    c = {k: v[pre] for k, v in c.items()}
    g = _at_depths(_poses(c, s, hand, down=table_down(part)), s, hand)
    n_near = (n_all - len(pre)) * (len(g["widths"]) // max(len(pre), 1))
    done("poses")

    # Thinning in pose space (:func:`thin_poses`, the one rule for both contact sources),
    # greedy over the collision-free poses, best of the cheap score terms (centre of mass,
    # jaw margin) first; checked lazily: only the poses the greedy pass would keep are
    # checked, a colliding one is dropped and the pass repeated, until all it keeps are
    # clear (the same set as thinning all collision-free poses, fewer checks).
    cheap = _com_margin_terms(part, g, hand) @ np.array([s.w_com, s.w_margin])
    order = np.lexsort((np.arange(len(cheap)), -cheap))
    g = {k: v[order] for k, v in g.items()}
    ptr, nb = _pose_neighbours(g["poses"], s.spacing, s.pose_angle, hand)
    ptr, nb = ptr.tolist(), nb.tolist()  # the greedy pass is repeated
    alive = np.ones(len(order), dtype=bool)
    checked = np.zeros(len(order), dtype=bool)
    scenes = _Scenes(part, hand)
    n_open = n_closed = 0
    hits: dict[str, int] = {}
    while True:
        kept = _greedy(ptr, nb, alive)
        todo = np.flatnonzero(kept & ~checked)
        if todo.size == 0:
            break
        st: dict[str, int] = {}
        clear, o, cl = _filter_collisions(
            part, hand, g["poses"][todo], g["widths"][todo], s, workers, st, scenes=scenes
        )
        n_open, n_closed = n_open + o, n_closed + cl
        for k, v in st.items():
            hits[k] = hits.get(k, 0) + v
        checked[todo] = True
        alive[todo[~clear]] = False
    stats.update(hits)
    # A pose checked clear but dropped by a later pass is a near-duplicate of a kept one.
    late = int((checked & alive & ~kept).sum())
    stats["poses"] = int(checked.sum()) - late
    stats["poses_near_duplicate"] = int(n_near + len(order) - stats["poses"])
    stats["collide_open"] = n_open
    stats["collide_grasp"] = n_closed
    g = {k: v[kept] for k, v in g.items()}
    stats["grasps"] = int(kept.sum())
    done("collision")
    if not kept.any():
        done("score")
        return result(
            GraspStatus.ALL_COLLIDE,
            f"{part.name}: no grasps: all {stats['poses']} hand poses hit the part "
            f"({n_open} open, {n_closed} more at the grasp width): " + _hit_summary(stats, hand, s),
        )

    g["score_terms"] = _score_terms(part, facets, g, s, hand)
    w = np.array([s.w_area, s.w_com, s.w_margin])
    g["scores"] = g["score_terms"] @ w / w.sum()
    order = np.lexsort((np.arange(len(g["scores"])), -g["scores"]))
    stats["grasps_over_max"] = 0
    if 0 < s.max_grasps < len(order):
        stats["grasps_over_max"] = int(len(order) - s.max_grasps)
        order = order[: s.max_grasps]
    g = {k: np.ascontiguousarray(v[order]) for k, v in g.items()}
    done("score")
    n = len(g["scores"])
    return result(
        GraspStatus.FOUND,
        f"{part.name}: {n} grasps ({stats['contacts']} contact pairs: "
        f"{stats['contacts_facet']} on facets, {stats['contacts_antipodal']} on the surface"
        + (f", {stats['contacts_edge']} on edges" if stats["contacts_edge"] else "")
        + f"; x {s.rotation_steps} rotations x {s.depth_steps} depths = {stats['poses']} poses, "
        f"{n_open + n_closed} hit the part)",
        g,
    )


#: The edge source's random stream, ``default_rng([seed, EDGE_STREAM])``.
EDGE_STREAM = 0xED6E

#: Rays cast x triangles tested: the antipodal sampler's cost. Fine meshes get fewer samples
#: (never under RAY_FLOOR), so a 20k-triangle part plans in about the time of a coarse one.
RAY_BUDGET = 4_000_000
RAY_FLOOR = 1000


def _antipodal_budget(s: GraspPlannerSettings, n_faces: int) -> int:
    """The antipodal sample count: ``antipodal_samples``, capped by RAY_BUDGET."""
    cap = max(RAY_FLOOR, RAY_BUDGET // max(n_faces, 1))
    return min(s.antipodal_samples, cap)


def _facet_contacts_inside(mesh, facets: Facets, c: dict) -> np.ndarray:
    """Mask of the facet contact pairs with a contact inside another shell of the mesh (a
    facet lies in one shell: any of its faces names the contact's own shell)."""
    labels = np.asarray(facets.labels, dtype=np.int64)
    face_of = np.zeros(labels.max() + 1, dtype=np.int64)
    face_of[labels[::-1]] = np.arange(len(labels))[::-1]
    p_in = inside_other_shell(mesh, c["p"], face_of[c["fa"]], c["n_p"])
    q_in = inside_other_shell(mesh, c["q"], face_of[c["fb"]], c["n_q"])
    return p_in | q_in


def curved_facets(mesh, facets: Facets, sharp_cos: float) -> np.ndarray:
    """Indices of the facets that are pieces of a curved surface: they meet a neighbour
    facet along an edge that is not sharp (the faces' normals within ``acos(sharp_cos)``).
    A box's or a hex prism's faces meet only at sharp edges: plain facets."""
    adj = np.asarray(mesh.face_adjacency, dtype=np.int64).reshape(-1, 2)
    if len(adj) == 0:
        return np.zeros(0, dtype=np.int64)
    angles = np.asarray(mesh.face_adjacency_angles, dtype=np.float64)
    la, lb = facets.labels[adj[:, 0]], facets.labels[adj[:, 1]]
    smooth = (la != lb) & (angles <= np.arccos(np.clip(sharp_cos, -1.0, 1.0)) + 1e-9)
    return np.unique(np.concatenate([la[smooth], lb[smooth]])).astype(np.int64)


def thin_poses(poses: np.ndarray, spacing: float, angle: float, hand: Hand) -> np.ndarray:
    """Indices (n,) of a subset of ``poses`` (N, 4, 4) ``T_part_tcp`` in which no two are
    near: greedy in the given order (best first), a pose is dropped when a kept one lies
    within the ellipsoid ``|do|^2 / spacing^2 + (|dy|^2 + |dz|^2) / c^2 < 1``, ``o`` the TCP
    position (m), ``y`` / ``z`` the closing and approach axes, ``c = 2 sin(angle / 2)`` the
    chord of ``angle`` rad (so two poses ``angle`` apart about one axis, or ``spacing``
    apart, are both kept). For a hand symmetric under 180 deg about z, ``y`` and ``-y`` are
    the same pose. The one rule for grasps of both contact sources: the count then measures
    the part's graspable surface, not its tessellation or how densely it was sampled."""
    ptr, nb = _pose_neighbours(poses, spacing, angle, hand)
    return np.flatnonzero(_greedy(ptr, nb, np.ones(len(poses), dtype=bool)))


def _pose_neighbours(poses, spacing: float, angle: float, hand: Hand):
    """CSR lists ``(ptr (N + 1,), nb)``: for each pose the later poses near it (the
    :func:`thin_poses` ellipsoid); ``nb[ptr[i]:ptr[i + 1]]`` are those of pose i."""
    n = len(poses)
    if n == 0 or (spacing <= 0 and angle <= 0):
        return np.zeros(n + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    from scipy.spatial import cKDTree

    o, y, z = poses[:, :3, 3], poses[:, :3, 1].copy(), poses[:, :3, 2]
    if hand.is_symmetric_z180():
        # One sign per axis line: the first clearly non-zero component positive.
        lead = np.argmax(np.abs(y) > 1e-6, axis=1)
        y *= np.where(y[np.arange(n), lead] < 0, -1.0, 1.0)[:, None]
    chord = 2 * np.sin(angle / 2)
    emb = np.hstack([o / max(spacing, 1e-12), y / max(chord, 1e-12), z / max(chord, 1e-12)])
    pairs = cKDTree(emb).query_pairs(1.0 - 1e-9, output_type="ndarray").reshape(-1, 2)
    a, b = pairs.min(axis=1), pairs.max(axis=1)
    srt = np.lexsort((b, a))
    a, b = a[srt], b[srt]
    return np.searchsorted(a, np.arange(n + 1)), b


def _greedy(ptr, nb, alive: np.ndarray) -> np.ndarray:
    """Keep mask (N,): in index order, an ``alive`` pose not near an earlier kept one is
    kept (and makes its later neighbours near one). ``ptr`` / ``nb`` may be given as lists
    (``.tolist()``) when the pass is repeated."""
    n = len(alive)
    # Plain lists: this loop is the one per-pose Python loop, list indexing is the fast one.
    al = alive.tolist()
    pl = ptr if isinstance(ptr, list) else ptr.tolist()
    nbl = nb if isinstance(nb, list) else nb.tolist()
    dom, kp = [False] * n, [False] * n
    for i in range(n):
        if al[i] and not dom[i]:
            kp[i] = True
            for j in nbl[pl[i] : pl[i + 1]]:
                dom[j] = True
    return np.asarray(kp, dtype=bool)


def _empty_contacts() -> dict:
    v = np.zeros((0, 3))
    i = np.zeros(0, dtype=np.int64)
    return {"p": v, "q": v, "y": v, "width": np.zeros(0), "n_p": v, "n_q": v, "fa": i, "fb": i}


def _antipodal_summary(st: dict, s: GraspPlannerSettings) -> str:
    return (
        f"{st.get('antipodal_thinned', 0)} sampled ({st.get('antipodal_lines', 0)} closing "
        f"lines: {st.get('antipodal_no_exit', 0)} with no "
        f"opposite side, {st.get('antipodal_friction', 0)} outside the friction cone (mu "
        f"{s.friction:g}), {st.get('antipodal_too_wide', 0)} wider than the jaw, "
        f"{st.get('antipodal_near_edge', 0)} within {s.border_margin * 1000:g} mm of an edge)"
    )


def _hit_summary(stats: dict, hand: Hand, s: GraspPlannerSettings) -> str:
    """'palm 12, finger_pos 30 (open); finger_pos 4 (sinks > 1 mm)' from the stats."""
    parts = []
    for key, what in (("hit_open", "open"), ("hit_grasp", f"sinks > {_mm(s.penetration_tol)}")):
        hits = [(p.name, stats.get(f"{key}_{p.name}", 0)) for p in hand.pieces]
        hits = [f"{n} {v}" for n, v in sorted(hits, key=lambda kv: -kv[1]) if v]
        if hits:
            parts.append(", ".join(hits) + f" ({what})")
    return "; ".join(parts) if parts else "no piece named"


def _mm(x: float) -> str:
    return f"{x * 1000:g} mm"


def _empty_arrays() -> dict:
    return {
        "poses": np.zeros((0, 4, 4)),
        "widths": np.zeros(0),
        "contacts": np.zeros((0, 2, 3)),
        "normals": np.zeros((0, 2, 3)),
        "scores": np.zeros(0),
        "score_terms": np.zeros((0, 3)),
        "facets": np.zeros((0, 2), dtype=np.int64),
    }


def find_facet_pairs(part: Part, facets: Facets, pair_cos: float) -> dict:
    """Opposite facet pairs facing apart. ``a`` (P,) is the larger facet (contacts are
    sampled on it), ``b`` (P,) the other, ``axis`` (P, 3) unit from b's side to a's
    (``normalize(n_a - n_b)``), ``dist`` (P,) m the centroid distance along it, ``lower``
    (P,) a lower bound of any contact distance, ``side_overlap`` (P,) whether the facets'
    bounding spheres overlap sideways."""
    n = facets.normals
    k = len(n)
    ii, jj = [], []
    chunk = max(1, 4_000_000 // max(k, 1))
    for s in range(0, k, chunk):
        d = n[s : s + chunk] @ n.T
        i, j = np.nonzero(d <= -pair_cos)
        i = i + s
        m = i < j
        ii.append(i[m])
        jj.append(j[m])
    i = np.concatenate(ii) if ii else np.zeros(0, np.int64)
    j = np.concatenate(jj) if jj else np.zeros(0, np.int64)
    n_opposite = len(i)
    # Contacts go on the larger facet (ties: the lower index).
    swap = facets.areas[j] > facets.areas[i]
    a = np.where(swap, j, i)
    b = np.where(swap, i, j)
    axis = n[a] - n[b]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    dc = facets.centroids[a] - facets.centroids[b]
    dist = np.einsum("ij,ij->i", dc, axis)
    apart = dist > 0
    a, b, axis, dc, dist = a[apart], b[apart], axis[apart], dc[apart], dist[apart]

    # The smallest distance along the axis between any vertex of a and any vertex of b:
    # no contact pair of the two facets is closer than this.
    tris = np.asarray(part.mesh.triangles, dtype=np.float64)
    verts: dict[int, np.ndarray] = {}

    def vk(k: int) -> np.ndarray:
        if k not in verts:
            verts[k] = tris[facets.faces_of(k)].reshape(-1, 3)
        return verts[k]

    lower = np.array(
        [(vk(int(i)) @ x).min() - (vk(int(j)) @ x).max() for i, j, x in zip(a, b, axis)]
    )
    radius = _facet_radii(facets)
    lateral = np.linalg.norm(dc - dist[:, None] * axis, axis=1)
    side_overlap = lateral <= radius[a] + radius[b]
    return {
        "a": a,
        "b": b,
        "axis": axis,
        "dist": dist,
        "lower": lower,
        "side_overlap": side_overlap,
        "n_opposite": n_opposite,
    }


def _facet_radii(facets: Facets) -> np.ndarray:
    k = len(facets)
    lab = np.repeat(np.arange(k), np.diff(facets.border_ptr))
    pts = facets.border[:, 0]
    d = np.linalg.norm(pts - facets.centroids[lab], axis=1)
    r = np.zeros(k)
    np.maximum.at(r, lab, d)
    return r


def find_contacts(part, facets, pa, pb, axis, s, hand, max_fit, rng, stats) -> dict:
    """Contact pairs: ``p`` (C, 3) on facet a (the +y finger), ``q`` (C, 3) on b, ``y``
    (C, 3) the pair axis, ``width`` (C,), ``n_p``/``n_q`` (C, 3) outward face normals,
    ``fa``/``fb`` (C,) facet indices."""
    mesh = part.mesh
    tris = np.asarray(mesh.triangles, dtype=np.float64)
    fnorm = np.asarray(mesh.face_normals, dtype=np.float64)
    area = np.asarray(mesh.area_faces, dtype=np.float64)

    # Sample on the faces of the facets that carry contacts.
    src = np.unique(pa)
    faces = np.concatenate([facets.faces_of(int(k)) for k in src])
    faces.sort()
    n_samples = int(
        np.clip(round(s.samples_per_vertex * len(mesh.vertices)), s.min_samples, s.max_samples)
    )
    w = area[faces] / area[faces].sum()
    pick = faces[rng.choice(len(faces), size=n_samples, p=w)]
    r1, r2 = rng.random((2, n_samples))
    sq = np.sqrt(r1)
    bary = np.column_stack([1 - sq, sq * (1 - r2), sq * r2])
    pts = np.einsum("ni,nij->nj", bary, tris[pick])
    # Each facet's centre goes first: a facet too small for the random samples to land
    # inside its border margin (a 5 mm pin's end) is not paired by luck.
    c_pts, c_pick = facet_centres(tris, facets, src)
    pts, pick = np.concatenate([c_pts, pts]), np.concatenate([c_pick, pick])
    lab = facets.labels[pick]
    stats["samples"] = int(len(pts))

    # Border margin and thinning, per facet (points kept in sample order).
    kept_idx = []
    n_off_border = 0
    for k in src:
        idx = np.flatnonzero(lab == k)
        if idx.size == 0:
            continue
        ok = (
            segment_distance(pts[idx], facets.border_of(int(k)), s.border_margin) >= s.border_margin
        )
        idx = idx[ok]
        n_off_border += idx.size
        kept_idx.append(idx[thin_points(pts[idx], s.spacing)])
    kept = np.concatenate(kept_idx) if kept_idx else np.zeros(0, np.int64)
    kept.sort()
    stats["samples_off_border"] = n_off_border
    stats["samples_thinned"] = int(kept.size)

    out = {k: [] for k in ("p", "q", "y", "width", "n_p", "n_q", "fa", "fb")}
    n_hits = n_jaw = 0
    klab = lab[kept]
    for a, b, y in zip(pa, pb, axis):
        idx = kept[klab == a]
        if idx.size == 0:
            continue
        fb = facets.faces_of(int(b))
        hit, t = cast_along(pts[idx], -y, tris[fb], forward=True)
        ok = hit >= 0
        n_hits += int(ok.sum())
        ok &= (t >= hand.min_width) & (t <= max_fit)
        n_jaw += int(ok.sum())
        if not ok.any():
            continue
        idx, hit, t = idx[ok], hit[ok], t[ok]
        q = pts[idx] - t[:, None] * y
        ok = segment_distance(q, facets.border_of(int(b)), s.border_margin) >= s.border_margin
        if not ok.any():
            continue
        idx, hit, t, q = idx[ok], hit[ok], t[ok], q[ok]
        out["p"].append(pts[idx])
        out["q"].append(q)
        out["y"].append(np.broadcast_to(y, q.shape))
        out["width"].append(t)
        out["n_p"].append(fnorm[pick[idx]])
        out["n_q"].append(fnorm[fb[hit]])
        out["fa"].append(np.full(len(idx), a))
        out["fb"].append(np.full(len(idx), b))
    stats["contact_hits"] = n_hits
    stats["contacts_in_jaw"] = n_jaw
    res = {
        k: (
            np.concatenate(v)
            if v
            else np.zeros((0, 3) if k in ("p", "q", "y", "n_p", "n_q") else 0)
        )
        for k, v in out.items()
    }
    stats["contacts"] = int(len(res["p"]))
    return res


def facet_centres(tris: np.ndarray, facets: Facets, ks) -> tuple[np.ndarray, np.ndarray]:
    """A point (K, 3) on each facet of ``ks`` (K,) and its face (K,): the facet's centroid
    when it lies on one of the facet's faces (within 1e-9 of its plane), else the centroid
    of the facet's face nearest to it."""
    pts, faces = [], []
    for k in ks:
        fk = facets.faces_of(int(k))
        t = tris[fk]
        c = facets.centroids[int(k)]
        e1, e2, w = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0], c - t[:, 0]
        n = np.cross(e1, e2)
        nn = np.einsum("ij,ij->i", n, n)
        ok = nn > 0
        nn = np.where(ok, nn, 1.0)
        u = np.einsum("ij,ij->i", np.cross(w, e2), n) / nn
        v = np.einsum("ij,ij->i", np.cross(e1, w), n) / nn
        off = np.abs(np.einsum("ij,ij->i", w, n)) / np.sqrt(nn)
        inside = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (off <= 1e-9)
        if inside.any():
            j = int(np.argmax(inside))
            pts.append(c)
        else:
            j = int(np.argmin(np.linalg.norm(t.mean(axis=1) - c, axis=1)))
            pts.append(t[j].mean(axis=0))
        faces.append(fk[j])
    if not pts:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    return np.array(pts), np.array(faces, dtype=np.int64)


#: :func:`table_down` looks for a placement only when the part's convex hull has at most
#: this many faces (trimesh's stable poses cost about 0.2 ms per hull face).
HULL_FACES_MAX = 300


def table_down(part: Part) -> np.ndarray | None:
    """The table's downward direction (3,) in the part frame in the part's most probable
    stable placement (:func:`dualasm.placement.stable_placements`), or None when it has
    none (a flat or degenerate hull) or its convex hull has more than
    :data:`HULL_FACES_MAX` faces: a round part (a sphere, a finely tessellated cylinder or
    capsule) rests on one of many hull faces, none much more probable than the others, and
    the search would spend longer on it than on the grasps."""
    from ..placement import stable_placements

    try:
        if len(part.mesh.convex_hull.faces) > HULL_FACES_MAX:
            return None
        # The default limit: the pipeline's own query of the mesh-facts cache.
        place = stable_placements((part.vertices, part.faces), center_mass=part.center_mass)[0]
    except InputError:
        return None
    return -np.asarray(place.T_table_part, dtype=np.float64)[2, :3]


def _poses(c: dict, s: GraspPlannerSettings, hand: Hand, down=None) -> dict:
    """Hand poses (N = C * rotation_steps [* 2 for an asymmetric hand]) from contacts.

    The approach directions of a contact pair are ``rotation_steps`` equal steps about its
    closing axis y. With ``down`` (3,) (the table's -z in the part frame, see
    :func:`table_down`) the steps are turned, by at most half a step, so that one of them
    is the approach closest to straight down: a part lying on the table is picked from
    above, and a top-down pinch that the fixed steps would miss by up to half a step (its
    fingers then tilted into the table) is not left to chance. Steps that already hold
    that direction are not turned."""
    y = c["y"]
    C = len(y)
    e = np.zeros((C, 3))
    e[np.arange(C), np.argmin(np.abs(y), axis=1)] = 1.0
    u = e - np.einsum("ij,ij->i", e, y)[:, None] * y
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(y, u)  # (u, v, y) right-handed
    S = s.rotation_steps
    step = 2 * np.pi / S
    phase = np.zeros(C)
    if down is not None and C:
        d = np.asarray(down, dtype=np.float64)
        du, dv = u @ d, v @ d
        flat = np.hypot(du, dv) > 1e-6  # y not along the vertical
        off = np.arctan2(dv, du)
        off -= step * np.round(off / step)
        phase = np.where(flat & (np.abs(off) > 1e-12), off, 0.0)
    th = phase[:, None] + step * np.arange(S)[None, :]
    z = np.cos(th)[:, :, None] * u[:, None] + np.sin(th)[:, :, None] * v[:, None]
    yy = np.broadcast_to(y[:, None], z.shape)
    x = np.cross(yy, z)
    S = s.rotation_steps
    T = np.zeros((C, S, 4, 4))
    T[..., :3, 0], T[..., :3, 1], T[..., :3, 2] = x, yy, z
    T[..., :3, 3] = ((c["p"] + c["q"]) / 2)[:, None]
    T[..., 3, 3] = 1.0
    rep = lambda a: np.repeat(a, S, axis=0)  # noqa: E731
    g = {
        "poses": T.reshape(-1, 4, 4),
        "widths": rep(c["width"]),
        "contacts": rep(np.stack([c["p"], c["q"]], axis=1)),
        "normals": rep(np.stack([c["n_p"], c["n_q"]], axis=1)),
        "facets": rep(np.stack([c["fa"], c["fb"]], axis=1).astype(np.int64)),
    }
    if not hand.is_symmetric_z180():
        flip = np.diag([-1.0, -1.0, 1.0, 1.0])
        g = {
            "poses": np.concatenate([g["poses"], g["poses"] @ flip]),
            "widths": np.concatenate([g["widths"], g["widths"]]),
            "contacts": np.concatenate([g["contacts"], g["contacts"][:, ::-1]]),
            "normals": np.concatenate([g["normals"], g["normals"][:, ::-1]]),
            "facets": np.concatenate([g["facets"], g["facets"][:, ::-1]]),
        }
    return g


def pad_depths(s: GraspPlannerSettings, hand: Hand) -> np.ndarray:
    """The contact positions (D,) m along the pad (TCP z): ``depth_steps`` from the pad
    centre (0) to ``tip_margin`` short of where the fingers' inner faces end
    (:func:`finger_face_end`; at least the pad's tip end ``pad_length / 2``)."""
    D = s.depth_steps
    deepest = max(hand.pad_length / 2, finger_face_end(hand) - s.tip_margin)
    return deepest * (np.arange(D) / (D - 1) if D > 1 else np.zeros(1))


def finger_face_end(hand: Hand) -> float:
    """How far (m, along TCP z) the fingers' inner (closing) faces reach: per moving piece
    the largest z of its vertices on its innermost plane across the jaw, the smallest over
    the pieces (``pad_length / 2`` for a hand without moving pieces). A contact short of it
    lies on the finger's face: for the 2F-85 the flat inner face runs 5 mm past the nominal
    pad, to the fingertip, which is what lets it pinch a 5 mm part lying on the table."""
    ends = []
    for p in hand.pieces:
        if p.moves == 0:
            continue
        v = p.vertices_at(0.0)
        inner = np.abs(v[:, 1]) <= np.abs(v[:, 1]).min() + 1e-6
        ends.append(float(v[inner, 2].max()))
    return min(ends) if ends else hand.pad_length / 2


def _at_depths(g: dict, s: GraspPlannerSettings, hand: Hand) -> dict:
    """Each pose of ``g`` (TCP at the contacts' midpoint) at every :func:`pad_depths`
    depth: the TCP moved back along -z so that the contacts sit at that z on the pads."""
    dz = pad_depths(s, hand)
    D = len(dz)
    out = {k: np.repeat(v, D, axis=0) for k, v in g.items()}
    z = out["poses"][:, :3, 2]
    out["poses"][:, :3, 3] -= np.tile(dz, len(g["poses"]))[:, None] * z
    return out


def _filter_collisions(
    part, hand, poses, widths, s, workers, stats: dict | None = None, depths=None, scenes=None
) -> tuple[np.ndarray, int, int]:
    """Keep mask (N,) of the poses whose whole hand clears the part open and whose fingers
    clear it at the grasp, backed off ``penetration_tol`` each, and the counts rejected
    open / (additionally) at the grasp. ``stats`` gets, per hand piece, how many rejected
    poses that piece hit: ``hit_open_<piece>`` open, ``hit_grasp_<piece>`` at the grasp (a
    pose that hits with two pieces counts for both).

    ``depths`` (D,) m, when the poses come from :func:`_at_depths` (D consecutive poses per
    contact pair and rotation, the TCP moved back by ``depths[k]``): the fingers of all D
    are first checked in one go, swept along z over the depths (convex hull); only where
    the sweep hits are the D checked one by one. The answer is the same."""
    stats = {} if stats is None else stats
    scenes = _Scenes(part, hand) if scenes is None else scenes
    open_w = np.minimum(widths + s.open_clearance, hand.max_width)
    hit_open = hand_collides(part, hand, open_w, poses, workers=workers, scene=scenes.all)
    idx = np.flatnonzero(hit_open)
    names = [p.name for p in hand.pieces]
    stats.update(zip((f"hit_open_{n}" for n in names),
                     scenes.piece_hits(names, open_w[idx], poses[idx], workers)))  # fmt: skip
    rest = np.flatnonzero(~hit_open)
    hit_closed = np.zeros(len(poses), dtype=bool)
    fingers = [p for p in hand.pieces if p.moves != 0]
    closed_w = np.minimum(widths + 2 * s.penetration_tol, hand.max_width)
    D = 1 if depths is None else len(depths)
    swept = scenes.swept(np.asarray(depths)) if D > 1 and len(poses) % D == 0 else None
    if fingers and rest.size and swept is not None:
        # Depth-0 frame of each group of D: T_part_tcp(k) = T0 Trans(0, 0, -depths[k]).
        base = np.unique(rest // D)
        T0 = poses[base * D].copy()
        T0[:, :3, 3] += depths[0] * T0[:, :3, 2]
        sweep_hit = np.zeros(len(poses) // D, dtype=bool)
        sweep_hit[base] = hand_collides(
            part, hand, closed_w[base * D], T0, workers=workers, scene=swept, round_up=False
        )
        rest = rest[sweep_hit[rest // D]]
    if fingers and rest.size:
        hit_closed[rest] = hand_collides(
            part, hand, closed_w[rest], poses[rest], workers=workers, scene=scenes.fingers,
            round_up=False,
        )  # fmt: skip
        idx = rest[hit_closed[rest]]
        names = [p.name for p in fingers]
        counts = scenes.piece_hits(names, closed_w[idx], poses[idx], workers, round_up=False)
        stats.update(zip((f"hit_grasp_{n}" for n in names), counts))
    else:
        for p in fingers:
            stats[f"hit_grasp_{p.name}"] = 0
    keep = ~(hit_open | hit_closed)
    return keep, int(hit_open.sum()), int(hit_closed.sum())


class _Scenes:
    """Hand-only scenes with the part: the whole hand (``all``), its moving pieces
    (``fingers``) and, built on demand, each piece alone and the fingers swept over the
    contact depths."""

    def __init__(self, part: Part, hand: Hand):
        self.part, self.hand = part, hand
        self.all = _part_scene(part, hand)
        self._one: dict[str, object] = {}
        fingers = tuple(p for p in hand.pieces if p.moves != 0)
        self.fingers = _part_scene(part, _sub_hand(hand, fingers)) if fingers else None

    def count_hits(self, piece: str, widths, poses, workers: int, round_up: bool = True) -> int:
        if len(poses) == 0:
            return 0
        if piece not in self._one:
            pieces = tuple(p for p in self.hand.pieces if p.name == piece)
            self._one[piece] = _part_scene(self.part, _sub_hand(self.hand, pieces))
        hit = hand_collides(
            self.part, self.hand, widths, poses, workers=workers, scene=self._one[piece],
            round_up=round_up,
        )  # fmt: skip
        return int(hit.sum())

    def piece_hits(self, names, widths, poses, workers: int, round_up: bool = True) -> list:
        """Per piece of ``names``, how many of ``poses`` (all hit by those pieces together)
        it hits. A pose no earlier piece hits is hit by the last one: the last piece is
        only checked where an earlier one hit."""
        n = len(poses)
        if n == 0:
            return [0] * len(names)
        some = np.zeros(n, dtype=bool)
        out = []
        for k, name in enumerate(names):
            if k == len(names) - 1 and k > 0:
                idx = np.flatnonzero(some)
                hit = self.count_hits(name, widths[idx], poses[idx], workers, round_up)
                out.append(int(n - idx.size) + hit)
                break
            mask = self.hit_mask(name, widths, poses, workers, round_up)
            some |= mask
            out.append(int(mask.sum()))
        return out

    def hit_mask(self, piece: str, widths, poses, workers: int, round_up: bool = True):
        if piece not in self._one:
            pieces = tuple(p for p in self.hand.pieces if p.name == piece)
            self._one[piece] = _part_scene(self.part, _sub_hand(self.hand, pieces))
        return hand_collides(
            self.part, self.hand, widths, poses, workers=workers, scene=self._one[piece],
            round_up=round_up,
        )  # fmt: skip

    def swept(self, depths: np.ndarray):
        """A scene with the fingers swept from TCP z offset ``-depths.min()`` to
        ``-depths.max()`` (the convex hull of both), or None for fingers of too many
        vertices for :func:`small_convex_hull`."""
        hand = _swept_fingers(self.hand, float(depths.min()), float(depths.max()))
        return None if hand is None else _part_scene(self.part, hand)


_SWEPT: dict[tuple[str, float, float], Hand | None] = {}


def _swept_fingers(hand: Hand, lo: float, hi: float) -> Hand | None:
    key = (hand.params_sha256, lo, hi)
    if key not in _SWEPT:
        pieces = []
        for p in hand.pieces:
            if p.moves == 0:
                continue
            if len(p.vertices) > 48:
                pieces = None
                break
            v = np.vstack([p.vertices - [0.0, 0.0, lo], p.vertices - [0.0, 0.0, hi]])
            V, F = small_convex_hull(v)
            pieces.append(HandPiece(p.name, V, F, p.moves, p.rotate_z_180))
        _SWEPT[key] = _sub_hand(hand, tuple(pieces)) if pieces else None
    return _SWEPT[key]


def _sub_hand(hand: Hand, pieces: tuple) -> Hand:
    """A hand made of some of ``hand``'s pieces (same jaw and pad), for per-piece checks."""
    names = "+".join(p.name for p in pieces)
    return Hand(
        name=f"{hand.name}[{names}]",
        max_width=hand.max_width,
        min_width=hand.min_width,
        pad_length=hand.pad_length,
        pad_width=hand.pad_width,
        pieces=pieces,
    )


#: Jaw widths are rounded up to this step (m) so poses can be checked in batches.
WIDTH_STEP = 1e-4


def hand_collides(
    part, hand, widths, poses, *, workers: int = 1, scene=None, round_up: bool = True
) -> np.ndarray:
    """True (N,) where the hand at jaw width ``widths`` (N,) m and pose ``poses`` (N, 4, 4)
    ``T_part_tcp`` intersects ``part`` (a :class:`Part` or anything :func:`load_part`
    takes, in m). Runs the C++ hand-only batch check (:meth:`dualasm.Scene.check_hand`,
    FCL, GIL released, ``workers`` threads) once per distinct width; widths are rounded up
    (``round_up=False``: down) to :data:`WIDTH_STEP` (0.1 mm) and capped at the hand's
    ``max_width``. A hand fully inside a closed part counts as a collision. ``scene``
    reuses a scene from :func:`_part_scene`.
    """
    hand = as_hand(hand)
    part = load_part(part)
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    widths = np.broadcast_to(np.asarray(widths, dtype=np.float64), (len(poses),))
    scene = _part_scene(part, hand) if scene is None else scene
    steps = widths / WIDTH_STEP
    steps = np.ceil(steps - 1e-9) if round_up else np.floor(steps + 1e-9)
    q = np.minimum(steps * WIDTH_STEP, hand.max_width)
    out = np.zeros(len(poses), dtype=bool)
    uniq, inv = np.unique(q, return_inverse=True)
    inv = inv.ravel()
    order = np.argsort(inv, kind="stable")
    bounds = np.searchsorted(inv[order], np.arange(len(uniq) + 1))
    for k, w in enumerate(uniq):
        idx = order[bounds[k] : bounds[k + 1]]
        out[idx] = scene.check_hand(float(w), poses[idx], ("part",), workers=workers)
    return out


def _part_scene(part: Part, hand: Hand):
    """A hand-only :class:`dualasm.Scene` with ``part`` (object "part") at the origin."""
    import warnings

    from ..mesh import MeshWarning
    from ..scene import Scene

    scene = Scene(None, hand)
    with warnings.catch_warnings():
        # An open part mesh has no inside; the planner still uses its surface.
        warnings.simplefilter("ignore", MeshWarning)
        scene.add_object("part", (part.vertices, part.faces), np.eye(4))
    return scene


def _score_terms(part: Part, facets: Facets, g: dict, s: GraspPlannerSettings, hand: Hand):
    """(N, 3) ``(area, com, margin)`` score terms, each in [0, 1]."""
    n = len(g["widths"])
    T = g["poses"]
    o, x, y, z = T[:, :3, 3], T[:, :3, 0], T[:, :3, 1], T[:, :3, 2]
    # Contact-area overlap: pad grid lines along y that hit both contact facets.
    G = s.pad_grid
    gx = np.linspace(-hand.pad_width / 2, hand.pad_width / 2, G) if G > 1 else np.zeros(1)
    gz = np.linspace(-hand.pad_length / 2, hand.pad_length / 2, G) if G > 1 else np.zeros(1)
    tris = np.asarray(part.mesh.triangles, dtype=np.float64)
    area = np.zeros(n)
    # The grid of a grasp whose contacts sit at depth dz on the pads is that of the grasp at
    # depth 0 (TCP at the contacts' midpoint) shifted by -dz along z: grasps that differ
    # only in depth share one grid, and its lines are cast once.
    mid = g["contacts"].mean(axis=1)
    dz = np.einsum("ij,ij->i", mid - o, z)
    # Grasps of one facet pair and one closing axis share their casts (the facet method's
    # contacts of a pair do; a surface contact has an axis of its own).
    key = np.column_stack([g["facets"], np.round(y * 1e9).astype(np.int64)])
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    order = np.argsort(inv, kind="stable")
    bounds = np.searchsorted(inv[order], np.arange(len(first) + 1))
    for k, i0 in enumerate(first):
        idx = order[bounds[k] : bounds[k + 1]]
        frames = np.round(np.column_stack([mid[idx], x[idx], z[idx]]) * 1e9).astype(np.int64)
        _, b_first, b_of = np.unique(frames, axis=0, return_index=True, return_inverse=True)
        b = idx[b_first]  # one grasp per distinct depth-0 frame
        off = np.round((gz[None, :] - dz[idx, None]) * 1e9).astype(np.int64)  # (m, G)
        levels, lev_of = np.unique(off, return_inverse=True)
        lev_of = lev_of.reshape(off.shape)
        lz = levels * 1e-9
        pts = (
            mid[b, None, None]
            + gx[None, :, None, None] * x[b, None, None]
            + lz[None, None, :, None] * z[b, None, None]
        ).reshape(-1, 3)  # (B, Gx, L) lines
        both = np.ones(len(pts), dtype=bool)
        for fk in g["facets"][i0]:
            live = np.flatnonzero(both)  # lines that missed the first facet are done
            both[live] = lines_hit(pts[live], y[i0], tris[facets.faces_of(int(fk))])
        both = both.reshape(len(b), len(gx), len(levels))
        per = both[b_of.ravel()[:, None, None], np.arange(len(gx))[None, :, None], lev_of[:, None]]
        area[idx] = per.reshape(len(idx), -1).mean(axis=1)
    return np.column_stack([area, _com_margin_terms(part, g, hand)])


def _com_margin_terms(part: Part, g: dict, hand: Hand) -> np.ndarray:
    """(N, 2) ``(com, margin)`` score terms, each in [0, 1]."""
    y = g["poses"][:, :3, 1]
    # Distance of the grasp axis (through the contacts, along y) from the centre of mass.
    rel = part.center_mass - g["contacts"].mean(axis=1)
    d = np.linalg.norm(rel - np.einsum("ij,ij->i", rel, y)[:, None] * y, axis=1)
    R = max(float(np.linalg.norm(part.mesh.vertices - part.center_mass, axis=1).max()), 1e-12)
    com = np.clip(1.0 - d / R, 0.0, 1.0)
    margin = np.clip((hand.max_width - g["widths"]) / (hand.max_width - hand.min_width), 0, 1)
    return np.column_stack([com, margin])
