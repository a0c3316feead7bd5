"""Where the human can stand: Pepper's reach, the human's reach, and the main placement.

The human's hand during its contact phase (:func:`hsmm_study.sim.metrics.contact_phase`) is
where the interaction's contact happens. A placement (height offset, distance) is feasible
when that hand lies inside both arms' reach: the human's (the recording itself: its
palm-to-shoulder distances come from the data) and Pepper's (its palm workspace over the
joint limits, :class:`PalmWorkspace`). :func:`reach_feasibility` is the fraction of
contact-phase frames whose human palm centre Pepper's palm centre can reach (within
``tolerance``); :func:`derive_main_placement` searches a grid of placements for the one that
makes the most of them reachable (ties: the one that puts the median contact point closest to
the middle of Pepper's reach shell, then the height offset closest to the natural height 0)
and returns it with the numbers of the derivation.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pandas as pd
import scipy.spatial

from hsmm_study.data.pepper import RIGHT_ARM_LIMITS
from hsmm_study.sim.config import COLLAR_RANGE
from hsmm_study.sim.controllers import ELBOW, SHOULDER, WRIST
from hsmm_study.sim.ik import solve_ik
from hsmm_study.sim.kinematics import arm_points, palm_position
from hsmm_study.sim.metrics import contact_phase
from hsmm_study.sim.scene import HumanPlacement

logger = logging.getLogger(__name__)

#: Samples per joint of the workspace grid (shoulder pitch, shoulder roll, elbow yaw, elbow
#: roll): 140,625 palm positions, at most 1.8 cm from any reachable palm position (measured
#: on 20,000 random poses; 99 % within 1.1 cm), refined by IK where that matters.
WORKSPACE_GRID = (25, 15, 25, 15)
#: Default tolerance (m) of "reachable": Pepper's palm centre within this of the human's.
REACH_TOLERANCE = 0.02
#: Step (m) of the candidate placements of :func:`derive_main_placement`.
CANDIDATE_STEP = 0.05


class PalmWorkspace:
    """The positions Pepper's right palm centre can reach within the joint limits.

    ``distance(points)`` is each point's distance (m) to the workspace: the nearest grid
    sample, refined by the damped least-squares IK (:func:`hsmm_study.sim.ik.solve_ik`)
    started from it wherever the grid alone cannot decide a distance below ``resolution``.
    """

    def __init__(self, grid=WORKSPACE_GRID):
        grid = tuple(int(n) for n in grid)
        if len(grid) != 4 or min(grid) < 2:
            raise ValueError(f"grid must be 4 sample counts >= 2, found {grid}")
        axes = [np.linspace(lo, hi, n) for (lo, hi), n in zip(RIGHT_ARM_LIMITS, grid,
                                                             strict=True)]
        self.angles = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 4)
        self.palms = palm_position(self.angles)
        self.shoulder = arm_points(np.zeros(4))[0]
        # the shoulder-to-palm distance depends on the elbow angles only (both shoulder
        # joints sit at the shoulder): their grid at 0.5 degree steps, limits included
        elbow = [np.linspace(lo, hi, int(np.ceil((hi - lo) / np.deg2rad(0.5))) + 1)
                 for lo, hi in RIGHT_ARM_LIMITS[2:]]
        yaw, roll = (a.ravel() for a in np.meshgrid(*elbow, indexing="ij"))
        poses = np.column_stack([np.zeros_like(yaw), np.full_like(yaw, RIGHT_ARM_LIMITS[1, 1]),
                                 yaw, roll])
        reach = np.linalg.norm(palm_position(poses) - self.shoulder, axis=1)
        #: shoulder-to-palm-centre distance (m): largest and smallest within the limits
        self.max_reach = float(reach.max())
        self.min_reach = float(reach.min())
        # the grid's resolution: the largest distance of a grid cell's centre pose from the
        # nearest sample, an upper bound of the nearest-sample error in practice
        steps = np.array([(hi - lo) / (n - 1) for (lo, hi), n in zip(RIGHT_ARM_LIMITS, grid,
                                                                    strict=True)])
        centres = self.angles[:: max(1, len(self.angles) // 2000)] + steps / 2
        centres = np.minimum(centres, RIGHT_ARM_LIMITS[:, 1])
        self._tree = scipy.spatial.cKDTree(self.palms)
        self.resolution = float(self._tree.query(palm_position(centres))[0].max())

    def nearest_sample(self, points, upper_bound: float = np.inf) -> np.ndarray:
        """Distance (N,) of world points (N, 3) to the nearest grid sample (at least the
        distance to the workspace, at most :attr:`resolution` more in practice); ``inf``
        beyond ``upper_bound`` (much faster for far points)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        return self._tree.query(points, distance_upper_bound=upper_bound)[0]

    def distance(self, points, tolerance: float = REACH_TOLERANCE) -> np.ndarray:
        """Distance (N,) of world points (N, 3) to the workspace; exact (IK-refined) below
        ``tolerance`` + :attr:`resolution`, a lower bound of at least ``tolerance`` above."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if not np.isfinite(points).all():
            raise ValueError("points must be finite world positions (N, 3)")
        nearest, index = self._tree.query(points,
                                          distance_upper_bound=tolerance + self.resolution)
        out = nearest.copy()
        undecided = np.flatnonzero((nearest > tolerance)
                                   & (nearest <= tolerance + self.resolution))
        for i in undecided:
            q = self.angles[index[i]]
            ik = solve_ik(points[i], q, damping=0.01, posture_weight=1e-8, n_iter=30)
            out[i] = min(nearest[i], ik.error)
        return out


@lru_cache(maxsize=2)
def palm_workspace(grid=WORKSPACE_GRID) -> PalmWorkspace:
    """The (cached) :class:`PalmWorkspace` of ``grid``."""
    return PalmWorkspace(grid)


def human_palm_body(leader: np.ndarray, palm_offset: float) -> np.ndarray:
    """The human's palm centre (T, 3) in its body frame, ``palm_offset`` beyond the wrist
    (:meth:`hsmm_study.sim.scene.HumanPlacement.hand_point`)."""
    leader = np.asarray(leader, dtype=float)
    if leader.ndim != 2 or leader.shape[1] < WRIST.stop:
        raise ValueError(f"leader must be (T, >= 9) shoulder, elbow, wrist xyz, found "
                         f"{leader.shape}")
    return HumanPlacement(palm_offset=palm_offset).hand_point(leader[:, ELBOW], leader[:, WRIST])


def contact_palms(demos, palm_offset: float, extension_fraction: float = 0.8
                  ) -> list[np.ndarray]:
    """Per demonstration, the human's palm centres (n_i, 3, body frame) over its contact
    phase."""
    out = []
    for demo in demos:
        phase = contact_phase(demo.leader[:, WRIST], extension_fraction)
        out.append(human_palm_body(demo.leader, palm_offset)[phase])
    return out


def reachable(palms_body: np.ndarray, placement: HumanPlacement,
              workspace: PalmWorkspace | None = None,
              tolerance: float = REACH_TOLERANCE) -> np.ndarray:
    """Boolean (N,): which body-frame human palm centres Pepper's palm centre reaches within
    ``tolerance`` when the human stands at ``placement``."""
    workspace = workspace or palm_workspace()
    return workspace.distance(placement.to_world(palms_body), tolerance) <= tolerance


def reach_feasibility(demos, placement: HumanPlacement, extension_fraction: float = 0.8,
                      workspace: PalmWorkspace | None = None,
                      tolerance: float = REACH_TOLERANCE) -> pd.DataFrame:
    """Per demonstration: its contact-phase frames (``n_frames``), the fraction Pepper can
    reach (``reach_feasibility``) and the fraction within Pepper's largest shoulder-to-palm
    distance (``within_reach_sphere``)."""
    workspace = workspace or palm_workspace()
    rows = []
    for demo, palms in zip(demos, contact_palms(demos, placement.palm_offset,
                                                extension_fraction), strict=True):
        world = placement.to_world(palms)
        sphere = np.linalg.norm(world - workspace.shoulder, axis=1) <= workspace.max_reach
        ok = workspace.distance(world, tolerance) <= tolerance
        rows.append({"demo": demo.source_id, "interaction": demo.interaction,
                     "n_frames": len(palms), "reach_feasibility": float(ok.mean()),
                     "within_reach_sphere": float(sphere.mean())})
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class PlacementDerivation:
    """The main placement and how it was found (:func:`derive_main_placement`)."""

    height_offset: float
    distance: float
    numbers: pd.DataFrame  # quantity, value, unit, note
    # height_offset, human_distance, reach_feasibility_grid, reach_feasibility (pooled frames;
    # the exact one only for the refined candidates), contact_point_off_middle (m)
    grid: pd.DataFrame


def derive_main_placement(demos, *, lateral: float, collar_height: float, palm_offset: float,
                          extension_fraction: float = 0.8,
                          height_offsets=None, distances=None,
                          tolerance: float = REACH_TOLERANCE, n_refined: int = 10,
                          workspace: PalmWorkspace | None = None) -> PlacementDerivation:
    """The placement (height offset, distance) at which Pepper reaches the largest fraction
    of the contact-phase palm positions of ``demos`` (pooled frames); ties go to the one
    whose median contact point is closest to the middle of Pepper's reach shell (halfway
    between its smallest and largest shoulder-to-palm distance:
    ``contact_point_off_middle``), then to the height offset closest to 0. The candidate
    grid defaults to the height offsets that keep the collar in
    :data:`~hsmm_study.sim.config.COLLAR_RANGE` (-0.95..0.75 m for a 1.45 m collar) and
    distances 0.3..1.5 m, in :data:`CANDIDATE_STEP` (0.05 m) steps;
    each candidate is scored by the workspace grid alone (``reach_feasibility_grid``, a lower
    bound) and the ``n_refined`` best (with ties) exactly (``reach_feasibility``), among which
    the main placement is chosen.
    """
    demos = list(demos)
    if not demos:
        raise ValueError("derive_main_placement needs at least one demonstration, found none")
    workspace = workspace or palm_workspace()
    if height_offsets is None:  # 0.05 m steps keeping the collar in COLLAR_RANGE
        low, high = (np.array(COLLAR_RANGE) - collar_height) / CANDIDATE_STEP
        heights = np.round(np.arange(np.ceil(low - 1e-9), np.floor(high + 1e-9) + 1)
                           * CANDIDATE_STEP, 2)
    else:
        heights = np.asarray(height_offsets, dtype=float)
    dists = (np.round(np.arange(0.3, 1.5 + 1e-9, CANDIDATE_STEP), 2) if distances is None
             else np.asarray(distances, dtype=float))
    palms = np.concatenate(contact_palms(demos, palm_offset, extension_fraction))

    def placed(h, d):
        return HumanPlacement(distance=float(d), lateral=lateral, collar_height=collar_height,
                              height_offset=float(h), palm_offset=palm_offset)

    # every candidate by the grid alone (the nearest sample within tolerance: a lower bound
    # of the reachable fraction), then the best n_refined candidates exactly (IK-refined)
    rows = []
    for h in heights:
        for d in dists:
            nearest = workspace.nearest_sample(placed(h, d).to_world(palms), tolerance)
            rows.append({"height_offset": float(h), "human_distance": float(d),
                         "reach_feasibility_grid": float(np.mean(nearest <= tolerance))})
    grid = pd.DataFrame(rows)
    grid["reach_feasibility"] = np.nan
    top = grid.nlargest(n_refined, "reach_feasibility_grid", keep="all").index
    for i in top:
        h, d = grid.loc[i, ["height_offset", "human_distance"]]
        grid.loc[i, "reach_feasibility"] = float(
            reachable(palms, placed(h, d), workspace, tolerance).mean())
    middle = (workspace.min_reach + workspace.max_reach) / 2
    centre = np.median(palms, axis=0)
    grid["contact_point_off_middle"] = [
        abs(float(np.linalg.norm(placed(h, d).to_world(centre) - workspace.shoulder)) - middle)
        for h, d in zip(grid["height_offset"], grid["human_distance"], strict=True)]
    best = grid.loc[top].assign(abs_height=grid["height_offset"].abs()).sort_values(
        ["reach_feasibility", "contact_point_off_middle", "abs_height"],
        ascending=[False, True, True], kind="stable").iloc[0]
    height, distance = float(best["height_offset"]), float(best["human_distance"])

    # the numbers of the derivation
    shoulders = np.concatenate([d.leader[:, SHOULDER] for d in demos])
    all_palms = np.concatenate([human_palm_body(d.leader, palm_offset) for d in demos])
    human_reach = np.linalg.norm(all_palms - shoulders, axis=1)
    contact_point = np.median(palms, axis=0)
    placement = HumanPlacement(distance=distance, lateral=lateral, collar_height=collar_height,
                               height_offset=height, palm_offset=palm_offset)
    contact_world = placement.to_world(contact_point)
    human_shoulder = placement.to_world(np.median(shoulders, axis=0))
    numbers = pd.DataFrame([
        ("pepper_shoulder_x", workspace.shoulder[0], "m", "world, RShoulderPitch origin"),
        ("pepper_shoulder_y", workspace.shoulder[1], "m", "world"),
        ("pepper_shoulder_z", workspace.shoulder[2], "m", "world"),
        ("pepper_reach_max", workspace.max_reach, "m",
         "largest shoulder-to-palm-centre distance within the joint limits (URDF chain)"),
        ("pepper_reach_min", workspace.min_reach, "m",
         "smallest (the elbow roll is at most 89.5 degrees)"),
        ("pepper_reach_middle", middle, "m", "halfway: the tie-break's preferred distance"),
        ("workspace_resolution", workspace.resolution, "m", "grid error bound, refined by IK"),
        ("reach_tolerance", tolerance, "m", "reachable: Pepper's palm within this"),
        ("human_reach_max", float(human_reach.max()), "m",
         "largest shoulder-to-palm-centre distance of the human in the demonstrations"),
        ("human_reach_contact_median", float(np.median(
            np.linalg.norm(palms - np.median(shoulders, axis=0), axis=1))), "m",
         "the human's shoulder to its palm in the contact phase (median)"),
        ("contact_point_body_x", contact_point[0], "m", "median contact-phase palm, body frame"),
        ("contact_point_body_y", contact_point[1], "m", "body frame"),
        ("contact_point_body_z", contact_point[2], "m", "body frame (collar at 0)"),
        ("contact_point_to_pepper_shoulder", float(np.linalg.norm(
            contact_world - workspace.shoulder)), "m", "at the main placement"),
        ("shoulder_to_shoulder_max", workspace.max_reach + float(human_reach.max()), "m",
         "both reaches: no contact beyond this shoulder distance"),
        ("shoulder_to_shoulder", float(np.linalg.norm(human_shoulder - workspace.shoulder)),
         "m", "at the main placement"),
        ("n_demos", len(demos), "1", "demonstrations of the derivation"),
        ("n_contact_frames", len(palms), "1", "their contact-phase frames"),
        ("main_height_offset", height, "m", "derived"),
        ("main_distance", distance, "m", "derived"),
        ("main_reach_feasibility", float(best["reach_feasibility"]), "1",
         "fraction of those frames Pepper reaches at the main placement"),
    ], columns=["quantity", "value", "unit", "note"])
    logger.info("main placement from reach: height offset %+.2f m, distance %.2f m (%.1f %% of "
                "%d contact-phase frames of %d demos reachable; Pepper's reach %.4f m, the "
                "human's %.3f m)", height, distance, 100 * best["reach_feasibility"],
                len(palms), len(demos), workspace.max_reach, human_reach.max())
    return PlacementDerivation(height, distance, numbers, grid)
