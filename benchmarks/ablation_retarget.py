"""Ablation behind the retargeting's weights (docs/data.md): prints a table, asserts nothing.

``python benchmarks/ablation_retarget.py`` (NuiSI is read from ``../shared/data``). For each
``elbow_weight`` x ``smoothing_weight``: the frame-to-frame jumps over 30 degrees of all
NuiSI followers, how many of them the human's own angles (``clip=False``) do not make, and
per interaction the median palm error (mm) and the median angle (degrees) between Pepper's
upper arm and the human's.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from hsmm_study.data.nuisi import read_nuisi_npz
from hsmm_study.data.retarget import (
    PEPPER_UPPER_ARM,
    angle_jumps,
    pepper_arm,
    retarget_right_arm,
    retarget_right_arm_detailed,
)

NUISI = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "nuisi" / "traj_data.npz"


def main() -> None:
    demos = read_nuisi_npz(NUISI).demos
    human_jumps = {d.source_id: angle_jumps(retarget_right_arm(d.follower[:, :9], clip=False))
                   .any(axis=1) for d in demos}
    for elbow_weight in (0.005, 0.02):
        for smoothing_weight in (0.003, 0.01, 0.015, 0.02):
            start = time.perf_counter()
            jumps = unexplained = 0
            palm: dict[str, list[np.ndarray]] = {}
            elbow: dict[str, list[np.ndarray]] = {}
            for demo in demos:
                arm = demo.follower[:, :9]
                result = retarget_right_arm_detailed(arm, elbow_weight=elbow_weight,
                                                     smoothing_weight=smoothing_weight)
                jumped = angle_jumps(result.angles).any(axis=1)
                jumps += int(jumped.sum())
                unexplained += int((jumped & ~human_jumps[demo.source_id]).sum())
                human = arm[:, 3:6] - arm[:, 0:3]
                human /= np.linalg.norm(human, axis=1, keepdims=True)
                robot = pepper_arm(result.angles)[:, 3:6] / PEPPER_UPPER_ARM
                cosine = np.clip(np.sum(human * robot, axis=1), -1.0, 1.0)
                palm.setdefault(demo.interaction, []).append(1e3 * result.hand_error)
                elbow.setdefault(demo.interaction, []).append(np.rad2deg(np.arccos(cosine)))
            cells = " | ".join(
                f"{name} {np.median(np.concatenate(palm[name])):.3f} mm "
                f"{np.median(np.concatenate(elbow[name])):.1f} deg" for name in palm)
            print(f"elbow_weight={elbow_weight} smoothing_weight={smoothing_weight}: "
                  f"{jumps} jumps ({unexplained} not in the human's angles) | {cells} | "
                  f"{time.perf_counter() - start:.1f} s", flush=True)


if __name__ == "__main__":
    main()
