"""Pepper trials in pybullet (see docs/simulation.md).

- ``kinematics``: numpy forward kinematics and Jacobian of ``pepper.urdf``'s arms;
- ``scene``: the pybullet world (Pepper, the human's arm, offscreen rendering) and
  ``HumanPlacement`` (body frame to world);
- ``controllers``: hard-coded controller, HSMM and HSMM+IK behind one interface; ``ik``: the
  regularised inverse kinematics; ``training``: the trial models' observations (through
  ``hsmm_study.data.features``);
- ``trial``: one replayed demonstration; ``metrics``: the trial metrics; ``statistics``:
  their means per placement and the controller comparisons.
"""
