"""The scene's robot-model option (sim.urdf), self-collision and hand-contact queries."""

import shutil

import numpy as np
import pytest

from hsmm_study.data.pepper import REST_POSE
from hsmm_study.sim.kinematics import arm_points, palm_position
from hsmm_study.sim.scene import PepperScene, check_urdf_files, urdf_path


def test_another_urdf_loads_with_its_hand_link(tmp_path):
    # the package's own model under another name and folder stands in for qibullet's
    copy = tmp_path / "models" / "my_pepper.urdf"
    copy.parent.mkdir()
    shutil.copy(urdf_path(), copy)
    with PepperScene(urdf=str(copy), hand_link="r_hand") as scene:
        scene.reset_arm(REST_POSE)
        assert scene.hand_position() == pytest.approx(scene.link_position("r_hand"))


def test_a_model_with_its_torso_frame_elsewhere_is_moved_to_the_numpy_shoulder(tmp_path, rng):
    # qibullet's Pepper has its torso frame 0.681 m above the base and the shoulder 0.22582 m
    # above the torso frame (the same shoulder height as the package's 0.82 + 0.08682 m)
    text = open(urdf_path()).read()
    text = text.replace('<origin xyz="0 0 0.82" rpy="0 0 0"/>',
                        '<origin xyz="0.1 0 0.5" rpy="0 0 0"/>')
    text = text.replace('xyz="-0.057 -0.14974 0.08682"', 'xyz="-0.057 -0.14974 0.22582"')
    moved = tmp_path / "torso_elsewhere.urdf"
    moved.write_text(text)
    with PepperScene(urdf=str(moved), hand_link="r_palm") as scene:
        for angles in rng.uniform([-2.0, -1.5, -2.0, 0.01], [2.0, -0.01, 2.0, 1.5], (5, 4)):
            scene.reset_arm(angles)
            scene.set_joint("RWristYaw", 0.0)
            found = [scene.link_position(n) for n in ("RShoulder", "RElbow", "r_wrist", "r_hand")]
            np.testing.assert_allclose(found, arm_points(angles), atol=1e-6)
            np.testing.assert_allclose(scene.hand_position(), palm_position(angles), atol=1e-6)


def test_a_missing_urdf_or_mesh_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match=r"sim\.urdf: the robot model file .*absent\.urdf "
                                         "does not exist"):
        PepperScene(urdf=str(tmp_path / "absent.urdf"))
    # a URDF naming meshes that are not installed (as qibullet's does without its installer)
    text = open(urdf_path()).read().replace(
        '<geometry><sphere radius="0.11"/></geometry>',
        '<geometry><mesh filename="package://pepper_meshes/meshes/1.0/Head.obj"/></geometry>',
    )
    meshy = tmp_path / "pepper_with_meshes.urdf"
    meshy.write_text(text)
    with pytest.raises(ValueError, match=r"names 1 mesh file\(s\) that do not exist, e\.g\. "
                                         r"package://pepper_meshes/meshes/1\.0/Head\.obj"):
        check_urdf_files(meshy)
    with pytest.raises(ValueError, match="qibullet"):
        PepperScene(urdf=str(meshy))
    # once the mesh is where the package:// name points (next to the URDF), it passes
    mesh = tmp_path / "meshes" / "1.0" / "Head.obj"
    mesh.parent.mkdir(parents=True)
    mesh.write_text("v 0 0 0\nv 0 0.1 0\nv 0.1 0 0\nf 1 2 3\n")
    check_urdf_files(meshy)
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link")
    with pytest.raises(ValueError, match="not a valid URDF"):
        check_urdf_files(bad)


def test_a_model_without_the_hand_link_is_rejected():
    with pytest.raises(ValueError, match="hand link 'r_gripper'"):
        PepperScene(hand_link="r_gripper")


def test_rest_pose_has_no_self_contact_and_the_arm_cannot_enter_the_body():
    with PepperScene() as scene:
        scene.reset_arm(REST_POSE)
        scene.step()
        assert np.isnan(scene.self_penetration())
        # swing the forearm across the torso: the elbow bends inwards into the body
        target = np.array([1.2, -0.01, -1.0, 1.56])
        scene.command_arm(target)
        depths = []
        for _ in range(480):
            scene.step()
            depths.append(scene.self_penetration())
        depths = np.array(depths)
        assert np.isfinite(depths).any(), "the arm never touched the body"
        assert np.nanmax(depths) < 0.02  # the solver keeps it out, up to a small overlap
    with PepperScene(self_collision=False) as free:
        free.reset_arm(REST_POSE)
        free.command_arm(target)
        for _ in range(480):
            free.step()
        assert np.isnan(free.self_penetration())  # no contacts without self-collision
        assert free.arm_angles() == pytest.approx(target, abs=0.05)


def test_hand_contact_comes_from_the_collision_shapes():
    with PepperScene() as scene:
        scene.add_human_arm(0.3, 0.27)
        q = np.deg2rad([51.0, -1.0, 74.0, 52.0])
        scene.reset_arm(q)
        palm = palm_position(q)
        far = palm + np.array([0.3, 0.0, 0.0])
        scene.set_human_arm(far + [0.5, 0, 0], far + [0.3, 0, 0], far + [0.05, 0, 0], far)
        assert np.isnan(scene.hand_contact())
        # the human palm centre 0.05 m from Pepper's: spheres of 0.04 + 0.035 m overlap
        near = palm + np.array([0.05, 0.0, 0.0])
        scene.set_human_arm(near + [0.5, 0, 0], near + [0.3, 0, 0], near + [0.05, 0, 0], near)
        assert scene.hand_contact() == pytest.approx(0.025, abs=0.002)
        # the human hand is never a force on Pepper: stepping leaves the arm where it was
        for _ in range(60):
            scene.step()
        assert scene.arm_angles() == pytest.approx(q, abs=1e-3)
