"""The scene's robot-model option (sim.urdf), self-collision and hand-contact queries."""

import shutil
from xml.etree import ElementTree

import numpy as np
import pybullet
import pytest

from hsmm_study.data.pepper import REST_POSE, RIGHT_ARM_JOINTS
from hsmm_study.data.synthetic import synthetic_demo
from hsmm_study.sim.controllers import HardCodedController
from hsmm_study.sim.kinematics import arm_points, palm_position
from hsmm_study.sim.scene import PepperScene, check_urdf_files, urdf_path
from hsmm_study.sim.trial import TrialSettings, run_trial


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
    with pytest.raises(ValueError, match="sim.hand_link: 'r_gripper' is not a link"):
        PepperScene(hand_link="r_gripper")


def test_a_hand_link_before_the_wrist_is_refused_naming_the_valid_links():
    # RForeArm is the forearm's link, before the wrist joint (issue 18: accepted before, with
    # HSMM+IK's distance_mean 0.384 m instead of 0.169 m)
    with pytest.raises(ValueError) as error:
        PepperScene(hand_link="RForeArm")
    message = str(error.value)
    assert "'RForeArm' is not a link of the right hand" in message
    assert "['r_hand', 'r_palm', 'r_wrist']" in message


def test_a_longer_upper_arm_is_refused_naming_its_joint(tmp_path):
    text = open(urdf_path()).read()
    elbow = 'xyz="0.1812 -0.015 0.00013"'  # RElbowYaw's origin in the upper arm's frame
    assert text.count(elbow) == 1
    longer = tmp_path / "long_upper_arm.urdf"
    longer.write_text(text.replace(elbow, 'xyz="0.2312 -0.015 0.00013"'))
    with pytest.raises(ValueError, match=r"the frame of joint RElbowYaw is 50\.0 mm from"):
        PepperScene(urdf=str(longer))
    # a forearm 3 mm longer moves the wrist joint's frame, the first one that differs
    wrist = '<origin xyz="0.15 0 0" rpy="0 0 0"/>'
    assert text.count(wrist) == 2  # the right and the left wrist; the right comes first
    forearm = tmp_path / "long_forearm.urdf"
    forearm.write_text(text.replace(wrist, '<origin xyz="0.153 0 0" rpy="0 0 0"/>', 1))
    with pytest.raises(ValueError, match=r"joint RWristYaw is 3\.0 mm"):
        PepperScene(urdf=str(forearm))


def test_a_hand_link_away_from_the_palm_centre_is_logged(caplog):
    with caplog.at_level("WARNING", logger="hsmm_study.sim.scene"), \
            PepperScene(hand_link="r_hand"):
        pass
    assert "'r_hand' is up to 45.0 mm from the palm centre" in caplog.text


def _urdf_limits(path) -> dict[str, tuple[float, float]]:
    """(effort, velocity) of every revolute joint, read from the URDF's XML."""
    root = ElementTree.parse(path).getroot()
    return {
        joint.get("name"): (float(joint.find("limit").get("effort")),
                            float(joint.find("limit").get("velocity")))
        for joint in root.iter("joint") if joint.get("type") == "revolute"
    }


def test_peppers_motor_limits_are_qibullets():
    # qiBullet's Pepper (softbankrobotics-research/qibullet,
    # qibullet/robot_data/pepper_1.7/pepper.urdf at commit 0011a748): effort N m, velocity rad/s
    expected = {"ShoulderPitch": (5.428, 7.33998), "ShoulderRoll": (2.666, 9.22756),
                "ElbowYaw": (5.428, 7.33998), "ElbowRoll": (2.666, 9.22756),
                "WristYaw": (0.2014, 17.3835)}
    limits = _urdf_limits(urdf_path())
    assert sorted(limits) == sorted(side + joint for side in "LR" for joint in expected)
    for name, value in limits.items():
        assert value == expected[name[1:]], name


def test_the_trials_motors_use_the_urdf_effort_and_velocity_limits(monkeypatch):
    calls = []
    original = pybullet.setJointMotorControl2

    def record(body, joint, mode, **kwargs):
        calls.append((joint, mode, kwargs))
        return original(body, joint, mode, **kwargs)

    monkeypatch.setattr(pybullet, "setJointMotorControl2", record)
    demo = synthetic_demo("handshake", random_state=0)
    settings = TrialSettings(max_seconds=0.2)
    with PepperScene() as scene:
        names = {index: name for name, index in scene.joint_index.items()}
        for name in RIGHT_ARM_JOINTS:  # pybullet reads the URDF's limits too
            info = pybullet.getJointInfo(scene.robot, scene.joint_index[name],
                                         physicsClientId=scene.client)
            assert (info[10], info[11]) == pytest.approx(_urdf_limits(urdf_path())[name])
        calls.clear()
        result = run_trial(demo, HardCodedController("handshake", start_displacement=None),
                           settings, scene=scene)
    limits = _urdf_limits(urdf_path())
    arm = [c for c in calls if names[c[0]] in RIGHT_ARM_JOINTS]
    assert len(arm) == 4 * (len(result.times) + 1)  # reset_arm holds the rest pose first
    for joint, mode, kwargs in arm:
        assert mode == pybullet.POSITION_CONTROL
        assert (kwargs["force"], kwargs["maxVelocity"]) == limits[names[joint]]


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
