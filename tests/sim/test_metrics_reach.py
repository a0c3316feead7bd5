"""Pepper's reach, reach feasibility of a placement, and the derived main placement."""

import numpy as np
import pytest

from hsmm_study.data.core import Demonstration
from hsmm_study.data.pepper import (
    ELBOW_OFFSET,
    PALM_OFFSET,
    RIGHT_ARM_LIMITS,
    WRIST_OFFSET,
)
from hsmm_study.sim.config import PepperTrialsConfig, placements
from hsmm_study.sim.kinematics import palm_position
from hsmm_study.sim.reach import (
    derive_main_placement,
    palm_workspace,
    reach_feasibility,
    reachable,
)
from hsmm_study.sim.scene import HumanPlacement


def _to_body(world, placement: HumanPlacement):
    """The inverse of ``placement.to_world`` (a rotation by 180 degrees about z)."""
    return (np.asarray(world) - placement.origin) * np.array([-1.0, -1.0, 1.0])


def test_pepper_reach_is_the_straight_arm_of_the_chain(rng):
    workspace = palm_workspace()
    straight = np.linalg.norm(ELBOW_OFFSET) + WRIST_OFFSET[0] + PALM_OFFSET  # 0.4018 m
    # the elbow roll's smallest angle (0.5 degrees) and the elbow offset bend the arm by
    # less than 1 mm
    assert workspace.max_reach == pytest.approx(straight, abs=1e-3)
    assert workspace.max_reach == pytest.approx(0.40, abs=0.005)
    poses = rng.uniform(RIGHT_ARM_LIMITS[:, 0], RIGHT_ARM_LIMITS[:, 1], size=(2000, 4))
    reach = np.linalg.norm(palm_position(poses) - workspace.shoulder, axis=1)
    assert reach.max() <= workspace.max_reach + 1e-9
    assert reach.min() >= workspace.min_reach - 0.02


def test_workspace_distance_is_zero_inside_and_exact_just_outside(rng):
    workspace = palm_workspace()
    poses = rng.uniform(RIGHT_ARM_LIMITS[:, 0], RIGHT_ARM_LIMITS[:, 1], size=(200, 4))
    assert (workspace.distance(palm_position(poses)) <= 0.02).all()
    # 1 cm beyond the straight arm's palm, radially from the shoulder: 1 cm from the
    # workspace (the IK refines the grid's up-to-1.6 cm error)
    straight = np.array([0.3, RIGHT_ARM_LIMITS[1, 1], 0.0, RIGHT_ARM_LIMITS[3, 0]])
    palm = palm_position(straight)
    direction = (palm - workspace.shoulder) / np.linalg.norm(palm - workspace.shoulder)
    outside = palm + 0.01 * direction
    assert workspace.distance(outside[None], tolerance=0.015)[0] == pytest.approx(0.01, abs=2e-3)
    far = workspace.shoulder + np.array([0.8, 0.0, 0.0])
    assert workspace.distance(far[None])[0] > 0.3


def test_reachable_counts_the_points_inside_the_workspace(rng):
    placement = HumanPlacement(distance=0.75, height_offset=-0.45)
    poses = rng.uniform(RIGHT_ARM_LIMITS[:, 0], RIGHT_ARM_LIMITS[:, 1], size=(30, 4))
    inside = _to_body(palm_position(poses), placement)
    outside = inside + np.array([-1.0, 0.0, 0.0])  # 1 m further from Pepper
    mask = reachable(np.vstack([inside, outside]), placement)
    assert mask[:30].all() and not mask[30:].any()


def _demo(palm_body, name="d", interaction="handshake", split="train", n_rest=10):
    """A leader that rests, then holds its palm at ``palm_body`` (body frame) for 20 frames
    (its contact phase), then rests again; shoulder at the collar's right, elbow behind the
    wrist so that the palm is 0.05 m beyond the wrist along the forearm."""
    palm_body = np.asarray(palm_body, dtype=float)
    shoulder = np.array([0.0, -0.16, 0.0])
    rest_wrist = np.array([0.1, -0.2, -0.45])
    forearm = np.array([1.0, 0.0, 0.0])
    contact_wrist = palm_body - 0.05 * forearm
    wrist = np.vstack([np.tile(rest_wrist, (n_rest, 1)), np.tile(contact_wrist, (20, 1)),
                       np.tile(rest_wrist, (n_rest, 1))])
    elbow = wrist - 0.25 * forearm
    leader = np.hstack([np.tile(shoulder, (len(wrist), 1)), elbow, wrist])
    columns = tuple(f"{j}_{a}" for j in ("shoulder", "elbow", "wrist") for a in "xyz")
    return Demonstration(leader=leader, follower=None, interaction=interaction, split=split,
                         rate_hz=30.0, source_id=name, leader_columns=columns)


def test_reach_feasibility_is_the_reachable_fraction_of_the_contact_phase():
    placement = HumanPlacement(distance=0.75, height_offset=-0.45)
    workspace = palm_workspace()
    target = workspace.shoulder + np.array([0.3, -0.05, 0.1])  # 0.32 m from the shoulder
    near = _demo(_to_body(target, placement), "near")
    far = _demo(_to_body(target + np.array([0.3, 0.0, 0.3]), placement), "far")
    table = reach_feasibility([near, far], placement)
    assert table["reach_feasibility"].tolist() == [1.0, 0.0]
    assert table["n_frames"].tolist() == [20, 20]


def test_derived_main_placement_puts_the_contact_point_inside_reach():
    # a human whose palm in contact is 0.55 m ahead of and 0.1 m below its collar
    demos = [_demo([0.55, 0.06, -0.1], f"d{i}") for i in range(2)]
    derivation = derive_main_placement(demos, lateral=-0.08, collar_height=1.45,
                                       palm_offset=0.05)
    placement = HumanPlacement(distance=derivation.distance, lateral=-0.08,
                               collar_height=1.45, height_offset=derivation.height_offset)
    assert reach_feasibility(demos, placement)["reach_feasibility"].tolist() == [1.0, 1.0]
    # the natural height at 0.85 m leaves the hand out of reach (0.58 m from the shoulder)
    natural = HumanPlacement(distance=0.85, lateral=-0.08, collar_height=1.45,
                             height_offset=0.0)
    assert reach_feasibility(demos, natural)["reach_feasibility"].tolist() == [0.0, 0.0]
    # every candidate reaching all frames ties: the one that puts the contact point nearest
    # the middle of Pepper's reach shell wins
    grid = derivation.grid
    full = grid[grid["reach_feasibility"] == 1.0]
    assert len(full) > 1
    chosen = full[(full["height_offset"] == derivation.height_offset)
                  & (full["human_distance"] == derivation.distance)]
    assert chosen["contact_point_off_middle"].iloc[0] == full["contact_point_off_middle"].min()
    numbers = derivation.numbers.set_index("quantity")["value"]
    assert numbers["main_reach_feasibility"] == 1.0
    assert numbers["contact_point_to_pepper_shoulder"] == pytest.approx(
        numbers["pepper_reach_middle"], abs=0.03)  # within a candidate step of the middle
    assert numbers["pepper_reach_max"] == pytest.approx(0.4017, abs=1e-3)


def test_derivation_needs_demonstrations():
    with pytest.raises(ValueError, match="at least one demonstration"):
        derive_main_placement([], lateral=0.0, collar_height=1.45, palm_offset=0.05)


def test_a_derived_main_placement_joins_the_sweep_first():
    sim = PepperTrialsConfig(height_offsets=[0.0, -0.25], distances=[0.85, 1.0])
    sweep = placements(sim, (-0.45, 0.75))
    assert sweep[0] == (-0.45, 0.75)
    assert len(sweep) == len(set(sweep)) == 9
    assert set(sweep) == {(h, d) for h in (0.0, -0.25, -0.45) for d in (0.85, 1.0, 0.75)}
    on_grid = placements(sim, (-0.25, 1.0))
    assert on_grid[0] == (-0.25, 1.0) and len(on_grid) == 4
